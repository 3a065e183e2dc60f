"""Reproduce the paper's section 3: every case, figure and claim, with a report a reader checks.

``reproduce(out, settings)`` runs

* the in-vitro case at Table 1 with Bernoulli: the rest and deformed cylinder (figs 6–7), the
  normalised constriction height vs Δp (fig. 8), flow rate vs Δp for rigid and deformable
  walls (fig. 9); with RNS/P too when that model is available (fig. 8, second curve);
* the soft palate at Table 1 (fig. 10 and its flow-limitation curve) when that case is
  available;
* a sensitivity panel at Table 1's Δp: E, hc and c varied one at a time;

checks each qualitative claim of the paper's sections 3–4 from the computed numbers, and writes
``report.md``, a self-contained ``report.html``, the figures (PNG) and the data behind every
figure (CSV), plus ``numbers.json`` (the key numbers, for regression tests). Everything is
deterministic. Progress is reported through a callback.
"""

from __future__ import annotations

import base64
import html
import json
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from ._version import __version__
from .cases import Case, build_case
from .config import Config, ConfigError, config_from_dict
from .coupling import CouplingError
from .io import atomic_directory, write_csv, write_json
from .study import SweepResult

PAPER_TABLE1 = {
    "in-vitro": {"pressure_drop_Pa": 600.0, "separation_coefficient": 1.05,
                 "constriction_height_m": 1.1e-3, "youngs_modulus_Pa": 8e5,
                 "poisson_ratio": 0.499},
    "soft palate": {"pressure_drop_Pa": 70.0, "separation_coefficient": 1.2,
                    "constriction_height_m": 8.5e-3, "youngs_modulus_Pa": 5e4,
                    "poisson_ratio": 0.499},
}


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
    """

    sweep_points: int = 13
    sweep_max_factor: float = 2.0
    mesh: dict[str, float] = field(default_factory=dict)
    youngs_moduli_Pa: tuple[float, ...] = (2e4, 5e4, 1e5, 2e5, 4e5, 8e5, 1.6e6)
    gaps_m: tuple[float, ...] = (0.5e-3, 0.8e-3, 1.1e-3, 1.5e-3, 2.0e-3)
    separation_coefficients: tuple[float, ...] = (1.0, 1.05, 1.1, 1.2)
    rnsp: bool = True
    palate: bool = True


@dataclass
class Claim:
    """One qualitative statement of the paper, checked against the numbers."""

    statement: str
    holds: bool
    evidence: str


@dataclass
class _Run:
    name: str
    config: Config
    case: Case
    table1: Any
    sweep: SweepResult
    seconds: float


def _available(data: dict[str, Any]) -> Config | None:
    try:
        return config_from_dict(data)
    except ConfigError:
        return None


def _run_case(name: str, cfg: Config, settings: ReproduceSettings,
              progress: Callable[[str], None]) -> _Run:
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
    return _Run(name, cfg, case, sol, sweep, time.perf_counter() - t0)


def _png(fig: Any, path: Path) -> None:
    from .plotting import save

    save(fig, path)


def _cylinder_figure(run: _Run, deformed: bool, magnification: float) -> Any:
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    mesh = run.case.mesh
    p = mesh.p[:, : mesh.nvertices] * 1e3
    title = "at rest"
    if deformed:
        state = run.case.solid_state(run.table1)
        u, _ = run.case.solid.vertex_fields(state)
        p = p + magnification * u * 1e3
        title = (f"deformed, Δp = {run.table1.pressure_drop_Pa:g} Pa "
                 f"(displacement × {magnification:g})")
    fig, ax = plt.subplots(figsize=(5.2, 5.6))
    ax.triplot(Triangulation(p[0], p[1], mesh.t.T), lw=0.25, color="b" if not deformed else "m")
    if deformed:  # the rest outline for comparison
        r = run.case.geometry.radius_m * 1e3
        th = np.linspace(0, 2 * np.pi, 400)
        ax.plot(r * np.cos(th), r + r * np.sin(th), "b-", lw=1.0, label="at rest")
        ax.legend(loc="lower right")
    top = run.case.geometry.channel_height_m * 1e3
    ax.axhline(top, color="k", lw=1.5)
    ax.axhline(0, color="k", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"In-vitro cylinder {title}")
    return fig


def _curve_csv(run: _Run, path: Path) -> None:
    from .io import curve_columns

    write_csv(path, curve_columns(run.sweep))


def _claims(runs: dict[str, _Run]) -> list[Claim]:
    out: list[Claim] = []
    for label, run in runs.items():
        ratio = run.sweep.column("constriction_height_ratio")
        ok = bool(np.all(np.isfinite(ratio)) and np.all(np.diff(ratio) < 0))
        out.append(Claim(
            f"{label}: the constriction narrows as Δp grows (paper §3)", ok,
            f"h_c/h_c,rest from {ratio[0]:.6f} at {run.sweep.points[0].pressure_drop_Pa:g} Pa "
            f"to {np.nanmin(ratio):.6f} at {run.sweep.points[-1].pressure_drop_Pa:g} Pa, "
            f"{'strictly decreasing' if ok else 'not monotone'}"))
        q = run.sweep.column("flow_rate_m3_s")
        qr = run.sweep.column("flow_rate_rigid_m3_s")
        dp = run.sweep.column("pressure_drop_Pa")
        below = bool(np.all(q[1:] < qr[1:]))
        slope_ratio = np.diff(q) / np.diff(qr)
        falling = bool(np.all(np.diff(slope_ratio) < 0))
        out.append(Claim(
            f"{label}: flow limitation — the deformable flow rate falls below the rigid one, "
            "with a slope that drops faster (paper §3, fig. 9)", below and falling,
            f"φ/φ_rigid = {q[-1] / qr[-1]:.6f} at {dp[-1]:g} Pa; slope ratio "
            f"dφ/dφ_rigid from {slope_ratio[0]:.6f} to {slope_ratio[-1]:.6f}"
            f"{'' if falling else ' (not monotone)'}"))
    if "in-vitro, Bernoulli" in runs and "in-vitro, RNS/P" in runs:
        b, r = runs["in-vitro, Bernoulli"], runs["in-vitro, RNS/P"]
        nb = 1 - b.table1.constriction_height_m / b.table1.constriction_height_rest_m
        nr = 1 - r.table1.constriction_height_m / r.table1.constriction_height_rest_m
        same_sign = nb > 0 and nr > 0
        diff = abs(nr - nb) / max(abs(nb), 1e-300)
        rb = b.sweep.column("constriction_height_ratio")
        rr = r.sweep.column("constriction_height_ratio")
        both_monotone = bool(np.all(np.diff(rb) < 0) and np.all(np.diff(rr) < 0))
        evidence = (f"narrowing at {b.table1.pressure_drop_Pa:g} Pa: Bernoulli {nb * 100:.4f} %, "
                    f"RNS/P {nr * 100:.4f} %; relative difference {diff * 100:.2f} %")
        out.append(Claim(
            "Bernoulli and RNS/P give the same qualitative behaviour: both narrow the "
            "constriction, monotonically in Δp (paper §3–4)", same_sign and both_monotone,
            evidence))
        out.append(Claim(
            "Bernoulli and RNS/P differ significantly (taken here as > 5 %) in the "
            "constriction-height change (paper §4, fig. 8)", diff > 0.05,
            evidence + "; with this reconstruction (RNS/P started at h = k·hc from a Bernoulli "
            "inlet region, free jet past separation) the two models nearly coincide"))
    return out


def _sensitivity(base: Config, settings: ReproduceSettings,
                 progress: Callable[[str], None]) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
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
                sol = build_case(cfg).solve()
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


def _sensitivity_figure(rows: list[dict[str, Any]]) -> Any:
    import matplotlib.pyplot as plt

    params = ["youngs_modulus_Pa", "gap_m", "separation_coefficient"]
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5))
    for j, prm in enumerate(params):
        sel = [r for r in rows if r["parameter"] == prm]
        v = np.array([r["value"] for r in sel]) * (1e3 if prm == "gap_m" else 1.0)
        axes[0, j].plot(v, [1 - r["constriction_height_ratio"] for r in sel], "bo-")
        axes[0, j].set_ylabel("1 − h_c/h_c,rest")
        axes[1, j].plot(v, [r["flow_rate_m3_s"] * 1e3 for r in sel], "bo-", label="deformable")
        axes[1, j].plot(v, [r["flow_rate_rigid_m3_s"] * 1e3 for r in sel], "k--", label="rigid")
        axes[1, j].set_ylabel("φ (L/s)")
        axes[1, j].set_xlabel({"youngs_modulus_Pa": "E (Pa)", "gap_m": "hc (mm)",
                               "separation_coefficient": "c (-)"}[prm])
        if prm == "youngs_modulus_Pa":
            axes[0, j].set_xscale("log")
            axes[0, j].set_yscale("log")
            axes[1, j].set_xscale("log")
        axes[1, j].legend()
        for a in axes[:, j]:
            a.grid(alpha=0.3)
    fig.suptitle("In-vitro sensitivity at Δp = 600 Pa (one parameter varied at a time)")
    fig.tight_layout()
    return fig


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "airwayfsi": __version__}
    for pkg in ("numpy", "scipy", "scikit-fem", "gmsh", "meshio", "matplotlib", "pydantic",
                "numba"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _assumptions(runs: dict[str, _Run]) -> list[tuple[str, str, str]]:
    rows: list[tuple[str, str, str]] = []
    for label, run in runs.items():
        c = run.config
        if c.case == "invitro":
            g = c.geometry
            rows += [
                (label, "cylinder radius R", f"{g.radius_m * 1e3:g} mm (assumed)"),
                (label, "channel width w", f"{g.width_m * 1e3:g} mm (assumed, square pipe)"),
                (label, "upper wall", "rigid, flat, at 2R + hc = "
                 f"{(2 * g.radius_m + g.gap_m) * 1e3:g} mm (assumed)"),
                (label, "support", "lower half of the cylinder clamped (assumed rigid cradle)"),
            ]
        if c.case == "palate":
            pc = c.palate
            rows += [
                (label, "velum", "synthetic default shape (model-defaults §2; the paper's "
                 "traced contour is not published)" if pc.source == "default" else
                 f"{pc.source}: {pc.velum_file}"),
                (label, "minimum gap at rest hc", f"{pc.gap_m * 1e3:g} mm (pharyngeal wall "
                 f"{'placed to give it' if pc.place_pharynx else 'as given'})"),
                (label, "channel width w", f"{pc.width_m * 1e3:g} mm (assumed)"),
                (label, "inlet area A0", "w × gap at the first station" if pc.inlet_height_m
                 is None else f"w × {pc.inlet_height_m * 1e3:g} mm"),
                (label, "other faces", "reference pressure "
                 f"{'ps' if pc.reference_pressure_Pa is None else pc.reference_pressure_Pa}"),
                (label, "support", "root (attached to the hard palate) clamped"),
            ]
        rows += [
            (label, "material", f"linear elastic, E = {c.material.youngs_modulus_Pa:g} Pa, "
             f"ν = {c.material.poisson_ratio:g}, plane strain, small deformations"),
            (label, "elements", f"{c.material.element}, curved 6-node triangles, "
             f"{run.case.mesh.nelements} elements, {run.case.solid.ndofs} dofs"),
            (label, "fluid grid", f"{run.case.wall.x_m.size} stations on the wetted surface"),
            (label, "air", f"ρ = {c.fluid.density_kg_m3:g} kg/m³, μ = {c.fluid.viscosity_Pa_s:g}"
             " Pa·s (assumed)"),
            (label, "outlet pressure ps", f"{c.fluid.outlet_pressure_Pa:g} Pa (gauge)"),
            (label, "coupling", f"{c.coupling.strategy}, tolerance "
             f"{c.coupling.tolerance_displacement:g} on the displacement change"),
        ]
    rows.append(("all", "further choices", "see docs/assumptions.md"))
    return rows


def reproduce(out: str | Path, settings: ReproduceSettings | None = None,
              progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run everything and write the report into ``out`` (atomically); returns the key numbers."""
    settings = settings or ReproduceSettings()
    say = progress or (lambda _msg: None)
    t_start = time.perf_counter()
    base = {"mesh": dict(settings.mesh)} if settings.mesh else {}
    runs: dict[str, _Run] = {}
    skipped: list[str] = []
    cfg_b = config_from_dict(base)
    runs["in-vitro, Bernoulli"] = _run_case("in-vitro, Bernoulli", cfg_b, settings, say)
    if settings.rnsp:
        cfg_r = _available({**base, "fluid": {"model": "rnsp"}})
        if cfg_r is None:
            skipped.append("in-vitro, RNS/P: the RNS/P model is not available in this version")
        else:
            try:
                runs["in-vitro, RNS/P"] = _run_case("in-vitro, RNS/P", cfg_r, settings, say)
            except Exception as err:  # noqa: BLE001 - reported in the report, not hidden
                skipped.append(f"in-vitro, RNS/P: failed ({type(err).__name__}: {err})")
    if settings.palate:
        cfg_p = _available({"case": "palate"})
        if cfg_p is None:
            skipped.append("soft palate: the palate case is not available in this version")
        else:
            try:
                runs["soft palate, Bernoulli"] = _run_case("soft palate, Bernoulli", cfg_p,
                                                           settings, say)
            except Exception as err:  # noqa: BLE001 - reported in the report, not hidden
                skipped.append(f"soft palate: failed ({type(err).__name__}: {err})")
    sens = _sensitivity(cfg_b, settings, say)
    claims = _claims(runs)
    numbers = _numbers(runs, sens)
    say("writing the report")
    from . import plotting

    with atomic_directory(out) as tmp:
        figs: list[tuple[str, str]] = []
        bern = runs["in-vitro, Bernoulli"]
        state = bern.case.solid_state(bern.table1)
        umax = float(np.max(np.abs(state.displacement)))
        target = 0.1 * bern.config.geometry.radius_m / umax  # largest displacement → 0.1 R
        decade = 10 ** np.floor(np.log10(target))
        mag = float(max(m * decade for m in (1, 2, 5) if m * decade <= target))
        _png(_cylinder_figure(bern, False, 1.0), tmp / "fig6_invitro_rest.png")
        _png(_cylinder_figure(bern, True, mag), tmp / "fig7_invitro_deformed.png")
        figs += [("fig6_invitro_rest.png", "In-vitro cylinder at rest (paper fig. 6)"),
                 ("fig7_invitro_deformed.png", f"Deformed at Table 1 (fig. 7), displacement "
                  f"× {mag:g}")]
        rnsp = runs.get("in-vitro, RNS/P")
        _png(plotting.constriction_comparison_figure(bern.sweep, rnsp.sweep) if rnsp
             else plotting.constriction_figure(bern.sweep), tmp / "fig8_constriction_height.png")
        figs.append(("fig8_constriction_height.png", "Normalised constriction height vs Δp "
                     "(paper fig. 8)"))
        _png(plotting.flow_rate_figure(bern.sweep, "In-vitro flow rate (paper fig. 9)"),
             tmp / "fig9_flow_rate.png")
        figs.append(("fig9_flow_rate.png", "Flow rate vs Δp, rigid (dashed) and deformable "
                     "(solid) walls (paper fig. 9)"))
        for label, run in runs.items():
            slug = label.replace(", ", "_").replace(" ", "-").replace("/", "").lower()
            _curve_csv(run, tmp / f"curve_{slug}.csv")
            write_csv(tmp / f"profile_{slug}.csv", {
                "x_m": run.table1.x_m, "h_rest_m": run.table1.h_rest_m,
                "h_m": run.table1.gap_m, "p_Pa": run.table1.fluid.pressure_Pa})
        if "soft palate, Bernoulli" in runs:
            pal = runs["soft palate, Bernoulli"]
            _png(plotting.flow_rate_figure(pal.sweep, "Soft palate flow rate"),
                 tmp / "palate_flow_rate.png")
            figs.append(("palate_flow_rate.png", "Soft palate: flow rate vs Δp"))
            sub = tmp / "palate_table1"
            sub.mkdir()
            pal.case.write_outputs(sub, pal.table1, pal.case.solid_state(pal.table1))
            if (sub / "velum.png").is_file():
                figs.append(("palate_table1/velum.png", "Velum at rest and deformed at Table 1, "
                             "with the posterior pharyngeal wall (paper fig. 10; data: "
                             "palate_table1/contour.csv, channel.csv)"))
        write_csv(tmp / "sensitivity.csv", {k: [r[k] for r in sens] for k in sens[0]})
        _png(_sensitivity_figure(sens), tmp / "sensitivity.png")
        figs.append(("sensitivity.png", "Sensitivity of the in-vitro result to E, hc and c"))
        elapsed = time.perf_counter() - t_start
        meta = {"run_time_s": elapsed, "versions": _versions(), "skipped": skipped}
        write_json(tmp / "numbers.json", {**numbers, "claims": [c.__dict__ for c in claims]})
        md = _markdown(runs, claims, sens, figs, meta)
        (tmp / "report.md").write_text(md, encoding="utf-8")
        (tmp / "report.html").write_text(_html(md, tmp, figs), encoding="utf-8")
    return {**numbers, "claims": claims, "skipped": skipped}


