"""The in-vitro setup as built, beyond the paper's model: the 2D solid cylinder, the 2D latex
shell around its water core and the 3D tube, side by side.

The paper models its water-filled latex tube as a 2D plane-strain solid cylinder (E = 8e5 Pa,
ν = 0.499). :func:`setup_as_built` computes, with Bernoulli flow (c = 1.05, hc = 1.1 mm):

* the narrowing ``1 − h_c/hc`` against Δp of the solid cylinder, of the latex shell of the
  default (unsourced) thickness 0.3 mm and of a 2 mm one (``case = "invitro-shell"`` on its
  graded ring mesh) and of the 3D tube across the 25 mm pipe (``case = "invitro-3d"``; on
  request also the 0.3 mm latex tube around its water core in 3D, ``tube3d.body = "shell"``);
* the **effective modulus** of the solid cylinder whose narrowing equals the thin shell's at
  ``match_Pa``: with Bernoulli flow the solid's state at ``(E, Δp)`` is its state at
  ``(E0, Δp·E0/E)`` exactly (the stresses are homogeneous of degree 1 in E at fixed ν, the
  wall pressure proportional to Δp), so ``E_eff = E0·match_Pa/Δp*`` where ``Δp*`` gives the
  E0 cylinder the shell's narrowing (a root find on the E0 case);
* the **water pressure's effect**: the thin shell sealed at pre-pressures ``pre_pressures_Pa``
  (the linear latex has no pressure stiffening, so the pre-pressure only inflates the ring,
  and the narrowing at ``match_Pa`` shows whether it changes anything else);
* with ``include_large``, the thin shell of **large-deformation (neo-Hookean) latex**, whose
  water holds the deformed cavity's area (:class:`~airwayfsi.solid.hyperelastic_cavity.
  HyperelasticCavity`), over the same pressure drops, its pre-pressure pair, and the solid
  cylinder's effective modulus that matches it at ``match_Pa`` (at Table 1 no modulus does:
  the cylinder's open branch ends before the shell's 35 %).

Pure computation: cases in, dataclasses out.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from scipy.optimize import brentq

from ..cases import Case, build_case
from ..config import ShellConfig, config_from_dict
from ..coupling import CoupledSolution
from ..errors import AirwayFSIError

#: The thick shell's mesh: three cells through its 2 mm wall, 0.2 mm at the constriction.
THICK_SHELL_MESH = {"size_min_m": 2.0e-4, "size_max_m": 6.7e-4}


@dataclass(frozen=True)
class SetupVariant:
    """One model of the in-vitro tube over the pressure drops.

    Attributes
    ----------
    label : str
        What it is.
    pressure_drops_Pa : (k,) array
        Δp (Pa).
    narrowing : (k,) array
        ``1 − h_c/hc`` (-), NaN where there is no open steady state.
    outcomes : list of str
        ``"converged"`` or why not (the error's class and message).
    wall_nodes : int
        Nodes of the wetted surface (the interface unknowns / 2; in 3D, stations × strips).
    seconds : float
        Set-up and solves (s).
    """

    label: str
    pressure_drops_Pa: np.ndarray
    narrowing: np.ndarray
    outcomes: list[str]
    wall_nodes: int
    seconds: float

    def at(self, dp: float) -> float:
        """The narrowing at ``dp`` (one of the pressure drops), NaN if not open."""
        i = int(np.argmin(np.abs(self.pressure_drops_Pa - dp)))
        return float(self.narrowing[i])


@dataclass(frozen=True)
class SetupAsBuilt:
    """The comparison of :func:`setup_as_built`.

    Attributes
    ----------
    variants : list of SetupVariant
        Solid cylinder first, then the shells and the 3D tube.
    match_Pa : float
        Δp (Pa) at which the effective modulus is matched.
    effective_modulus_Pa : float or None
        The solid cylinder's E giving the thin shell's narrowing at ``match_Pa``; None when the
        shell is not open there.
    pre_pressure : list of (float, float)
        ``(pre-pressure (Pa), narrowing at match_Pa (-))`` of the thin shell.
    thin_closing_Pa : float or None
        The first Δp at which the thin shell has no open steady state (None: open throughout).
    solid_modulus_Pa : float
        The solid cylinder's (the latex's) modulus E0 (Pa).
    large : SetupVariant or None
        The thin shell of large-deformation latex (also in ``variants``); None if not run.
    large_pre_pressure : list of (float, float)
        As ``pre_pressure``, for the large-deformation thin shell.
    large_effective_modulus_Pa : float or None
        The solid cylinder's E giving the large-deformation shell's narrowing at
        ``match_Pa``; None when that shell is not open there.
    """

    variants: list[SetupVariant]
    match_Pa: float
    effective_modulus_Pa: float | None
    pre_pressure: list[tuple[float, float]]
    thin_closing_Pa: float | None
    solid_modulus_Pa: float
    large: SetupVariant | None = None
    large_pre_pressure: list[tuple[float, float]] = field(default_factory=list)
    large_effective_modulus_Pa: float | None = None


def _narrowing(sol: CoupledSolution) -> float:
    return float(1.0 - sol.constriction_height_m / sol.constriction_height_rest_m)


def _narrowing_of(case: Case, dp: float) -> float:
    return _narrowing(case.solve(dp))


def _variant(label: str, build: Callable[[], Case], dps: Sequence[float]) -> SetupVariant:
    """Each Δp in increasing order, each state started from the last; the first that has no
    open state ends the branch (the larger ones are not tried: they are further into
    collapse)."""
    t0 = time.perf_counter()
    case = build()
    out: list[float] = []
    outcomes: list[str] = []
    last: CoupledSolution | None = None
    for dp in dps:
        if outcomes and outcomes[-1] != "converged":
            out.append(float("nan"))
            outcomes.append("not tried (beyond the end of the open branch)")
            continue
        try:
            last = case.solve(float(dp), None if last is None else last.state_m)
            out.append(_narrowing(last))
            outcomes.append("converged")
        except AirwayFSIError as err:
            out.append(float("nan"))
            outcomes.append(f"{type(err).__name__}: {err}")
    nodes = int(getattr(case.wall, "n_nodes", 0) or getattr(case.wall, "state_size", 0))
    return SetupVariant(label, np.asarray(dps, dtype=float), np.asarray(out), outcomes, nodes,
                        time.perf_counter() - t0)


def _builder(data: dict[str, Any]) -> Callable[[], Case]:
    return lambda: build_case(config_from_dict(data))


def _effective_modulus(solid: Case, target: float, at_Pa: float) -> float | None:
    """The solid cylinder's E whose narrowing at ``at_Pa`` is ``target``: with Bernoulli flow
    its state at ``(E, Δp)`` is that at ``(E0, Δp·E0/E)`` (module docstring), so
    ``E = E0·at_Pa/Δp*`` with ``Δp*`` the root of the E0 case's narrowing − ``target``; None
    when no Δp up to 1e7 Pa reaches it, or the cylinder has no open state on the way."""
    e0 = solid.config.material.youngs_modulus_Pa

    def excess(dp: float) -> float:
        return _narrowing_of(solid, dp) - target

    try:
        hi = at_Pa
        at_hi = excess(hi)
        while at_hi < 0 and hi <= 1e7:
            hi *= 4.0
            at_hi = excess(hi)
        if at_hi < 0:
            return None
        dp_star = brentq(excess, 0.25 * hi if hi > at_Pa else 0.0, hi, xtol=1e-10,
                         rtol=1e-12)
    except AirwayFSIError:  # the cylinder has no open state on the way
        return None
    return float(e0 * at_Pa / dp_star)


def _pre_pressure(p0s: Sequence[float], match_Pa: float, material: dict[str, Any],
                  progress: Callable[[str], None], what: str,
                  variant: SetupVariant) -> list[tuple[float, float]]:
    """The narrowing at ``match_Pa`` of the shell sealed at each pre-pressure; at the
    configured default (sealed at ``ShellConfig().pre_pressure_Pa``) it is ``variant``'s, the
    same shell's, already computed."""
    pre = []
    default = ShellConfig().pre_pressure_Pa
    for p0 in p0s:
        if float(p0) == default:
            pre.append((float(p0), variant.at(match_Pa)))
            continue
        progress(f"setup as built: {what} sealed at {p0:g} Pa")
        case = build_case(config_from_dict({"case": "invitro-shell", "material": material,
                                            "shell": {"mesh": "graded",
                                                      "pre_pressure_Pa": float(p0)}}))
        try:
            pre.append((float(p0), _narrowing_of(case, match_Pa)))
        except AirwayFSIError:
            pre.append((float(p0), float("nan")))
    return pre


