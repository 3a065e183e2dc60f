"""Coupling strategies side by side: iterations and wall time to one tolerance, one process.

Run:  .venv/bin/python benchmarks/bench_strategies.py [--repeats 7]

For the in-vitro case (Bernoulli) at Table 1 (600 Pa) and at 3 × its Δp (1800 Pa), and the
soft palate at Table 1 (70 Pa) and 3 × (210 Pa), every strategy converges to a relative
displacement change of 1e-10 (flow rate 1e-12) with the compliance operator; the plain
partitioned approach (constant ω = 0.5 and a sparse solve per iteration) is the baseline.
Then a 50-point sweep from 0 to 3 × Table 1's Δp per strategy. Medians; ratios are
against the baseline measured in the same run. The compliance operator's set-up is reported
separately (it is cached on disk between runs).
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
from _timing import median_time

import airwayfsi as af
from airwayfsi.config import config_from_dict


def bench_case(case_name: str, dp1: float, tol: dict[str, object], repeats: int) -> None:
    variants = {
        "baseline (constant, sparse solve)": {"strategy": "constant", "relaxation": 0.5,
                                              "operator": "direct"},
        "constant + compliance": {"strategy": "constant", "relaxation": 0.5,
                                  "operator": "compliance"},
        "aitken + compliance": {"strategy": "aitken", "operator": "compliance"},
        "iqn-ils + compliance": {"strategy": "iqn-ils", "operator": "compliance"},
        "newton + compliance": {"strategy": "newton", "operator": "compliance"},
    }
    cases = {}
    for name, over in variants.items():
        t0 = time.perf_counter()
        cases[name] = af.build_case(config_from_dict(
            {"case": case_name, "coupling": {**tol, **over}}))
        if name.startswith("constant + compliance"):
            print(f"[{case_name}] set-up with the compliance operator (cold cache): "
                  f"{time.perf_counter() - t0:.3f} s {cases[name].setup_seconds}")
    c0 = next(iter(cases.values()))
    print(f"[{case_name}] mesh: {c0.mesh.nelements} elements, {c0.solid.ndofs} dofs, "
          f"{c0.wall.x_m.size} fluid-grid nodes")
    for dp in (dp1, 3 * dp1):
        print(f"[{case_name}] Δp = {dp:g} Pa")
        base = None
        ref = None
        for name, case in cases.items():
            t, sol = median_time(lambda c=case, p=dp: c.solve(p), repeats)
            assert isinstance(sol, af.CoupledSolution)
            base = base or t
            ref = ref if ref is not None else sol.displacement_m
            dev = np.max(np.abs(sol.displacement_m - ref)) / np.max(np.abs(ref))
            print(f"  {name:<36} {sol.iterations:4d} it  {t * 1e3:9.3f} ms  "
                  f"x{base / t:8.1f}  max rel. diff {dev:.1e}")
    dps = np.linspace(0.0, 3 * dp1, 50)
    print(f"[{case_name}] 50-point sweep 0–{3 * dp1:g} Pa")
    base = None
    for name, case in cases.items():
        t, res = median_time(lambda c=case: c.sweep(dps), max(1, repeats // 2))
        assert isinstance(res, af.SweepResult)
        base = base or t
        its = sum(p.iterations for p in res.points)
        ok = sum(p.converged for p in res.points)
        print(f"  {name:<36} {its:5d} it  {t * 1e3:9.1f} ms  x{base / t:8.1f}  "
              f"{ok}/{len(dps)} converged")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    cache = tempfile.mkdtemp(prefix="airwayfsi-bench-")
    tol = {"tolerance_displacement": 1e-10, "tolerance_flow_rate": 1e-12,
           "max_iterations": 5000, "cache_dir": cache}
    bench_case("invitro", 600.0, tol, args.repeats)
    bench_case("palate", 70.0, tol, args.repeats)


if __name__ == "__main__":
    main()
