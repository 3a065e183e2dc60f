"""The reproduction's report: Table 1 against the values used, the assumptions, the claims,
the results, the sensitivity, the figures, mesh and solver details, versions — as Markdown and
as a self-contained HTML page (figures embedded), and the key numbers (``numbers.json``)."""

from __future__ import annotations

import base64
import html
import platform
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from .claims import Claim
from .recovery import RecoveryRow
from .runs import ApneaRun, CaseRun, SolidModelComparison
from .setup import SetupAsBuilt

PAPER_TABLE1 = {
    "in-vitro": {"pressure_drop_Pa": 600.0, "separation_coefficient": 1.05,
                 "constriction_height_m": 1.1e-3, "youngs_modulus_Pa": 8e5,
                 "poisson_ratio": 0.499},
    "soft palate": {"pressure_drop_Pa": 70.0, "separation_coefficient": 1.2,
                    "constriction_height_m": 8.5e-3, "youngs_modulus_Pa": 5e4,
                    "poisson_ratio": 0.499},
}


#: How the report names the solid models (``material.model``).
MATERIAL_NAMES = {"linear": "linear", "neo-hookean": "neo-Hookean",
                  "mooney-rivlin": "Mooney–Rivlin", "svk": "St Venant–Kirchhoff"}


def versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "airwayfsi": __version__}
    for pkg in ("numpy", "scipy", "scikit-fem", "gmsh", "meshio", "matplotlib", "pydantic",
                "numba"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def assumptions(runs: dict[str, CaseRun]) -> list[tuple[str, str, str]]:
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
            (label, "fluid grid", f"{run.table1.x_m.size} stations on the wetted surface"),
            (label, "air", f"ρ = {c.fluid.density_kg_m3:g} kg/m³, μ = {c.fluid.viscosity_Pa_s:g}"
             " Pa·s (assumed)"),
            (label, "outlet pressure ps", f"{c.fluid.outlet_pressure_Pa:g} Pa (gauge)"),
            (label, "coupling", f"{c.coupling.strategy}, tolerance "
             f"{c.coupling.tolerance_displacement:g} on the displacement change"),
        ]
    rows.append(("all", "further choices", "see docs/assumptions.md"))
    return rows


def key_numbers(runs: dict[str, CaseRun], sens: list[dict[str, Any]],
                solids: list[SolidModelComparison] | None = None) -> dict[str, Any]:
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
    out["solid_models"] = [{
        "case": c.label, "parameter": c.parameter, "model": c.model,
        "values": c.values.tolist(), "narrowing_linear": c.narrowing_linear.tolist(),
        "narrowing_large": c.narrowing_large.tolist(), "threshold": c.threshold,
        "parting": c.parting, "largest_difference": c.largest_difference}
        for c in solids or []]
    return out


def solid_model_section(solids: list[SolidModelComparison]) -> list[str]:
    """The report's comparison of the paper's linear solid with the large-deformation one."""
    if not solids:
        return []
    model = MATERIAL_NAMES.get(solids[0].model, solids[0].model)
    parts = ["## The paper's linear solid against a large-deformation solid", "",
             f"The paper's solid is linear elastic (small deformations). Here each Bernoulli case "
             f"is run again with a nearly incompressible {model} solid (total Lagrangian, mixed "
             "u–p Taylor–Hood, the wall pressure a follower load on the deformed surface; same "
             "E, ν, mesh and Δp). Both walls are measured the same way (the exact deformed "
             "surface). The two *part* where the narrowings differ by more than "
             f"{100 * solids[0].threshold:g} % (relative).", ""]
    for c in solids:
        name = "Δp" if c.parameter == "pressure_drop_Pa" else "E"
        unit = "Pa"
        fixed = c.fixed_text
        rows = []
        for v, a, b, d, oa, ob in zip(c.values, c.narrowing_linear, c.narrowing_large,
                                      c.relative_difference, c.outcome_linear, c.outcome_large,
                                      strict=True):
            rows.append([f"{v:g}", f"{100 * a:.4f}" if np.isfinite(a) else oa,
                         f"{100 * b:.4f}" if np.isfinite(b) else ob,
                         f"{100 * d:+.3f}" if np.isfinite(d) else "–"])
        parting = c.parting
        verdict = (f"they part by {100 * c.threshold:g} % at {name} ≈ {parting:.3g} {unit}"
                   if parting is not None else
                   f"they stay within {100 * c.threshold:g} % over the whole range (largest "
                   f"difference {100 * c.largest_difference:.3f} %)")
        parts += [f"**{c.label}, {name} varied ({fixed})**: {verdict}.", "",
                  _table([f"{name} ({unit})", "narrowing, linear (%)",
                          f"narrowing, {model} (%)", "relative difference (%)"], rows), ""]
    return parts


