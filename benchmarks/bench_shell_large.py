"""The in-vitro shell of large-deformation latex: a steady state from rest and a sweep.

Run:  .venv/bin/python benchmarks/bench_shell_large.py [--repeats 3]

``case = "invitro-shell"`` on the graded ring mesh (t = 0.3 mm, Bernoulli), the neo-Hookean
ring whose water holds the deformed cavity's area (IQN-ILS, its default) against the linear
ring (Newton, its default) in the same process: one steady state at Δp = 5 Pa from rest (a
case built anew for each repeat, the build not timed; median of the repeats), and the
neo-Hookean ring's sweep over the reproduction's pressure drops (1 to 600 Pa, each point from
the last), once. Prints the times, the ratio to the linear ring's, the iterations, the
narrowings and the water's pressure iterations.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import airwayfsi as af
from airwayfsi.config import config_from_dict

GRADED: dict[str, Any] = {"case": "invitro-shell", "shell": {"mesh": "graded"}}
DPS = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 600.0)


def from_rest(data: dict[str, Any], dp: float, repeats: int) -> tuple[float, af.CoupledSolution]:
    """Median time (s) of one steady state from rest, each on a freshly built case."""
    times = []
    sol = None
    for _ in range(max(1, repeats)):
        case = af.build_case(config_from_dict(data))
        t0 = time.perf_counter()
        sol = case.solve(dp)
        times.append(time.perf_counter() - t0)
    assert sol is not None
    return statistics.median(times), sol


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    large = {**GRADED, "material": {"model": "neo-hookean"}}
    t_lin, s_lin = from_rest(GRADED, 5.0, args.repeats)
    t_big, s_big = from_rest(large, 5.0, args.repeats)
    print("| ring at 5 Pa, from rest | one steady state (s) | ratio | iterations | narrowing |")
    print("|---|---|---|---|---|")
    for name, t, s in (("linear (Newton)", t_lin, s_lin), ("neo-Hookean (IQN-ILS)", t_big, s_big)):
        n = 1 - s.constriction_height_m / s.constriction_height_rest_m
        print(f"| {name} | {t:.4f} | {t / t_lin:.0f} | {s.iterations} | {100 * n:.4g} % |")
    case = af.build_case(config_from_dict(large))
    t0 = time.perf_counter()
    result = case.sweep(list(DPS))
    t_sweep = time.perf_counter() - t0
    ok = [p for p in result.points if p.outcome == "converged"]
    wall = case.wall
    cavity = getattr(wall, "cavity", None)
    its = getattr(cavity, "pressure_iterations", [])
    print(f"\nneo-Hookean sweep over {len(DPS)} pressure drops (1 to 600 Pa): {t_sweep:.2f} s, "
          f"{len(ok)} converged, coupling iterations {[p.iterations for p in result.points]}, "
          f"water-pressure iterations per solid solve: median "
          f"{statistics.median(its) if its else 0:g}, max {max(its) if its else 0}")
    print("narrowing (%):", [round(100 * (1 - p.solution.constriction_height_m
                                           / p.solution.constriction_height_rest_m), 3)
                             for p in ok if p.solution is not None])


if __name__ == "__main__":
    main()