def setup_as_built(solid: Case, pressure_drops_Pa: Sequence[float], match_Pa: float = 5.0,
                   pre_pressures_Pa: Sequence[float] = (0.0, 10.0),
                   include_3d: bool = True, mesh: dict[str, float] | None = None,
                   progress: Callable[[str], None] = lambda _m: None,
                   include_large: bool = True, include_shell3d: bool = False) -> SetupAsBuilt:
    """The comparison of the module docstring; ``solid`` is the paper's in-vitro case (its
    modulus E0 and mesh), ``pressure_drops_Pa`` increasing and containing ``match_Pa``;
    ``mesh`` overrides the 3D tube's cross-section mesh (a quick run); ``include_shell3d``
    adds the 0.3 mm latex tube around its water core in 3D (about 12 s more).
    :func:`setup_variants` then :func:`setup_summary`."""
    found = setup_variants(solid, pressure_drops_Pa, match_Pa, include_3d, mesh, progress,
                           include_large, include_shell3d)
    return setup_summary(solid, found, match_Pa, pre_pressures_Pa, progress)


@dataclass(frozen=True)
class SetupVariants:
    """What :func:`setup_variants` computes: every variant (the solid cylinder first, then
    the shells and the 3D tubes), the large-deformation thin shell among them (None if not
    run), and the increasing pressure drops (Pa)."""

    variants: list[SetupVariant]
    large: SetupVariant | None
    pressure_drops_Pa: list[float]


