"""RNS/P fluid-model timings on the in-vitro channel (Table 1), all measured in one process.

Run:  .venv/bin/python benchmarks/bench_rnsp_model.py [--repeats 5] [--sweep]

Prints medians of: one RNS/P solve at Δp = 600 Pa on the rigid in-vitro channel (the wetted P2
nodes of the default mesh), one march at a given flow rate, one coupled steady state, and with
``--sweep`` a 30-point sweep 0–1200 Pa; Bernoulli alongside for comparison.
"""

from __future__ import annotations

import argparse
from functools import partial

from _timing import median_time

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.coupling import pressure_range
from airwayfsi.fluid import RNSP, Channel


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sweep", action="store_true", help="Also time a 30-point sweep.")
    args = ap.parse_args()
    for model in ("bernoulli", "rnsp"):
        case = af.build_case(config_from_dict({"fluid": {"model": model}}))
        w = case.wall
        channel = Channel(w.x_m, w.h_rest_m, w.width_m, w.inlet_height_m)
        case.fluid.solve(channel, 600.0)  # numba cache load / compile
        t_solve, sol = median_time(partial(case.fluid.solve, channel, 600.0), args.repeats)
        line = f"{model:9s} fluid solve {t_solve * 1e3:8.1f} ms"
        if isinstance(case.fluid, RNSP):
            fm = case.fluid
            q = sol.flow_rate_m3_s
            t_march, _ = median_time(partial(fm.solve_flow_rate, channel, q), args.repeats)
            ex = sol.extras
            line += (f" ({ex['root_evaluations']:.0f} root-find evaluations, "
                     f"{ex['marches']:.0f} marches;"
                     f" one march at fixed Q {t_march * 1e3:.1f} ms)")
        t_coupled, coupled = median_time(case.solve, args.repeats)
        line += (f"; coupled steady state {t_coupled:.3f} s, "
                 f"{coupled.iterations} iterations")
        if args.sweep:
            dps = pressure_range(0.0, 1200.0, 30)
            t_sweep, _ = median_time(partial(case.sweep, dps), 1)
            line += f"; 30-point sweep {t_sweep:.2f} s"
        print(line, flush=True)


if __name__ == "__main__":
    main()
