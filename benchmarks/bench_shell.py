"""One coupled steady state after set-up: the in-vitro shell case against the solid cylinder.

Run:  .venv/bin/python benchmarks/bench_shell.py [--repeats 7]

Both linear, Bernoulli, exact-geometry wall, compliance operator built at set-up (cold cache).
The solid cylinder at Table 1 (Δp = 600 Pa; Aitken, its default, and Newton); the shell
(``case = "invitro-shell"``, defaults: t = 0.3 mm, Newton; and IQN-ILS) at Δp = 5 Pa, where
its steady state is open (it closes before Table 1's 600 Pa), the same on the graded ring mesh
(``shell.mesh = "graded"``), and a 2 mm shell at 600 Pa.
Prints set-up and the median time of one steady state (the target: ≤ 5 ms for the shell).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from typing import Any

from _timing import median_time

import airwayfsi as af
from airwayfsi.config import config_from_dict


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    cache = tempfile.mkdtemp(prefix="airwayfsi-bench-")
    coupling = {"operator": "compliance", "cache_dir": cache}
    variants: list[tuple[str, dict[str, Any], float]] = [
        ("solid cylinder, Aitken", {"coupling": coupling}, 600.0),
        ("solid cylinder, Newton", {"coupling": {**coupling, "strategy": "newton"}}, 600.0),
        ("shell t = 0.3 mm, Newton", {"case": "invitro-shell", "coupling": coupling}, 5.0),
        ("shell t = 0.3 mm, IQN-ILS", {"case": "invitro-shell",
                                       "coupling": {**coupling, "strategy": "iqn-ils"}}, 5.0),
        ("shell t = 0.3 mm, graded mesh, Newton", {"case": "invitro-shell", "coupling": coupling,
                                                   "shell": {"mesh": "graded"}}, 5.0),
        ("shell t = 0.3 mm, graded mesh, IQN-ILS", {
            "case": "invitro-shell", "coupling": {**coupling, "strategy": "iqn-ils"},
            "shell": {"mesh": "graded"}}, 5.0),
        ("shell t = 2 mm, Newton", {"case": "invitro-shell", "coupling": coupling,
                                    "shell": {"thickness_m": 2e-3},
                                    "mesh": {"size_min_m": 6.7e-4, "size_max_m": 1e-3}}, 600.0),
    ]
    print("| variant | elements | dofs | wall state | set-up (s) | Δp (Pa) | one steady state "
          "(ms) | iterations | narrowing |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, cfg, dp in variants:
        t0 = time.perf_counter()
        case = af.build_case(config_from_dict(cfg))
        setup = time.perf_counter() - t0
        t_one, sol = median_time(lambda c=case, p=dp: c.solve(p), args.repeats)
        assert isinstance(sol, af.CoupledSolution)
        narrowing = 1 - sol.constriction_height_m / sol.constriction_height_rest_m
        print(f"| {name} | {case.mesh.nelements:,} | {case.solid.ndofs:,} | "
              f"{case.wall.state_size} | {setup:.2f} | {dp:g} | {1e3 * t_one:.2f} | "
              f"{sol.iterations} | {100 * narrowing:.4g} % |")


if __name__ == "__main__":
    main()
