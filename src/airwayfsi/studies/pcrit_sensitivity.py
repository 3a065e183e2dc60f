"""How the clinical Pcrit moves with the tissue's stiffness, the airway's calibre, the jet's
separation and the tissue pressure: one case rebuilt per variation, each Pcrit by
:meth:`airwayfsi.Case.pcrit` (the downstream pressure held as configured).

The variations (:func:`variations`): Young's modulus halved and doubled; the constriction
height — in vitro ``geometry.gap_m`` × 0.8 and × 1.2, for the palate the pharyngeal wall moved
away by 1 mm (an advancement, ``[[surgery]]``) since its gap is set by the pharynx; the
separation coefficient ``c`` ± 0.1 (Bernoulli); the tissue pressure ± 50 Pa. A variation whose
Pcrit is not found keeps its reason and the others go on. A variation of a key that the built
case can change without a rebuild (:func:`~airwayfsi.cases.reusable_keys`: E and c of a linear
wall) reuses it (:meth:`~airwayfsi.Case.reconfigured`), the others build their own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..cases import Case, build_case, reusable_keys
from ..config import Config, with_overrides
from ..coupling import ClinicalPcrit
from ..errors import AirwayFSIError, PcritError


@dataclass(frozen=True)
class PcritVariation:
    """One variation and its clinical Pcrit (None, with ``note``, when not found)."""

    parameter: str
    label: str
    overrides: dict[str, Any]
    pcrit_Pa: float | None
    starling_pcrit_Pa: float | None
    note: str = ""


def variations(config: Config) -> list[tuple[str, str, dict[str, Any]]]:
    """``(parameter, label, overrides)`` of the sensitivity (module docstring)."""
    e = config.material.youngs_modulus_Pa
    out: list[tuple[str, str, dict[str, Any]]] = [
        ("youngs_modulus_Pa", f"E × 0.5 ({0.5 * e:g} Pa)", {"material.youngs_modulus_Pa": 0.5 * e}),
        ("youngs_modulus_Pa", f"E × 2 ({2 * e:g} Pa)", {"material.youngs_modulus_Pa": 2 * e}),
    ]
    if config.case == "palate":
        advance = [*[s.model_dump(exclude_none=True) for s in config.surgery],
                   {"kind": "advancement", "distance_mm": 1.0}]
        out.append(("constriction_height", "pharyngeal wall 1 mm further", {"surgery": advance}))
    else:
        g = config.geometry.gap_m
        out += [("constriction_height", f"hc × {k:g} ({k * g * 1e3:.3g} mm)",
                 {"geometry.gap_m": k * g}) for k in (0.8, 1.2)]
    if config.fluid.model == "bernoulli":
        c = config.fluid.separation_coefficient
        out += [("separation_coefficient", f"c = {v:.3g}", {"fluid.separation_coefficient": v})
                for v in (max(c - 0.1, 1.0), c + 0.1) if v != c]
    base_t = config.fluid.tissue_pressure_Pa
    if config.case == "palate" and config.palate.reference_pressure_Pa is not None:
        base_t = config.palate.reference_pressure_Pa
    if base_t is None:
        base_t = config.fluid.outlet_pressure_Pa if config.case == "palate" else 0.0
    if config.case != "invitro-shell":
        key = ("palate.reference_pressure_Pa" if config.case == "palate"
               and config.palate.reference_pressure_Pa is not None else "fluid.tissue_pressure_Pa")
        out += [("tissue_pressure_Pa", f"tissue pressure {base_t + d:+g} Pa", {key: base_t + d})
                for d in (-50.0, 50.0)]
    return out


def pcrit_sensitivity(config: Config, progress: Callable[[str], None] | None = None,
                      base: ClinicalPcrit | None = None, built: Case | None = None
                      ) -> tuple[PcritVariation, list[PcritVariation]]:
    """The configured case's clinical Pcrit and that of every :func:`variations` entry.

    ``base``, the configured case's Pcrit when it is known already, is not computed again;
    ``built``, a case built for ``config``, is reused for the variations that
    :meth:`~airwayfsi.Case.reconfigured` allows (and for the base case).

    Raises :class:`~airwayfsi.errors.PcritError` when the configured case has no Pcrit (the
    variations would have nothing to be compared with).
    """
    say = progress or (lambda _m: None)
    if base is None:
        say("base case")
        base = (built if built is not None else build_case(config)).pcrit()
    fit = base.starling
    reference = PcritVariation("base", "as configured", {}, base.pressure_Pa,
                               None if fit is None else fit.pcrit_Pa)
    reusable = reusable_keys(config) if built is not None else frozenset()
    rows: list[PcritVariation] = []
    for parameter, label, overrides in variations(config):
        say(label)
        try:
            varied = with_overrides(config, overrides)
            case = (built.reconfigured(varied) if built is not None
                    and set(overrides) <= reusable else build_case(varied))
            result = case.pcrit()
        except PcritError as err:
            rows.append(PcritVariation(parameter, label, overrides, None, None, str(err)))
            continue
        except AirwayFSIError as err:
            rows.append(PcritVariation(parameter, label, overrides, None, None,
                                       f"{type(err).__name__}: {err}"))
            continue
        f = result.starling
        rows.append(PcritVariation(parameter, label, overrides, result.pressure_Pa,
                                   None if f is None else f.pcrit_Pa))
    return reference, rows
