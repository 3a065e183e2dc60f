"""Ready-made cases: a validated :class:`~airwayfsi.config.Config` → the objects that solve it.

==================  ========================================================================
``"invitro"``       :mod:`.invitro`: the paper's water-filled latex cylinder in a rigid pipe
``"invitro-shell"`` :mod:`.invitro_shell`: the same, a latex ring around a water core
``"invitro-3d"``    :mod:`.invitro3d`: the cylinder as a 3D tube, the fluid as spanwise strips
``"palate"``        :mod:`.palate`: the soft palate facing the posterior pharyngeal wall
==================  ========================================================================

A new case is one module here (a :class:`Case` subclass and its builder) plus one line in
:data:`BUILDERS`; its parameters are a section of :mod:`airwayfsi.config`. The fluid models,
the solids and the coupling are not edited.
"""

from ..config import Config
from .base import Case, CaseBuilder, coupling_settings, make_cache, make_fluid
from .invitro import InVitroCase, build_invitro
from .invitro3d import Tube3DCase, build_invitro_3d
from .invitro_shell import InVitroShellCase, build_invitro_shell
from .palate import PalateCase, build_palate

#: The registry: ``config.case`` → builder.
BUILDERS: dict[str, CaseBuilder] = {
    "invitro": build_invitro,
    "invitro-shell": build_invitro_shell,
    "invitro-3d": build_invitro_3d,
    "palate": build_palate,
}


#: ``config.case`` → the class of its cases (for what they can reuse before one is built).
CASE_TYPES: dict[str, type[Case]] = {
    "invitro": InVitroCase,
    "palate": PalateCase,
    "invitro-3d": Tube3DCase,
    "invitro-shell": InVitroShellCase,
}


def reusable_keys(config: Config) -> frozenset[str]:
    """The dotted keys a case built for ``config`` can change without a rebuild
    (:meth:`Case.reusable_keys`, :meth:`Case.reconfigured`); none for an unknown case."""
    kind = CASE_TYPES.get(config.case)
    return frozenset() if kind is None else kind.reusable_keys(config)


def build_case(config: Config) -> Case:
    """Mesh, assemble and factorise the configured case."""
    try:
        builder = BUILDERS[config.case]
    except KeyError:
        raise ValueError(f"case: unknown case {config.case!r}; available: "
                         f"{', '.join(sorted(BUILDERS))}") from None
    return builder(config)


__all__ = [
    "BUILDERS",
    "CASE_TYPES",
    "Case",
    "CaseBuilder",
    "InVitroCase",
    "InVitroShellCase",
    "PalateCase",
    "Tube3DCase",
    "build_case",
    "build_invitro",
    "build_invitro_3d",
    "build_invitro_shell",
    "build_palate",
    "coupling_settings",
    "make_cache",
    "make_fluid",
    "reusable_keys",
]
