"""Set-up and steady-state cost of the 3D in-vitro tube (``case = "invitro-3d"``).

Run:  .venv/bin/python benchmarks/bench_tube3d.py [--repeats 3]

At the default mesh (cross-section 1.5/4 mm, 8 strips × 2 layers, 25 mm tube) prints medians
of: meshing (gmsh section + extrusion), assembly, the compliance operator from the Schur
complement on the wetted dofs (one factorisation with those dofs last) and, as the baseline in
the same process, the operator by one solve of the plain factorisation per interface load
(``solve_many`` after a factorisation), with their ratio; then one coupled steady state at
600 Pa with the operator (Aitken and Newton). Cold operator cache.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import median_time

import airwayfsi as af
from airwayfsi.config import config_from_dict


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cfg = config_from_dict({"case": "invitro-3d", "coupling": {"cache": False,
                                                               "operator": "direct"}})
    rows: dict[str, list[float]] = {"mesh": [], "assembly": [], "schur": [], "setup": []}
    case = None
    for _ in range(max(1, args.repeats)):
        t0 = time.perf_counter()
        case = af.build_case(cfg)
        t1 = time.perf_counter()
        wall = case.wall
        matrix = wall.compliance_matrix()
        t2 = time.perf_counter()
        rows["mesh"].append(case.setup_seconds["mesh"])
        rows["assembly"].append(case.setup_seconds["assemble"])
        rows["schur"].append(t2 - t1)
        rows["setup"].append(t2 - t0)
    assert case is not None
    wall = case.wall
    solid = case.solid

    def baseline() -> np.ndarray:
        solid._lu_cache = solid._factorise(solid.stiffness)
        return np.asarray(wall.sampling @ solid.solve_many(wall.load_operator.toarray()))

    t_base, ref = median_time(baseline, 1)
    err = float(np.max(np.abs(ref - matrix)) / np.max(np.abs(matrix)))
    med = {k: float(np.median(v)) for k, v in rows.items()}
    print(f"dofs {solid.ndofs}, tetrahedra {case.mesh.nelements}, interface loads "
          f"{wall.compliance_shape[1]} ({wall.n_strips} strips × {wall.x_m.size} stations)")
    print("| mesh (s) | assembly (s) | operator: Schur (s) | baseline: factorise + solve per "
          "load (s) | × | set-up total (s) |")
    print("|---|---|---|---|---|---|")
    print(f"| {med['mesh']:.2f} | {med['assembly']:.2f} | {med['schur']:.1f} | {t_base:.1f} | "
          f"{t_base / med['schur']:.2f} | {med['setup']:.1f} |")
    print(f"operators agree to {err:.1e} (relative)")
    wall.set_compliance(matrix)
    for strategy in ("aitken", "newton"):
        c = config_from_dict({"case": "invitro-3d", "coupling": {"cache": False,
                                                                 "strategy": strategy}})
        case.config = c
        t, sol = median_time(lambda: case.solve(), args.repeats)
        print(f"steady state at 600 Pa ({strategy}): {t * 1e3:.1f} ms median, "
              f"{sol.iterations} iterations, h_c/h_c0 = "
              f"{sol.constriction_height_m / sol.constriction_height_rest_m:.6f}")


if __name__ == "__main__":
    main()
