"""Issue targets for RNS/P: a coupled steady state at Table 1 and a 30-point Δp sweep, against
Bernoulli in the same process.

Run:  OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_rnsp_targets.py [--repeats 5]

The default in-vitro case (mesh, assembly and the numba kernel's load or compilation done
first, not timed) with Bernoulli and with RNS/P: medians of ``--repeats`` coupled steady states
at Table 1 (600 Pa, each from rest) and of ``--repeats`` sweeps of 30 points 0–1200 Pa (each
point from the last: secant predictor), with their coupling iterations and fluid solves; for
RNS/P also the sweep as it was before each point's rigid channel was solved once
(``coupling/sweep.py``'s ``_RigidOnce`` bypassed). Ratios: RNS/P over Bernoulli, and before
over now. Targets: steady state ≤ 0.3 s, sweep ≤ 5 s.
"""

from __future__ import annotations

import argparse
import importlib
from functools import partial
from typing import Any

import numpy as np
from _timing import median_time

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.coupling import pressure_range

sweep_module = importlib.import_module("airwayfsi.coupling.sweep")


class Counted:
    """A fluid model that counts its solves."""

    def __init__(self, fluid: Any) -> None:
        self.fluid = fluid
        self.solves = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.fluid, name)

    def solve(self, *args: Any, **kwargs: Any) -> Any:
        self.solves += 1
        return self.fluid.solve(*args, **kwargs)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    dps = pressure_range(0.0, 1200.0, 30)
    rows = []
    states: dict[str, np.ndarray] = {}
    for model in ("bernoulli", "rnsp"):
        case = af.build_case(config_from_dict({"fluid": {"model": model}}))
        case.solve()  # the numba kernel's load or compilation, the operator if any
        counted = Counted(case.fluid)
        case.fluid = counted  # type: ignore[assignment]
        counted.solves = 0
        t_state, sol = median_time(case.solve, args.repeats)
        state_solves = counted.solves / max(1, args.repeats)
        variants = [("now", None)]
        if model == "rnsp":
            variants.insert(0, ("before: rigid channel solved twice per point",
                                lambda fluid, *_: fluid))
        for label, patch in variants:
            original = sweep_module._RigidOnce
            if patch is not None:
                sweep_module._RigidOnce = patch
            counted.solves = 0
            try:
                t_sweep, sw = median_time(partial(case.sweep, dps), args.repeats)
            finally:
                sweep_module._RigidOnce = original
            states[f"{model} {label}"] = np.array([p.solution.state_m for p in sw.points
                                                   if p.solution is not None])
            rows.append((model, label, t_state, sol.iterations, state_solves, t_sweep,
                         sum(p.iterations for p in sw.points),
                         counted.solves / max(1, args.repeats),
                         sum(p.converged for p in sw.points)))
    base_state = rows[0][2]
    base_sweep = rows[0][5]
    print("| model | sweep variant | steady state (s) | × Bernoulli | coupling its | fluid solves "
          "| 30-point sweep (s) | × Bernoulli | coupling its | fluid solves | converged |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for model, label, ts, its, ns, tw, wits, nw, conv in rows:
        print(f"| {model} | {label} | {ts:.3f} | {ts / base_state:.2f} | {its} | {ns:.0f} "
              f"| {tw:.2f} | {tw / base_sweep:.2f} | {wits} | {nw:.0f} | {conv}/30 |")
    before = [r for r in rows if r[1].startswith("before")][0]
    now = [r for r in rows if r[0] == "rnsp" and r[1] == "now"][0]
    diff = float(np.max(np.abs(states["rnsp now"] - states[f"rnsp {before[1]}"])))
    print(f"\nRNS/P sweep before / now: {before[5] / now[5]:.2f}× (largest state difference "
          f"{diff:.1e} m)")
    print(f"targets: steady state {now[2]:.3f} s (≤ 0.3 s), sweep {now[5]:.2f} s (≤ 5 s)")


if __name__ == "__main__":
    main()
