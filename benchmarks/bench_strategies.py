"""Coupling strategies side by side: iterations and wall time to one tolerance, one process.

Run:  .venv/bin/python benchmarks/bench_strategies.py [--repeats 7]

For the in-vitro case (Bernoulli) at Table 1 (600 Pa) and at 3 × its Δp (1800 Pa), every
strategy converges to a relative displacement change of 1e-10 (flow rate 1e-12) with the
compliance operator; the plain partitioned approach (constant ω = 0.5 and a sparse solve per
iteration) is the baseline. Then a 50-point sweep 0–1800 Pa per strategy. Medians; ratios are
against the baseline measured in the same run. The compliance operator's set-up is reported
separately (it is cached on disk between runs).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

import numpy as np

import airwayfsi as af
from airwayfsi.config import config_from_dict


def timed(fn, repeats):  # type: ignore[no-untyped-def]
    ts, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    cache = tempfile.mkdtemp(prefix="airwayfsi-bench-")
    tol = {"tolerance_displacement": 1e-10, "tolerance_flow_rate": 1e-12,
           "max_iterations": 5000, "cache_dir": cache}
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
        cases[name] = af.build_case(config_from_dict({"coupling": {**tol, **over}}))
        if name.startswith("aitken"):
            print(f"set-up with compliance operator (cold cache): {time.perf_counter() - t0:.3f} s"
                  f" {cases[name].setup_seconds}")
    c0 = next(iter(cases.values()))
    print(f"mesh: {c0.mesh.nelements} elements, {c0.solid.ndofs} dofs, "
          f"{c0.wall.x_m.size} fluid-grid nodes")
    for dp in (600.0, 1800.0):
        print(f"\nΔp = {dp:g} Pa")
        base = None
        ref = None
        for name, case in cases.items():
            t, sol = timed(lambda c=case, p=dp: c.solve(p), args.repeats)
            assert isinstance(sol, af.CoupledSolution)
            base = base or t
            ref = ref if ref is not None else sol.displacement_m
            dev = np.max(np.abs(sol.displacement_m - ref)) / np.max(np.abs(ref))
            print(f"  {name:<36} {sol.iterations:4d} it  {t * 1e3:9.3f} ms  "
                  f"x{base / t:8.1f}  max rel. diff {dev:.1e}")
    dps = np.linspace(0.0, 1800.0, 50)
    print("\n50-point sweep 0–1800 Pa")
    base = None
    for name, case in cases.items():
        t, res = timed(lambda c=case: c.sweep(dps), max(1, args.repeats // 2))
        assert isinstance(res, af.SweepResult)
        base = base or t
        its = sum(p.iterations for p in res.points)
        ok = sum(p.converged for p in res.points)
        print(f"  {name:<36} {its:5d} it  {t * 1e3:9.1f} ms  x{base / t:8.1f}  "
              f"{ok}/{len(dps)} converged")


if __name__ == "__main__":
    main()
