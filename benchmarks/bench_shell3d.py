"""Set-up and steady-state cost of the 3D latex tube around its water core
(``case = "invitro-3d"``, ``tube3d.body = "shell"``).

Run:  .venv/bin/python benchmarks/bench_shell3d.py [--repeats 3] [--dense]

At the default mesh (graded ring: two cells through the 0.3 mm wall, 0.6 mm along it at the
constriction; 8 strips × 2 layers over the 25 mm tube) prints medians of: meshing, assembly
and the sparse factorisation (with the water core's unit response), then one coupled steady
state at each Δp from rest with each coupling strategy, the solid solved at every iteration
(``coupling.operator = "direct"``): Newton–Krylov (the default; GMRES, a solve per product),
IQN-ILS and Aitken, with iterations and solves. ``--dense`` also builds the dense compliance
(the Schur complement on the wetted dofs) once, the alternative the default avoids.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import median_time

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.errors import CouplingError

BASE = {"case": "invitro-3d", "tube3d": {"body": "shell"}, "coupling": {"cache": False}}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dense", action="store_true")
    ap.add_argument("--dp", type=float, nargs="+", default=[5.0, 20.0])
    args = ap.parse_args()
    cfg = config_from_dict(BASE)
    rows: dict[str, list[float]] = {"mesh": [], "assembly": [], "factorisation": [],
                                    "setup": []}
    case = None
    for _ in range(max(1, args.repeats)):
        t0 = time.perf_counter()
        case = af.build_case(cfg)
        t1 = time.perf_counter()
        _ = case.solid.area_compliance_m2_Pa  # factorises; the core's unit response
        t2 = time.perf_counter()
        rows["mesh"].append(case.setup_seconds["mesh"])
        rows["assembly"].append(case.setup_seconds["assemble"])
        rows["factorisation"].append(t2 - t1)
        rows["setup"].append(t2 - t0)
    assert case is not None
    wall = case.wall
    med = {k: float(np.median(v)) for k, v in rows.items()}
    print(f"dofs {case.solid.ndofs}, tetrahedra {case.mesh.nelements}, stations "
          f"{wall.n_strips} strips × {wall.x_m.size}")
    print("| mesh (s) | assembly (s) | factorisation + core (s) | set-up total (s) |")
    print("|---|---|---|---|")
    print(f"| {med['mesh']:.2f} | {med['assembly']:.2f} | {med['factorisation']:.2f} | "
          f"{med['setup']:.1f} |")
    print()
    print("| Δp (Pa) | strategy | steady state (s) | iterations | solid solves | "
          "1 − h_c/h_c0 |")
    print("|---|---|---|---|---|---|")
    for dp in args.dp:
        for strategy in ("newton", "iqn-ils", "aitken"):
            case.config = config_from_dict({**BASE, "coupling": {
                "cache": False, "strategy": strategy, "operator": "direct"}})
            before = wall.solves

            def solve(dp: float = dp) -> af.CoupledSolution:
                return case.solve(dp)

            try:
                t, sol = median_time(solve, args.repeats)
            except CouplingError as err:
                print(f"| {dp:g} | {strategy} | failed: {str(err)[:80]} | | | |")
                continue
            solves = (wall.solves - before) / max(1, args.repeats)
            print(f"| {dp:g} | {strategy} | {t:.2f} | {sol.iterations} | {solves:.0f} | "
                  f"{1 - sol.constriction_height_m / sol.constriction_height_rest_m:.5e} |")
    if args.dense:
        t0 = time.perf_counter()
        matrix = wall.compliance_matrix()
        print(f"dense compliance {matrix.shape}: {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