def setup_variants(solid: Case, pressure_drops_Pa: Sequence[float], match_Pa: float = 5.0,
                   include_3d: bool = True, mesh: dict[str, float] | None = None,
                   progress: Callable[[str], None] = lambda _m: None,
                   include_large: bool = True,
                   include_shell3d: bool = False) -> SetupVariants:
    """Every model of the tube over the pressure drops (the arguments of
    :func:`setup_as_built`)."""
    dps = sorted(float(p) for p in pressure_drops_Pa)
    if match_Pa not in dps:
        raise ValueError(f"match_Pa = {match_Pa:g} Pa must be one of the pressure drops")
    e0 = solid.config.material.youngs_modulus_Pa
    variants = [_variant(f"2D solid cylinder, E = {e0:g} Pa (the paper's model)",
                         lambda: solid, dps)]
    shells: list[tuple[str, dict[str, Any]]] = [
        ("2D latex shell, t = 0.3 mm, water core", {}),
        ("2D latex shell, t = 2 mm, water core", {"shell": {"thickness_m": 2e-3},
                                                  "mesh": THICK_SHELL_MESH})]
    for label, extra in shells:
        progress(f"setup as built: {label}")
        data = {"case": "invitro-shell", **extra,
                "shell": {"mesh": "graded", **extra.get("shell", {})}}
        variants.append(_variant(label, _builder(data), dps))
    large = None
    if include_large:
        label = "2D latex shell, t = 0.3 mm, water core, large-deformation (neo-Hookean) latex"
        progress(f"setup as built: {label}")
        large = _variant(label, _builder({"case": "invitro-shell", "shell": {"mesh": "graded"},
                                          "material": {"model": "neo-hookean"}}), dps)
        variants.append(large)
    if include_3d:
        progress("setup as built: 3D tube")
        # each Δp from the last state in a few iterations: solves of the sparse factorisation
        # cost less than the dense compliance (4.4 s against 8.3 s over the nine Δp)
        data3: dict[str, Any] = {"case": "invitro-3d", "coupling": {"operator": "direct"}}
        if mesh:
            data3["mesh"] = dict(mesh)
        variants.append(_variant("3D tube across the 25 mm pipe (solid, ends clamped)",
                                 _builder(data3), dps))
    if include_shell3d:
        label = "3D latex tube, t = 0.3 mm, water core (ends clamped)"
        progress(f"setup as built: {label}")
        variants.append(_variant(label, _builder({"case": "invitro-3d",
                                                  "tube3d": {"body": "shell"}}), dps))
    return SetupVariants(variants, large, dps)