def _closing_text(run: ApneaRun) -> str:
    b = run.closing
    if b is None:
        return "none: " + run.closing_note.split(": ", 1)[-1]
    if b.beyond == "closed" or b.continuous:
        return f"closes at Δp = {b.pressure_Pa:.4g} Pa (x = {b.closure_x_m * 1e3:.3g} mm)"
    return (f"the open branch ends at Δp = {b.pressure_Pa:.4g} Pa without closing (smallest "
            f"gap {b.gap_before_m * 1e3:.3g} mm; {b.beyond} beyond)")


def apnea_numbers(runs: list[ApneaRun]) -> list[dict[str, Any]]:
    """The collapse regime's numbers for ``numbers.json`` (None where not found; no timings,
    so that two runs write the same file)."""
    out = []
    for r in runs:
        c = r.clinical
        out.append({
            "case": r.label,
            "passive_pcrit_Pa": None if r.passive is None else r.passive.pressure_Pa,
            "clinical_pcrit_Pa": None if c is None else c.pressure_Pa,
            "starling_pcrit_Pa": None if c is None or c.starling is None
            else c.starling.pcrit_Pa,
            "reopening_Pa": None if c is None or c.reopening is None
            else c.reopening.pressure_Pa,
            "closing_pressure_drop_Pa": None if r.closing is None else r.closing.pressure_Pa,
            "closes": None if r.closing is None else (r.closing.beyond == "closed"
                                                       or r.closing.continuous)})
    return out


def apnea_section(runs: list[ApneaRun], downstream_Pa: float) -> list[str]:
    """The report's collapse-regime section: a table per case and what it means."""
    if not runs:
        return []
    rows = []
    for r in runs:
        c = r.clinical
        passive = (f"{r.passive.pressure_Pa:.4g} Pa" if r.passive is not None
                   else "not found: " + r.passive_note.split(": ", 1)[-1])
        if c is None:
            clinical = r.clinical_note.split(": ", 1)[-1] or "not computed"
            starling = reopen = "—"
        else:
            clinical = f"{c.pressure_Pa:.4g} Pa"
            starling = (f"{c.starling.pcrit_Pa:.4g} Pa (R_us {c.starling.resistance_Pa_s_m3:.3g}"
                        f" Pa·s/m³, r² {c.starling.r_squared:.3f})" if c.starling is not None
                        else c.starling_note)
            if c.reopening is None:
                reopen = "— (contact off)" if "contact is off" in c.reopening_note else (
                    c.reopening_note)
            else:
                h = c.hysteresis_Pa or 0.0
                reopen = (f"{c.reopening.pressure_Pa:.4g} Pa: "
                          + (f"hysteresis {h:.3g} Pa" if h > 0 else
                             f"no steady state over {-h:.3g} Pa between the branches"))
        rows.append([r.label, passive, clinical, starling, reopen, _closing_text(r),
                     f"{r.seconds:.2f}"])
    return ["## Beyond the paper: closure (apnea) and the critical closing pressure", "",
            "Passive Pcrit: the uniform intraluminal pressure, no flow, at which the lumen "
            f"closes. Clinical Pcrit: the upstream (nasal) pressure at which the flow ceases, "
            f"the downstream pressure held at {downstream_Pa:g} Pa, and the Starling fit "
            "φmax = (P_us − Pcrit)/R_us over the flow-limited branch. Reopening: the end of "
            "the closed branch (in contact) as the upstream pressure rises again. Closing "
            "pressure drop: the paper's set-up (ps = 0, the upstream pressure rising).", "",
            _table(["case", "passive Pcrit", "clinical Pcrit", "Starling fit", "reopening",
                    "closing pressure drop (ps = 0)", "time (s)"], rows), "",
            *_apnea_reading(runs), ""]


