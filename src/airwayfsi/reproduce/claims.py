"""The paper's qualitative claims (sections 3–4), each checked against the computed numbers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .runs import CaseRun


@dataclass
class Claim:
    """One qualitative statement of the paper, checked against the numbers."""

    statement: str
    holds: bool
    evidence: str


def check_claims(runs: dict[str, CaseRun]) -> list[Claim]:
    """Every claim for every case run (and the Bernoulli–RNS/P comparison when both ran)."""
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
        out.append(Claim(
            f"{label}: the deformable flow rate falls below the rigid one (paper §3, fig. 9)",
            below, f"φ/φ_rigid = {q[-1] / qr[-1]:.6f} at {dp[-1]:g} Pa"))
        lim = run.sweep.flow_limitation()
        limited = lim["verdict"] == "flow-limited (hypopnea)"
        onset = "not reached" if lim["onset_Pa"] is None else f"{lim['onset_Pa']:.4g} Pa"
        plateau = "not reached" if lim["plateau_Pa"] is None else f"{lim['plateau_Pa']:.4g} Pa"
        out.append(Claim(
            f"{label}: flow limitation (hypopnea) — the flow rate stops growing with Δp: the "
            "normalised slope (dφ/dΔp)/(dφ_rigid/dΔp) falls below 0.1, or φ has a maximum "
            "(paper §3, fig. 9)", limited,
            f"{lim['verdict']}: smallest normalised slope {lim['min_normalised_slope']:.4f} up "
            f"to {dp[-1]:g} Pa; onset (< 0.5) {onset}, plateau (< 0.1) {plateau}; largest φ "
            f"{lim['max_flow_rate_m3_s']:.6g} m³/s at {lim['pressure_drop_at_max_flow_Pa']:g} Pa"))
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
