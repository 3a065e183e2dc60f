"""The runs of the reproduction: each case at Table 1 with its Δp sweep, and the sensitivity
panel. Pure computation (no files); :mod:`.report` writes what they give."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..cases import Case, build_case, coupling_settings, reusable_keys
from ..config import Config, config_from_dict
from ..coupling import (
    ClinicalPcrit,
    ClosureBoundary,
    CoupledSolution,
    PassivePcrit,
    PcritError,
    SweepResult,
    closing_upstream_pressure,
    solve_coupled,
)
from ..errors import AirwayFSIError, CouplingError


@dataclass(frozen=True)
class ReproduceSettings:
    """What to run and how finely.

    Attributes
    ----------
    sweep_points : int
        Δp values per sweep (from 0 to ``sweep_max_factor`` × Table 1's Δp).
    sweep_max_factor : float
        Sweep range as a multiple of Table 1's Δp.
    mesh : dict
        Overrides of the ``[mesh]`` section (e.g. coarse meshes for a quick check).
    youngs_moduli_Pa, gaps_m, separation_coefficients : tuples
        Sensitivity panel values (in-vitro, at Table 1's Δp).
    rnsp : bool
        Include RNS/P (when the package has it).
    palate : bool
        Include the soft palate (when the package has it).
    large_deformation : bool
        Run every Bernoulli case again with the large-deformation solid
        ``large_deformation_model`` (same E, ν, mesh and Δp; coupled by IQN-ILS where the
        case relaxes by Aitken or a constant factor), and the in-vitro case at Table 1's Δp
        over ``large_deformation_moduli_Pa`` with both solids.
    parting_threshold : float
        Relative difference in narrowing at which the two solids are said to part (0.01: 1 %).
    apnea : bool
        The collapse regime beyond the paper: passive and clinical Pcrit (downstream held at
        ``apnea_downstream_Pa``), the closing pressure drop (ps = 0, the paper's set-up) of
        each Bernoulli case and of the in-vitro tube at ``apnea_soft_modulus_Pa``, and the
        palate's closed branch with contact (first-order wall) with its reopening pressure.
    setup_as_built, setup_3d, setup_shell3d, setup_pressure_drops_Pa
        The in-vitro tube as built (:mod:`.setup`): the solid cylinder, the latex shells,
        (``setup_3d``) the 3D tube and (``setup_shell3d``, off by default: about 12 s more)
        the 3D latex tube around its water core, at these pressure drops (Pa; 5 Pa among
        them, where the effective modulus is matched).
    recovery, recovery_pressure_drops_Pa
        The paper's fig. 8 question (:mod:`.recovery`): Bernoulli, RNS/P with the jet and RNS/P
        with recovery through the separated region at these pressure drops (Pa). Off by
        default: a swept recovery solve takes about a minute at 600 Pa.
    parallel : bool
        Run the setup-as-built section and the in-vitro scan over E with both solids in a
        second process while this one runs the rest (where the machine has two or more CPUs
        and a process can be started; the same numbers either way).
    """

    sweep_points: int = 13
    sweep_max_factor: float = 2.0
    mesh: dict[str, float] = field(default_factory=dict)
    youngs_moduli_Pa: tuple[float, ...] = (2e4, 5e4, 1e5, 2e5, 4e5, 8e5, 1.6e6)
    gaps_m: tuple[float, ...] = (0.5e-3, 0.8e-3, 1.1e-3, 1.5e-3, 2.0e-3)
    separation_coefficients: tuple[float, ...] = (1.0, 1.05, 1.1, 1.2)
    rnsp: bool = True
    palate: bool = True
    large_deformation: bool = True
    large_deformation_model: str = "neo-hookean"
    large_deformation_moduli_Pa: tuple[float, ...] = (8e5, 2e5, 5e4, 2e4, 1e4, 5e3)
    parting_threshold: float = 0.01
    apnea: bool = True
    apnea_downstream_Pa: float = -600.0
    apnea_soft_modulus_Pa: float = 5e3
    setup_as_built: bool = True
    recovery: bool = False
    recovery_pressure_drops_Pa: tuple[float, ...] = (10.0, 50.0, 600.0)
    setup_3d: bool = True
    setup_shell3d: bool = False
    setup_pressure_drops_Pa: tuple[float, ...] = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0,
                                                  600.0)
    parallel: bool = True


#: A smoke test of the whole reproduction (``airwayfsi reproduce --quick``): coarse meshes,
#: five sweep points, two values per sensitivity panel.
QUICK = ReproduceSettings(sweep_points=5, mesh={"size_min_m": 4e-4, "size_max_m": 2e-3},
                          youngs_moduli_Pa=(5e4, 8e5), gaps_m=(0.8e-3, 1.1e-3),
                          separation_coefficients=(1.05, 1.2),
                          large_deformation_moduli_Pa=(8e5, 1e4), setup_3d=False,
                          setup_pressure_drops_Pa=(1.0, 5.0, 600.0))


@dataclass
class CaseRun:
    """One case of the reproduction: its configuration, the built case, the Table 1 state and
    the Δp sweep (from 0 to ``sweep_max_factor`` × Table 1's Δp), with the wall time (s)."""

    name: str
    config: Config
    case: Case
    table1: CoupledSolution
    sweep: SweepResult
    seconds: float


def run_case(name: str, cfg: Config, settings: ReproduceSettings,
              progress: Callable[[str], None]) -> CaseRun:
    t0 = time.perf_counter()
    progress(f"{name}: meshing and assembling")
    case = build_case(cfg)
    dp1 = cfg.fluid.pressure_drop_Pa
    dps = np.linspace(0.0, settings.sweep_max_factor * dp1, settings.sweep_points)
    progress(f"{name}: sweep of {len(dps)} pressure drops")
    sweep = case.sweep(dps)
    # Table 1's Δp is one of the sweep points (0, dp1/6, …, dp1, …): reuse its state
    at_dp1 = [p.solution for p in sweep.points if p.pressure_drop_Pa == dp1 and p.solution]
    if at_dp1:
        sol = at_dp1[0]
    else:
        progress(f"{name}: Table 1 point")
        sol = case.solve(dp1)
    return CaseRun(name, cfg, case, sol, sweep, time.perf_counter() - t0)


def sensitivity(base: Config, settings: ReproduceSettings,
                 progress: Callable[[str], None],
                 built: Case | None = None) -> list[dict[str, Any]]:
    """Table 1's steady state with E, hc and c varied one at a time. ``built``, a case built
    for ``base``, is reused (:meth:`~airwayfsi.cases.Case.reconfigured`: the same mesh and
    solid, the compliance scaled for another E) where the varied key allows it; the other
    values are built anew."""
    rows: list[dict[str, Any]] = []
    reusable = reusable_keys(base) if built is not None else frozenset()
    data = base.model_dump()
    panels: list[tuple[str, str, str, tuple[float, ...]]] = [
        ("youngs_modulus_Pa", "material", "youngs_modulus_Pa", settings.youngs_moduli_Pa),
        ("gap_m", "geometry", "gap_m", settings.gaps_m),
        ("separation_coefficient", "fluid", "separation_coefficient",
         settings.separation_coefficients),
    ]
    for label, section, key, values in panels:
        progress(f"sensitivity to {label}")
        for v in values:
            d = json.loads(json.dumps(data))
            d[section][key] = v
            cfg = config_from_dict(d)
            row: dict[str, Any] = {"parameter": label, "value": v}
            try:
                case = (built.reconfigured(cfg) if built is not None
                        and f"{section}.{key}" in reusable else build_case(cfg))
                sol = case.solve()
                row.update(outcome="converged",
                           constriction_height_m=sol.constriction_height_m,
                           constriction_height_ratio=sol.constriction_height_m
                           / sol.constriction_height_rest_m,
                           flow_rate_m3_s=sol.fluid.flow_rate_m3_s,
                           flow_rate_rigid_m3_s=sol.rigid.flow_rate_m3_s,
                           iterations=sol.iterations)
            except CouplingError as err:
                row.update(outcome=err.outcome, constriction_height_m=np.nan,
                           constriction_height_ratio=np.nan, flow_rate_m3_s=np.nan,
                           flow_rate_rigid_m3_s=np.nan, iterations=err.iterations)
            rows.append(row)
    return rows


@dataclass
class SolidModelComparison:
    """The paper's linear solid against a large-deformation one on the same case and mesh.

    ``values`` is the varied parameter (``parameter``: ``"pressure_drop_Pa"`` or
    ``"youngs_modulus_Pa"``); the narrowings ``1 − h_c/h_c,rest`` (-) of both solids at each
    value (NaN where a solve failed, its outcome in ``outcome_linear``/``outcome_large``).
    ``parting`` is the value where ``|n_large/n_linear − 1|`` first exceeds ``threshold``, in
    the order of ``values`` (interpolated linearly in Δp, logarithmically in E), or None when
    it does not within the range.
    """

    label: str
    parameter: str
    model: str
    values: np.ndarray
    narrowing_linear: np.ndarray
    narrowing_large: np.ndarray
    outcome_linear: list[str]
    outcome_large: list[str]
    threshold: float
    fixed: dict[str, float] = field(default_factory=dict)

    @property
    def relative_difference(self) -> np.ndarray:
        """``n_large / n_linear − 1`` (-); NaN where a solve failed or the linear narrowing is
        zero, except at Δp = 0 where both narrowings vanish: there it is 0, the limit (the
        difference of the two solids is O(Δp²) and the narrowing O(Δp), as
        ``tests/test_hyperelastic_wall.py`` asserts)."""
        lin = np.where(self.narrowing_linear > 0, self.narrowing_linear, np.nan)
        d = np.asarray(self.narrowing_large / lin - 1.0)
        if self.parameter == "pressure_drop_Pa":
            at_rest = (self.values == 0) & (self.narrowing_linear == 0) & (
                self.narrowing_large == 0)
            d = np.where(at_rest, 0.0, d)
        return d

    @property
    def fixed_text(self) -> str:
        """The parameters held fixed, for captions: ``"E = 8e+05 Pa"``."""
        names = {"youngs_modulus_Pa": "E", "pressure_drop_Pa": "Δp"}
        return ", ".join(f"{names.get(k, k)} = {v:g} Pa" for k, v in self.fixed.items())

    @property
    def parting(self) -> float | None:
        return first_exceeding(self.values, self.relative_difference, self.threshold,
                               log=self.parameter == "youngs_modulus_Pa")

    @property
    def largest_difference(self) -> float:
        """The largest ``|n_large/n_linear − 1|`` over the converged values (-)."""
        d = np.abs(self.relative_difference)
        return float(np.nanmax(d)) if np.any(np.isfinite(d)) else float("nan")


def first_exceeding(x: np.ndarray, d: np.ndarray, threshold: float,
                    log: bool = False) -> float | None:
    """The first ``x`` (in array order) where ``|d|`` exceeds ``threshold``, interpolated
    between that value and the previous finite one (in ``log x`` when ``log``); the value
    itself when it is the first finite one; None when ``|d|`` stays at or below it."""
    prev: int | None = None
    for i in range(len(x)):
        if not np.isfinite(d[i]):
            continue
        if abs(d[i]) > threshold:
            if prev is None:
                return float(x[i])
            a, b = abs(d[prev]), abs(d[i])
            t = (threshold - a) / (b - a)
            if log:
                return float(np.exp(np.log(x[prev]) + t * (np.log(x[i]) - np.log(x[prev]))))
            return float(x[prev] + t * (x[i] - x[prev]))
        prev = i
    return None


def _narrowing(sol: CoupledSolution) -> float:
    return 1.0 - sol.constriction_height_m / sol.constriction_height_rest_m


def scales_with_modulus(cfg: Config) -> bool:
    """Whether the steady state at (E, Δp) is exactly the one at (E', Δp·E'/E) (same
    displacement, same narrowing), E and E' two Young's moduli at the same ν.

    Every solid law here (linear, neo-Hookean, Mooney–Rivlin at a fixed fraction, SVK) has
    stresses homogeneous of degree 1 in (μ, λ), both ∝ E at fixed ν: its equilibrium under a
    load f at E is its equilibrium under f·E'/E at E'. The Bernoulli wall pressure without the
    viscous loss, with ps = 0 and no extraluminal pressure, is ``Δp`` times a function of the
    shape: ``p(x) = Δp (1/A_s² − 1/A(x)²)/(1/A_s² − 1/A0²)`` upstream of the jet, 0 past it. The
    in-vitro case has no other load (no gravity, no reference pressure)."""
    f = cfg.fluid
    return (cfg.case == "invitro" and f.model == "bernoulli" and not f.viscous_loss
            and f.outlet_pressure_Pa == 0.0 and not f.tissue_pressure_Pa)


def moduli_scan(cfg: Config, model: str, moduli: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """The narrowing ``1 − h_c/h_c,rest`` (-) of ``cfg``'s case at its Δp for each Young's
    modulus of ``moduli`` (Pa) with the solid ``model``, and each value's outcome (NaN and the
    reason where it failed).

    Where :func:`scales_with_modulus` holds, one case at the smallest modulus E' is swept over
    the pressure drops Δp·E'/E, in increasing order (the moduli decreasing), each point started
    from the last one's state (:meth:`~airwayfsi.cases.Case.sweep`: secant predictor, the
    large-deformation solid's last equilibrium and factorised tangent): the same steady states
    as one case per modulus solved from rest, to the coupling tolerance. Otherwise one case per
    modulus, each solved from rest."""
    data = cfg.model_dump()
    n = np.full(moduli.size, np.nan)
    if scales_with_modulus(cfg) and moduli.size and np.all(moduli > 0):
        e_ref = float(np.min(moduli))
        data["material"].update(model=model, youngs_modulus_Pa=e_ref)
        order = np.argsort(-moduli, kind="stable")
        dps = cfg.fluid.pressure_drop_Pa * e_ref / moduli[order]
        swept = build_case(config_from_dict(data)).sweep(dps).points
        outcome = [""] * moduli.size
        for k, point in zip(order, swept, strict=True):
            outcome[k] = point.outcome
            if point.solution is not None:
                n[k] = _narrowing(point.solution)
        return n, outcome
    outcomes: list[str] = []
    for i, e in enumerate(moduli):
        data["material"].update(model=model, youngs_modulus_Pa=float(e))
        try:
            n[i] = _narrowing(build_case(config_from_dict(data)).solve())
            outcomes.append("converged")
        except CouplingError as err:
            outcomes.append(err.outcome)
    return n, outcomes


#: The relaxation strategies that the large-deformation sweeps replace by IQN-ILS.
FIXED_POINT = ("aitken", "constant")


def moduli_comparison(label: str, cfg: Config,
                      settings: ReproduceSettings) -> SolidModelComparison:
    """The case ``cfg`` (the in-vitro case) at its Δp over
    ``settings.large_deformation_moduli_Pa`` with both solids (:func:`moduli_scan` each)."""
    model = settings.large_deformation_model
    moduli = np.asarray(settings.large_deformation_moduli_Pa, dtype=float)
    n: dict[str, np.ndarray] = {}
    outcomes: dict[str, list[str]] = {}
    for m in ("linear", model):
        n[m], outcomes[m] = moduli_scan(cfg, m, moduli)
    return SolidModelComparison(
        label, "youngs_modulus_Pa", model, moduli, n["linear"], n[model], outcomes["linear"],
        outcomes[model], settings.parting_threshold,
        {"pressure_drop_Pa": cfg.fluid.pressure_drop_Pa})


@dataclass(frozen=True)
class ModuliJob:
    """What :func:`moduli_job` returns: the comparison (None if it failed) and why it
    failed."""

    result: SolidModelComparison | None
    error: str


def moduli_job(label: str, base: dict[str, Any], settings: ReproduceSettings) -> ModuliJob:
    """:func:`moduli_comparison` of the case built from the configuration ``base`` (a dict,
    so that the job can run in another process: it returns data only); an
    :class:`~airwayfsi.errors.AirwayFSIError` is returned as ``error``."""
    try:
        return ModuliJob(moduli_comparison(label, config_from_dict(base), settings), "")
    except AirwayFSIError as err:
        return ModuliJob(None, f"{type(err).__name__}: {err}")


def solid_model_comparison(runs: dict[str, CaseRun], settings: ReproduceSettings,
                           progress: Callable[[str], None],
                           moduli: bool = True) -> list[SolidModelComparison]:
    """Every Bernoulli case's Δp sweep again with the large-deformation solid, and (with
    ``moduli``) the in-vitro case at Table 1's Δp over ``settings.large_deformation_moduli_Pa``
    with both solids, after that case's sweep (:func:`moduli_comparison`; without
    ``moduli`` the caller computes it, e.g. in a second process, and puts it there)."""
    model = settings.large_deformation_model
    out: list[SolidModelComparison] = []
    for label, run in runs.items():
        if run.config.fluid.model != "bernoulli":
            continue
        progress(f"{label}: sweep with the {model} solid")
        data = run.config.model_dump()
        data["material"]["model"] = model
        if data["coupling"]["strategy"] in FIXED_POINT:
            # the same steady states (to the coupling tolerance) in fewer solid solves: the
            # palate's sweep 72 iterations against Aitken's 119 (benchmarks/RESULTS.md §12)
            data["coupling"]["strategy"] = "iqn-ils"
        large = build_case(config_from_dict(data)).sweep(run.sweep.column("pressure_drop_Pa"))
        out.append(SolidModelComparison(
            label, "pressure_drop_Pa", model, run.sweep.column("pressure_drop_Pa"),
            1.0 - run.sweep.column("constriction_height_ratio"),
            1.0 - large.column("constriction_height_ratio"),
            [p.outcome for p in run.sweep.points], [p.outcome for p in large.points],
            settings.parting_threshold,
            {"youngs_modulus_Pa": run.config.material.youngs_modulus_Pa}))
        if not moduli or run.config.case != "invitro" or not settings.large_deformation_moduli_Pa:
            continue
        progress(f"{label}: both solids over E at Table 1")
        out.append(moduli_comparison(label, run.config, settings))
    return out


@dataclass
class ApneaRun:
    """The collapse regime of one case: its critical closing pressures and closing pressure
    drop, each a result or the sentence saying why there is none.

    ``closed`` is a converged closed state (in contact) below the reopening pressure, for the
    figure of the wall in contact, when the case was run with contact.
    """

    label: str
    case: Case
    passive: PassivePcrit | None
    passive_note: str
    clinical: ClinicalPcrit | None
    clinical_note: str
    closing: ClosureBoundary | None
    closing_note: str
    closed: CoupledSolution | None = None
    seconds: float = 0.0


def _apnea_run(label: str, case: Case, settings: ReproduceSettings, closing_max_Pa: float,
               progress: Callable[[str], None], clinical: bool = True) -> ApneaRun:
    t0 = time.perf_counter()
    progress(f"apnea: {label}")
    passive = clin = closing = None
    notes = ["", "", ""]
    case.ensure_compliance()  # the searches below take thousands of wall responses
    try:
        passive = case.passive_pcrit()
    except PcritError as err:
        notes[0] = str(err)
    if clinical:
        try:
            clin = case.pcrit(settings.apnea_downstream_Pa)
        except PcritError as err:
            notes[1] = str(err)
    else:
        notes[1] = "not computed"
    try:
        closing = closing_upstream_pressure(
            case.wall, case.fluid, 0.0, 0.01 * closing_max_Pa, closing_max_Pa,
            coupling_settings(case.config.coupling), case.relaxation, steps=20)
    except PcritError as err:
        notes[2] = str(err)
    closed = None
    if clin is not None and clin.reopening is not None:
        ps = clin.downstream_pressure_Pa
        p = clin.reopening.pressure_Pa - 0.1 * (clin.reopening.pressure_Pa - ps)
        sol = solve_coupled(case.wall, case.fluid, p - ps, ps,
                            coupling_settings(case.config.coupling), case.relaxation())
        closed = sol if sol.closed else None
    return ApneaRun(label, case, passive, notes[0], clin, notes[1], closing, notes[2], closed,
                    time.perf_counter() - t0)


def apnea(runs: dict[str, CaseRun], settings: ReproduceSettings,
          progress: Callable[[str], None]) -> list[ApneaRun]:
    """The collapse regime of the reproduction's Bernoulli cases (their built cases reused),
    of the in-vitro tube at ``settings.apnea_soft_modulus_Pa`` and of the palate on its
    first-order wall with contact (:class:`ReproduceSettings`)."""
    out: list[ApneaRun] = []
    bern = runs["in-vitro, Bernoulli"]
    dp1 = bern.config.fluid.pressure_drop_Pa
    top = settings.sweep_max_factor * dp1
    out.append(_apnea_run("in-vitro, Bernoulli", bern.case, settings, top, progress))
    soft = bern.config.model_dump()
    soft["material"]["youngs_modulus_Pa"] = settings.apnea_soft_modulus_Pa
    e_soft = settings.apnea_soft_modulus_Pa
    out.append(_apnea_run(f"in-vitro, Bernoulli, E = {e_soft:g} Pa",
                          build_case(config_from_dict(soft)), settings, 4000.0, progress,
                          clinical=False))
    pal = runs.get("soft palate, Bernoulli")
    if pal is not None:
        dp_pal = settings.sweep_max_factor * pal.config.fluid.pressure_drop_Pa
        out.append(_apnea_run("soft palate, Bernoulli", pal.case, settings, dp_pal, progress))
        contact = pal.config.model_dump()
        contact["wall"]["geometry"] = "linearised"
        contact["coupling"]["contact"] = True
        out.append(_apnea_run("soft palate, Bernoulli, first-order wall with contact",
                              build_case(config_from_dict(contact)), settings, dp_pal,
                              progress))
    return out