def _apnea_reading(runs: list[ApneaRun]) -> list[str]:
    """What the collapse-regime numbers say, one sentence per finding, from the numbers."""
    lines = []
    for r in runs:
        c, pv = r.clinical, r.passive
        if c is not None and pv is not None:
            above = c.pressure_Pa - pv.pressure_Pa
            slopes = np.array([q.downstream_slope for q in c.branch])
            neg = int(np.sum(slopes < 0))
            lines.append(
                f"- {r.label}: the flow ceases as the upstream pressure falls to "
                f"{c.pressure_Pa:.4g} Pa, {abs(above):.3g} Pa {'above' if above > 0 else 'below'}"
                f" the passive Pcrit; {neg} of {len(slopes)} branch points lose flow as the "
                "downstream suction grows (negative effort dependence).")
        b = r.closing
        if b is None and "stays open" in r.closing_note:
            lines.append(f"- {r.label}: with the outlet at atmospheric pressure, raising the "
                         "pressure drop over the swept range does not close the airway.")
    return lines



def _pct(x: float) -> str:
    return "no open state" if not np.isfinite(x) else f"{100 * x:.3g} %"


def setup_numbers(setup: SetupAsBuilt | None) -> dict[str, Any]:
    """The setup-as-built comparison for ``numbers.json`` (NaN as None)."""
    if setup is None:
        return {}
    return {"match_Pa": setup.match_Pa, "effective_modulus_Pa": setup.effective_modulus_Pa,
            "thin_shell_no_open_state_from_Pa": setup.thin_closing_Pa,
            "pre_pressure": [[p, None if not np.isfinite(n) else n]
                             for p, n in setup.pre_pressure],
            "large_deformation_pre_pressure": [[p, None if not np.isfinite(n) else n]
                                               for p, n in setup.large_pre_pressure],
            "large_deformation_match_Pa": None if setup.large is None else setup.match_Pa,
            "large_deformation_effective_modulus_Pa": setup.large_effective_modulus_Pa,
            "variants": [{"label": v.label, "pressure_drops_Pa": v.pressure_drops_Pa.tolist(),
                          "narrowing": [None if not np.isfinite(n) else float(n)
                                        for n in v.narrowing],
                          "wall_nodes": v.wall_nodes} for v in setup.variants]}


