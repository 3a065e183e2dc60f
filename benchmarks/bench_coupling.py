"""Coupled-solve timings for the in-vitro case at Table 1, all measured in one process.

Run:  .venv/bin/python benchmarks/bench_coupling.py [--repeats 7]

Prints medians of: set-up (mesh, assembly + factorisation, compliance operator), one coupled
steady state at Δp = 600 Pa, and a 30-point sweep 0–1200 Pa; for three ways of iterating:

* ``baseline``   constant relaxation ω = 0.5 and a sparse solve per iteration (the plain
                 partitioned approach);
* ``direct``     Aitken relaxation and a sparse solve per iteration;
* ``compliance`` Aitken relaxation and the dense compliance operator built once.

Ratios are against the baseline run in the same process.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
from _timing import median_time

import airwayfsi as af
from airwayfsi.config import config_from_dict


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--size-min", type=float, default=None, help="mesh.size_min_m (m)")
    args = ap.parse_args()
    mesh = {} if args.size_min is None else {"mesh": {"size_min_m": args.size_min}}
    variants = {
        "baseline": {"coupling": {"strategy": "constant", "relaxation": 0.5,
                                  "operator": "direct", "max_iterations": 2000}},
        "direct": {"coupling": {"operator": "direct"}},
        "compliance": {"coupling": {"operator": "compliance"}},
    }
    cache = tempfile.mkdtemp(prefix="airwayfsi-bench-")  # start with a cold operator cache
    for v in variants.values():
        v["coupling"]["cache_dir"] = cache
    dps = np.linspace(0.0, 1200.0, 30)
    rows = []
    for name, over in variants.items():
        t0 = time.perf_counter()
        case = af.build_case(config_from_dict({**mesh, **over}))
        setup = time.perf_counter() - t0
        t_one, sol = median_time(case.solve, args.repeats)
        t_sweep, res = median_time(lambda c=case: c.sweep(dps), max(1, args.repeats // 2))
        assert isinstance(sol, af.CoupledSolution) and isinstance(res, af.SweepResult)
        its = sum(p.iterations for p in res.points)
        rows.append((name, case, setup, t_one, sol.iterations, t_sweep, its,
                     sol.constriction_height_m))
    t0 = time.perf_counter()
    warm = af.build_case(config_from_dict({**mesh, **variants["compliance"]}))
    warm_setup = time.perf_counter() - t0
    base_one, base_sweep = rows[0][3], rows[0][5]
    case = rows[0][1]
    print(f"mesh: {case.mesh.nelements} elements, {case.solid.ndofs} dofs, "
          f"{case.wall.x_m.size} fluid-grid nodes")
    print(f"{'variant':<11} {'setup s':>8} {'one s':>9} {'its':>4} {'x faster':>8} "
          f"{'sweep30 s':>9} {'its':>5} {'x faster':>8}  h_c (m)")
    for name, c, setup, t_one, it1, t_sw, its, hc in rows:
        print(f"{name:<11} {setup:8.3f} {t_one:9.4f} {it1:4d} {base_one / t_one:8.1f} "
              f"{t_sw:9.3f} {its:5d} {base_sweep / t_sw:8.1f}  {hc:.12e}")
        print(f"{'':<11} setup parts: " + ", ".join(f"{k} {v:.3f} s"
                                                   for k, v in c.setup_seconds.items()))
    print(f"compliance set-up again with the operator cached on disk: {warm_setup:.3f} s "
          f"({', '.join(f'{k} {v:.3f} s' for k, v in warm.setup_seconds.items())})")


if __name__ == "__main__":
    main()
