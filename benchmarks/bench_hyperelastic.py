"""The large-deformation (neo-Hookean) coupling: steady states and sweeps, against the linear.

Run:  .venv/bin/python benchmarks/bench_hyperelastic.py [--repeats 3] [--points 30]

For the soft palate and the in-vitro case at Table 1 (IQN-ILS, default meshes), prints the
set-up (meshing, assembly) and medians of one steady state from rest with the neo-Hookean
solid, with and without reusing the factorised tangent across the coupling's solves (chord
iterations, the default), against the linear exact-geometry wall as the baseline; the
coupling iterations, the solid's Newton iterations per coupling step and its factorisations;
then a sweep of ``--points`` Δp values from 0 to three times Table 1 (each point starting from
the last), with the Newton iterations per point.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from typing import Any

import numpy as np
from _timing import median_time

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.coupling import HyperelasticWall


def fresh(case: af.Case) -> None:
    """Forget the last equilibrium and the factorised tangent (a steady state from rest)."""
    if isinstance(case.wall, HyperelasticWall):
        case.wall.reset()
        case.solid._chord_lu = None  # type: ignore[attr-defined]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--points", type=int, default=30)
    args = ap.parse_args()
    for name, base in (("palate", {"case": "palate"}), ("invitro", {})):
        print(f"\n{name}, Table 1, IQN-ILS")
        print("| variant | set-up: mesh + assembly (s) | steady state (s) | × | coupling its "
              "| Newton its per coupling step | factorisations | narrowing (µm) |")
        print("|---|---|---|---|---|---|---|---|")
        t_base = None
        for label, material, chord in (("linear, exact wall (baseline)", "linear", True),
                                       ("neo-Hookean, tangent rebuilt every solve",
                                        "neo-hookean", False),
                                       ("neo-Hookean, tangent reused (default)",
                                        "neo-hookean", True)):
            data: dict[str, Any] = {**base, "material": {"model": material},
                                    "coupling": {"strategy": "iqn-ils", "cache": False}}
            case = af.build_case(config_from_dict(data))
            setup = case.setup_seconds["mesh"] + case.setup_seconds["assemble"]
            wall = case.wall
            if isinstance(wall, HyperelasticWall) and not chord:
                wall.newton = replace(wall.newton, reuse_tangent=False)
            if isinstance(wall, HyperelasticWall):
                def one(case: af.Case = case) -> af.CoupledSolution:
                    fresh(case)
                    case.wall.newton_iterations.clear()  # type: ignore[union-attr]
                    case.solid.factorizations = 0  # type: ignore[attr-defined]
                    return case.solve()
            else:
                case.ensure_compliance()

                def one(case: af.Case = case) -> af.CoupledSolution:
                    return case.solve()
            t, sol = median_time(one, args.repeats)
            t_base = t if t_base is None else t_base
            its = (list(wall.newton_iterations) if isinstance(wall, HyperelasticWall) else "—")
            fact = getattr(case.solid, "factorizations", "—")
            nar = (sol.constriction_height_rest_m - sol.constriction_height_m) * 1e6
            print(f"| {label} | {setup:.2f} | {t:.3f} | {t_base / t:.2f} | {sol.iterations} | "
                  f"{its} | {fact} | {nar:.4f} |")
        # a sweep with the default neo-Hookean wall
        data = {**base, "material": {"model": "neo-hookean"},
                "coupling": {"strategy": "iqn-ils", "cache": False}}
        case = af.build_case(config_from_dict(data))
        dp_max = 3 * case.config.fluid.pressure_drop_Pa
        dps = np.linspace(0.0, dp_max, args.points)
        t0 = time.perf_counter()
        result = case.sweep(dps)
        t_sweep = time.perf_counter() - t0
        wall = case.wall
        assert isinstance(wall, HyperelasticWall)
        ok = sum(p.converged for p in result.points)
        per_point = len(wall.newton_iterations) / max(len(result.points), 1)
        print(f"\nsweep 0–{dp_max:g} Pa, {args.points} points (neo-Hookean): {t_sweep:.1f} s, "
              f"{ok}/{len(result.points)} converged, {sum(p.iterations for p in result.points)} "
              f"coupling iterations, {case.solid.factorizations} factorisations, "  # type: ignore[attr-defined]
              f"{per_point:.1f} solid solves per point, Newton iterations per solve: "
              f"median {np.median(wall.newton_iterations):.0f}, max {max(wall.newton_iterations)}")


if __name__ == "__main__":
    main()