def setup_section(setup: SetupAsBuilt | None, table1_Pa: float) -> list[str]:
    """"The in-vitro setup as built": the narrowing of each model against Δp, the effective
    modulus of the solid cylinder that matches the thin shell, the water pressure's effect,
    and a reading of which resembles the paper's deformed figures (sentences from the
    numbers)."""
    if setup is None:
        return []
    v0 = setup.variants[0]
    dps = [float(d) for d in v0.pressure_drops_Pa]
    rows = [[v.label, str(v.wall_nodes)] + [_pct(v.at(d)) for d in dps] for v in setup.variants]
    parts = ["## The in-vitro setup as built (beyond the paper)", "",
             "The paper's tongue is a latex tube filled with water, modelled there as a 2D "
             "plane-strain solid cylinder. Here it is also modelled as it is built: a latex ring "
             "around an incompressible water core (the core's area conserved, its pressure the "
             "constraint's multiplier; the 0.3 mm thickness is an unsourced assumption; "
             "linear latex, and, where the table says so, large-deformation latex whose water "
             "holds the deformed area) and the "
             "solid cylinder as a 3D tube across the pipe, clamped at its two ends, with the "
             "flow in spanwise strips. Narrowing 1 − h_c/hc, Bernoulli flow, c = 1.05, "
             "hc = 1.1 mm, E = 8e5 Pa:", "",
             _table(["model", "wall nodes"] + [f"{d:g} Pa" for d in dps], rows), ""]
    solid = v0.at(table1_Pa)
    lines = [f"- At Table 1 (Δp = {table1_Pa:g} Pa) the solid cylinder narrows by "
             f"{_pct(solid)}."]
    for v in setup.variants[1:]:
        n = v.at(table1_Pa)
        if np.isfinite(n):
            lines.append(f"- {v.label}: {_pct(n)} at Table 1, {n / solid:.3g} times the solid "
                         "cylinder's.")
        else:
            first = next((d for d, o in zip(dps, v.outcomes, strict=True) if o != "converged"),
                         None)
            lines.append(f"- {v.label}: no open steady state from Δp = {first:g} Pa on (it "
                         "closes or its iterations find no open state), far below Table 1.")
    if setup.effective_modulus_Pa is not None:
        e0, e_eff = setup.solid_modulus_Pa, setup.effective_modulus_Pa
        lines.append(f"- The solid cylinder matches the 0.3 mm shell's narrowing at "
                     f"{setup.match_Pa:g} Pa ({_pct(setup.variants[1].at(setup.match_Pa))}) "
                     f"with an effective modulus E = {e_eff:.3g} Pa, {e0 / e_eff:.3g} times "
                     f"softer than the latex's {e0:g} Pa.")
    if len(setup.pre_pressure) >= 2:
        (p_a, n_a), (p_b, n_b) = setup.pre_pressure[0], setup.pre_pressure[-1]
        line = (f"- Water pressure: the 0.3 mm shell sealed at {p_b:g} Pa instead of "
                f"{p_a:g} Pa narrows by {_pct(n_b)} instead of {_pct(n_a)} at "
                f"{setup.match_Pa:g} Pa: the linear latex has no pressure stiffening (the "
                "pre-pressure inflates the ring towards the upper wall but does not stiffen "
                "it)")
        if len(setup.large_pre_pressure) >= 2:
            (q_a, m_a), (q_b, m_b) = setup.large_pre_pressure[0], setup.large_pre_pressure[-1]
            line += (f"; the large-deformation latex sealed at {q_b:g} Pa instead of {q_a:g} Pa "
                     f"narrows by {_pct(m_b)} instead of {_pct(m_a)} (its inflation towards "
                     "the upper wall and its stiffening by the hoop tension together; the "
                     "narrowing is measured from the unloaded ring's gap).")
        else:
            line += "."
        lines.append(line)
    large = setup.large
    if large is not None:
        lin5, big5 = setup.variants[1].at(setup.match_Pa), large.at(setup.match_Pa)
        if np.isfinite(lin5) and np.isfinite(big5):
            lines.append(
                f"- Large deformations: the 0.3 mm shell of neo-Hookean latex, its water "
                f"holding the deformed cavity's area, narrows by {_pct(big5)} at "
                f"{setup.match_Pa:g} Pa against the linear ring's {_pct(lin5)}: the linear "
                "model holds only the linearised area, blind to the second-order area that "
                "flattening a ring loses, whereas a ring that holds its deformed area cannot "
                "flatten without stretching its hoop, and the water's pressure rises above "
                "the air's.")
        if setup.large_effective_modulus_Pa is not None:
            e0 = setup.solid_modulus_Pa
            lines.append(
                f"- The solid cylinder matches the large-deformation shell at "
                f"Δp = {setup.match_Pa:g} Pa ({_pct(large.at(setup.match_Pa))}) "
                f"with E = {setup.large_effective_modulus_Pa:.3g} Pa, "
                f"{e0 / setup.large_effective_modulus_Pa:.3g} times softer than the latex's "
                f"{e0:g} Pa.")
    thick = next((v for v in setup.variants if "2 mm" in v.label), None)
    big = [v for v in setup.variants[1:] if np.isfinite(v.at(table1_Pa))
           and v.at(table1_Pa) >= 0.05]
    reading = ("- Reading: a deformation that shows in a front view at the scale of the "
               "paper's fig. 7 (mm) needs a narrowing of several percent of hc at Table 1. The "
               f"solid cylinder ({_pct(solid)}) and the 3D tube give far less; ")
    if big:
        reading += ("of the models here only " + ", ".join(v.label for v in big)
                    + " narrows that much while staying open.")
    elif thick is not None:
        reading += (f"the 2 mm shell gives {_pct(thick.at(table1_Pa))}, and the 0.3 mm "
                    "shell does not stay open.")
    lines.append(reading)
    return parts + lines + [""]


