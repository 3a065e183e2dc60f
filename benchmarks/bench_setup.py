"""Set-up cost of the in-vitro case against the mesh: the compliance operator's growth.

Run:  .venv/bin/python benchmarks/bench_setup.py [--scales 1,0.5,0.283,0.25] [--repeats 3]
                                                  [--baseline-max 4]

For the refinement family of ``docs/mesh_study.py`` (every size and the grading rate times a
scale; 1 is the default mesh, 0.283 makes about 33,000 elements) and both wall geometries,
prints medians of: meshing, assembly,
the compliance operator from the Schur complement on the wetted dofs
(``LinearElasticSolid.flexibility``: one factorisation with those dofs ordered last), and the
baseline it replaced, one factorised solve per column (``solve_many``; only on the first
``--baseline-max`` scales, it grows fastest), with their ratio; then a steady state at 600 Pa
with the operator, and the growth exponent ``t ∝ N^a`` of each column fitted over the levels.
Cold operator cache throughout.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import median_time

import airwayfsi as af
from airwayfsi.config import config_from_dict


def family(scales: list[float]) -> list[dict[str, float]]:
    base = af.Config().mesh
    out = []
    for f in scales:
        out.append({"size_min_m": base.size_min_m * f, "size_max_m": base.size_max_m * f,
                    "corner_size_m": base.corner_size_m * f,
                    "corner_grading": base.corner_grading * f})
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scales", default="1,0.5,0.283,0.25",
                    help="comma-separated mesh scales (1 = the default mesh)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline-max", type=int, default=4,
                    help="how many scales (the first) the one-solve-per-column baseline is "
                    "timed on")
    args = ap.parse_args()
    for geometry in ("exact", "linearised"):
        print(f"\nwall.geometry = {geometry!r}")
        print("| elements | dofs | columns | mesh (s) | assembly (s) | operator: Schur (s) "
              "| baseline: solve per column (s) | × | steady state (ms) |")
        print("|---|---|---|---|---|---|---|---|---|")
        rows = []
        for level, mesh in enumerate(family([float(v) for v in args.scales.split(",")])):
            data = {"mesh": {**mesh, "max_elements": 1_000_000},
                    "wall": {"geometry": geometry}, "coupling": {"cache": False}}

            def build(data: dict = data) -> af.Case:
                return af.build_case(config_from_dict(data))

            case = build()
            t_mesh = case.setup_seconds["mesh"]
            t_asm = case.setup_seconds["assemble"]
            wall = case.wall

            def schur(case: af.Case = case) -> np.ndarray:
                case.solid._lu_cache = None  # each repeat factorises afresh
                return case.wall.compliance_matrix()

            t_schur, c = median_time(schur, args.repeats)
            t_base = float("nan")
            if level < args.baseline_max:
                t0 = time.perf_counter()
                brute = wall.sampling @ case.solid.solve_many(wall.load_operator.toarray())
                t_base = time.perf_counter() - t0
                assert np.max(np.abs(brute - c)) < 1e-9 * np.max(np.abs(brute))
            wall.set_compliance(c)
            t_ss, sol = median_time(case.solve, 5)
            assert sol.converged
            rows.append((case.mesh.t.shape[1], t_schur, t_base))
            print(f"| {case.mesh.t.shape[1]} | {case.solid.ndofs} | {c.shape[1]} | "
                  f"{t_mesh:.2f} | {t_asm:.2f} | {t_schur:.2f} | {t_base:.2f} | "
                  f"{t_base / t_schur:.0f} | {t_ss * 1e3:.1f} |")
        n = np.log([r[0] for r in rows])
        a_schur = np.polyfit(n, np.log([r[1] for r in rows]), 1)[0]
        base = [(r[0], r[2]) for r in rows if np.isfinite(r[2])]
        a_base = (np.polyfit(np.log([b[0] for b in base]), np.log([b[1] for b in base]), 1)[0]
                  if len(base) > 1 else float("nan"))
        print(f"growth exponent t ∝ N^a: Schur a = {a_schur:.2f}, baseline a = {a_base:.2f}")


if __name__ == "__main__":
    main()