def _numbers(runs: dict[str, _Run], sens: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for label, run in runs.items():
        s = run.table1
        out[label] = {
            "pressure_drop_Pa": s.pressure_drop_Pa,
            "constriction_height_m": s.constriction_height_m,
            "constriction_height_rest_m": s.constriction_height_rest_m,
            "constriction_height_ratio": s.constriction_height_m / s.constriction_height_rest_m,
            "flow_rate_m3_s": s.fluid.flow_rate_m3_s,
            "flow_rate_rigid_m3_s": s.rigid.flow_rate_m3_s,
            "separation_x_m": s.fluid.separation_x_m,
            "iterations": s.iterations,
            "sweep_max_ratio_drop": float(1 - np.nanmin(run.sweep.column(
                "constriction_height_ratio"))),
        }
    out["sensitivity"] = [{k: r[k] for k in ("parameter", "value", "constriction_height_ratio",
                                             "flow_rate_m3_s")} for r in sens]
    return out


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _markdown(runs: dict[str, _Run], claims: list[Claim], sens: list[dict[str, Any]],
              figs: list[tuple[str, str]], meta: dict[str, Any]) -> str:
    parts = ["# Reproduction of Chouly et al., *Reproduction of hypopnea phenomenon using a "
             "physical and numerical model*, section 3", "",
             f"airwayfsi {__version__}; run time {meta['run_time_s']:.1f} s.", ""]
    parts += ["## Table 1: the paper's parameters and the values used", ""]
    rows = []
    for case_name, vals in PAPER_TABLE1.items():
        run = next((r for k, r in runs.items() if k.startswith(case_name)), None)
        if run is None:
            continue
        c = run.config
        used = {"pressure_drop_Pa": c.fluid.pressure_drop_Pa,
                "separation_coefficient": c.fluid.separation_coefficient,
                "constriction_height_m": run.table1.constriction_height_rest_m,
                "youngs_modulus_Pa": c.material.youngs_modulus_Pa,
                "poisson_ratio": c.material.poisson_ratio}
        for k, v in vals.items():
            rows.append([case_name, k, f"{v:g}", f"{used[k]:g}"])
    parts += [_table(["case", "parameter", "paper", "used"], rows), ""]
    parts += ["## Assumptions", "", _table(["case", "quantity", "value"],
                                           [list(r) for r in _assumptions(runs)]), ""]
    parts += ["## Claims of the paper, checked", ""]
    parts += [_table(["claim", "verdict", "numbers"],
                     [[c.statement, "**holds**" if c.holds else "**does not hold**", c.evidence]
                      for c in claims]), ""]
    parts += ["## Results at Table 1", ""]
    res_rows = []
    for label, run in runs.items():
        s = run.table1
        res_rows.append([label, f"{s.pressure_drop_Pa:g}", f"{s.constriction_height_rest_m:.6e}",
                         f"{s.constriction_height_m:.6e}",
                         f"{(1 - s.constriction_height_m / s.constriction_height_rest_m) * 100:.4f}"
                         ,
                         f"{s.rigid.flow_rate_m3_s:.6e}", f"{s.fluid.flow_rate_m3_s:.6e}",
                         str(s.iterations), f"{run.seconds:.2f}"])
    parts += [_table(["case", "Δp (Pa)", "h_c rest (m)", "h_c (m)", "narrowing (%)",
                      "φ rigid (m³/s)", "φ (m³/s)", "iterations", "time (s)"], res_rows), ""]
    parts += ["## Sensitivity (in-vitro, Δp = 600 Pa)", "",
              "The effective stiffness of a water-filled latex tube is uncertain (published "
              "effective moduli are tens of kPa, far below the latex's 8e5 Pa), so E is varied "
              "over two decades; hc and c one at a time.", ""]
    parts += [_table(["parameter", "value", "outcome", "h_c/h_c,rest", "φ (m³/s)",
                      "φ rigid (m³/s)"],
                     [[r["parameter"], f"{r['value']:g}", r["outcome"],
                       f"{r['constriction_height_ratio']:.6f}", f"{r['flow_rate_m3_s']:.6e}",
                       f"{r['flow_rate_rigid_m3_s']:.6e}"] for r in sens]), ""]
    parts += ["## Figures", ""]
    for name, caption in figs:
        parts += [f"![{caption}]({name})", "", f"*{caption}* (data: CSV files alongside)", ""]
    parts += ["## Mesh, grids and solver", ""]
    for label, run in runs.items():
        parts.append(f"- {label}: {run.case.mesh.nelements} elements, "
                     f"{run.case.solid.ndofs} dofs, {run.case.wall.x_m.size} fluid stations; "
                     f"sweep {len(run.sweep.points)} points, "
                     f"{sum(p.iterations for p in run.sweep.points)} coupling iterations")
    if meta["skipped"]:
        parts += ["", "## Not run", ""] + [f"- {s}" for s in meta["skipped"]]
    parts += ["", "## Versions", "", _table(["package", "version"],
                                            [[k, v] for k, v in meta["versions"].items()]), ""]
    return "\n".join(parts) + "\n"


def _html(md: str, folder: Path, figs: list[tuple[str, str]]) -> str:
    """A self-contained HTML page: the markdown's tables and text, figures embedded."""
    body: list[str] = []
    in_table = False
    for line in md.splitlines():
        if line.startswith("|"):
            cells = [html.escape(c.strip()).replace("**", "") for c in line.strip("|").split("|")]
            if set(line.replace("|", "").strip()) <= {"-"}:
                continue
            if not in_table:
                body.append("<table>")
                in_table = True
                body.append("<tr>" + "".join(f"<th>{c}</th>" for c in cells) + "</tr>")
            else:
                body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
            continue
        if in_table:
            body.append("</table>")
            in_table = False
        if line.startswith("!["):
            name = line[line.rindex("](") + 2: line.rindex(")")]
            data = base64.b64encode((folder / name).read_bytes()).decode()
            body.append(f'<img src="data:image/png;base64,{data}" style="max-width:100%">')
        elif line.startswith("# "):
            body.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("- "):
            body.append(f"<li>{html.escape(line[2:])}</li>")
        elif line.strip():
            body.append(f"<p>{html.escape(line).replace('*', '')}</p>")
    if in_table:
        body.append("</table>")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:"
             "collapse}td,th{border:1px solid #aaa;padding:3px 6px;font-size:90%}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>airwayfsi reproduction"
            f"</title><style>{style}</style></head><body>{''.join(body)}</body></html>\n")