def recovery_section(rows: list[RecoveryRow]) -> list[str]:
    """The fig. 8 question: the one-way narrowing of each fluid model against Bernoulli's at
    each pressure drop (sentences from the numbers)."""
    if not rows:
        return ["## Pressure recovery behind the throat (the paper's fig. 8 question)", "",
                "Not run here (`airwayfsi reproduce --recovery`, about a minute per pressure "
                "drop): RNS/P marched through the whole separated region, against the jet and "
                "Bernoulli; measured in `benchmarks/RESULTS.md` §16.", ""]
    bern = {r.pressure_drop_Pa: r for r in rows if r.model == "Bernoulli"}
    table = []
    for r in rows:
        b = bern.get(r.pressure_drop_Pa)
        ratio = (r.one_way_reduction_m / b.one_way_reduction_m - 1
                 if b is not None and np.isfinite(r.one_way_reduction_m) else float("nan"))
        table.append([r.model, f"{r.pressure_drop_Pa:g}",
                      "failed" if r.note else f"{r.flow_rate_m3_s:.5e}",
                      "" if r.note else f"{r.throat_pressure_Pa:.4g}",
                      "" if r.note else f"{r.one_way_reduction_m * 1e6:.4f}",
                      "" if r.note else f"{100 * ratio:+.2f} %", f"{r.seconds:.1f}"])
    parts = ["## Pressure recovery behind the throat (the paper's fig. 8 question)", "",
             "The rigid in-vitro channel's pressure with each fluid model loads the wall once "
             "(the one-way reduction of h_c; at Table 1 it is within 0.1 % of the coupled "
             "one). RNS/P with recovery is marched through the whole separated region by "
             "repeated sweeps that restore the reversed-flow convection FLARE drops.", "",
             _table(["model", "Δp (Pa)", "φ (m³/s)", "smallest wall pressure (Pa)",
                     "h_c,rest − h_c (µm)", "against Bernoulli", "time (s)"], table), ""]
    rec = [r for r in rows if r.model == "RNS/P, recovery" and not r.note
           and r.pressure_drop_Pa in bern]
    jet = [r for r in rows if r.model == "RNS/P, jet" and not r.note
           and r.pressure_drop_Pa in bern]
    if rec and jet:
        def spread(sel: list[RecoveryRow]) -> str:
            v = [100 * (r.one_way_reduction_m / bern[r.pressure_drop_Pa].one_way_reduction_m
                        - 1) for r in sel]
            return f"{min(v):+.1f} % to {max(v):+.1f} %"
        parts += [f"- With the jet, RNS/P narrows the channel {spread(jet)} from Bernoulli; "
                  f"with pressure recovery behind the throat, {spread(rec)}: the recovery, "
                  "not the boundary layers, is what can make the two models differ "
                  "markedly, as the paper's fig. 8 shows. Against steady Navier–Stokes on "
                  "this channel at Re = 100 (the largest it reaches) RNS/P over-recovers "
                  "(wall pressure within 4.4 % of the drop, separation 21 % late), so this "
                  "difference is an upper estimate.", ""]
    return parts

def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def markdown(runs: dict[str, CaseRun], claims: list[Claim], sens: list[dict[str, Any]],
              figs: list[tuple[str, str]], meta: dict[str, Any],
              solids: list[SolidModelComparison] | None = None,
              apnea_runs: list[ApneaRun] | None = None, downstream_Pa: float = -600.0,
              setup: SetupAsBuilt | None = None,
              recovery: list[RecoveryRow] | None = None) -> str:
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
                                           [list(r) for r in assumptions(runs)]), ""]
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
    parts += solid_model_section(solids or [])
    parts += apnea_section(apnea_runs or [], downstream_Pa)
    parts += setup_section(setup, runs["in-vitro, Bernoulli"].config.fluid.pressure_drop_Pa)
    parts += recovery_section(recovery or [])
    parts += ["## Figures", ""]
    for name, caption in figs:
        parts += [f"![{caption}]({name})", "", f"*{caption}* (data: CSV files alongside)", ""]
    parts += ["## Mesh, grids and solver", ""]
    for label, run in runs.items():
        parts.append(f"- {label}: {run.case.mesh.nelements} elements, "
                     f"{run.case.solid.ndofs} dofs, {run.table1.x_m.size} fluid stations; "
                     f"sweep {len(run.sweep.points)} points, "
                     f"{sum(p.iterations for p in run.sweep.points)} coupling iterations")
    if meta["skipped"]:
        parts += ["", "## Not run", ""] + [f"- {s}" for s in meta["skipped"]]
    parts += ["", "## Versions", "", _table(["package", "version"],
                                            [[k, v] for k, v in meta["versions"].items()]), ""]
    return "\n".join(parts) + "\n"


def to_html(md: str, folder: Path, figs: list[tuple[str, str]]) -> str:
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