def setup_summary(solid: Case, found: SetupVariants, match_Pa: float = 5.0,
                  pre_pressures_Pa: Sequence[float] = (0.0, 10.0),
                  progress: Callable[[str], None] = lambda _m: None) -> SetupAsBuilt:
    """The effective moduli and the pre-pressure pairs of :func:`setup_as_built` from its
    variants ``found`` (``solid`` the paper's in-vitro case)."""
    variants, large, dps = found.variants, found.large, found.pressure_drops_Pa
    e0 = solid.config.material.youngs_modulus_Pa
    thin = variants[1]
    closing = [dp for dp, o in zip(dps, thin.outcomes, strict=True) if o != "converged"]
    target = thin.at(match_Pa)
    e_eff = None
    if np.isfinite(target):
        progress("setup as built: effective modulus")
        e_eff = _effective_modulus(solid, target, match_Pa)
    pre = _pre_pressure(pre_pressures_Pa, match_Pa, {}, progress, "thin shell", thin)
    large_pre: list[tuple[float, float]] = []
    large_e = None
    if large is not None:
        large_pre = _pre_pressure(pre_pressures_Pa, match_Pa, {"model": "neo-hookean"},
                                  progress, "large-deformation thin shell", large)
        if np.isfinite(large.at(match_Pa)):
            progress("setup as built: effective modulus of the large-deformation shell")
            large_e = _effective_modulus(solid, large.at(match_Pa), match_Pa)
    return SetupAsBuilt(variants, float(match_Pa), e_eff, pre,
                        float(closing[0]) if closing else None, float(e0), large, large_pre,
                        large_e)


@dataclass(frozen=True)
class VariantsJob:
    """What :func:`variants_job` returns: the variants (None if they failed), why they
    failed, and the progress messages with the time (s) from the job's start."""

    result: SetupVariants | None
    error: str
    messages: list[tuple[float, str]]


_T = TypeVar("_T")


def _noted(work: Callable[[Callable[[str], None]], _T],
           progress: Callable[[str], None] | None = None
           ) -> tuple[_T | None, str, list[tuple[float, str]]]:
    """``work(note)`` with its progress messages timed from the start (and passed on to
    ``progress`` as they come): ``(result, "", messages)``, or ``(None, why, messages)`` for
    an :class:`~airwayfsi.errors.AirwayFSIError` (the jobs of another process return data)."""
    t0 = time.perf_counter()
    messages: list[tuple[float, str]] = []

    def note(msg: str) -> None:
        messages.append((time.perf_counter() - t0, msg))
        if progress is not None:
            progress(msg)

    try:
        return work(note), "", messages
    except AirwayFSIError as err:
        return None, f"{type(err).__name__}: {err}", messages


def variants_job(base: dict[str, Any], pressure_drops_Pa: Sequence[float], include_3d: bool,
                 include_large: bool, include_shell3d: bool = False) -> VariantsJob:
    """:func:`setup_variants` of the paper's in-vitro case built from the configuration
    ``base`` (a dict: the job runs in another process and returns data only); an
    :class:`~airwayfsi.errors.AirwayFSIError` is returned as ``error``. The rest of the
    section (:func:`setup_summary`) is then computed where the result arrives."""
    return VariantsJob(*_noted(lambda note: setup_variants(
        build_case(config_from_dict(base)), pressure_drops_Pa, include_3d=include_3d,
        progress=note, include_large=include_large, include_shell3d=include_shell3d)))


@dataclass(frozen=True)
class SetupJob:
    """What :func:`setup_job` returns: the comparison (None if it failed), why it failed,
    and its progress messages with the time (s) from the job's start at which each came."""

    result: SetupAsBuilt | None
    error: str
    messages: list[tuple[float, str]]


def setup_job(base: dict[str, Any], pressure_drops_Pa: Sequence[float], include_3d: bool,
              include_large: bool, include_shell3d: bool = False,
              progress: Callable[[str], None] | None = None,
              solid: Case | None = None) -> SetupJob:
    """:func:`setup_as_built` for the paper's in-vitro case ``solid``, or built from the
    configuration ``base`` (a dict, so that the job can run in another process: it returns
    data only); an :class:`~airwayfsi.errors.AirwayFSIError` is returned as ``error``.
    ``progress`` gets each message as it comes (in this process)."""
    return SetupJob(*_noted(lambda note: setup_as_built(
        solid if solid is not None else build_case(config_from_dict(base)), pressure_drops_Pa,
        include_3d=include_3d, progress=note, include_large=include_large,
        include_shell3d=include_shell3d), progress))
