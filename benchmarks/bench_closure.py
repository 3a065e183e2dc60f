"""Where the open branch ends: the in-vitro closing search and the large-deformation Pcrit.

Run:  .venv/bin/python benchmarks/bench_closure.py [--repeats 3] [--large
      [--large-repeats 3] [--baseline]] [--skip-invitro]

Medians, in one process, after meshing, assembly and the compliance operator (each timed case
is built once), each as a multiple of one steady state of the same case at Table 1 measured
in the same run:

* the in-vitro tube's closing search (``closing_upstream_pressure``, ps = 0, P_us raised in
  20 steps from 1 % of 4000 Pa to 4000 Pa, the end bisected to 1e-3 Pa) at E = 5 kPa — the
  soft tube of the reproduction's collapse section — on its exact and its first-order wall;
* with ``--large``: the clinical Pcrit of the soft palate with the neo-Hookean solid
  (``Case.pcrit()``, ps = −600 Pa), ``--large-repeats`` times (a search takes a minute),
  each on a case built anew; with ``--baseline`` alternating with the search as it was
  before its speed-ups (``previous_search``), the ratio against it.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import statistics
import time
from collections.abc import Iterator
from typing import Any

from _timing import median_time

import airwayfsi as af
from airwayfsi.cases.base import coupling_settings
from airwayfsi.config import config_from_dict
from airwayfsi.coupling import HyperelasticWall
from airwayfsi.coupling.clinical_pcrit import closing_upstream_pressure


def built(data: dict[str, Any]) -> tuple[af.Case, float]:
    t0 = time.perf_counter()
    case = af.build_case(config_from_dict(data))
    case.ensure_compliance()
    return case, time.perf_counter() - t0


def invitro(repeats: int) -> None:
    print("| in-vitro closing search, E = 5 kPa | set-up (s) | one steady state (s) | search (s) "
          "| ratio | result |")
    print("|---|---|---|---|---|---|")
    for geometry in ("exact", "linearised"):
        case, setup = built({"case": "invitro", "material": {"youngs_modulus_Pa": 5e3},
                             "wall": {"geometry": geometry}})
        one, _ = median_time(case.solve, repeats)
        settings = coupling_settings(case.config.coupling)

        def search(case: af.Case = case, settings: Any = settings) -> Any:
            return closing_upstream_pressure(case.wall, case.fluid, 0.0, 40.0, 4000.0, settings,
                                             case.relaxation, steps=20)

        t, b = median_time(search, repeats)
        print(f"| {geometry} wall | {setup:.2f} | {one:.4f} | {t:.3f} | {t / one:.0f} | "
              f"Δp = {b.pressure_Pa:.1f} Pa, then {b.beyond}; smallest gap "
              f"{b.gap_before_m * 1e3:.3f} mm; {b.evaluations} solves |")


@contextlib.contextmanager
def previous_search() -> Iterator[None]:
    """The large-deformation search as it was before its speed-ups (RESULTS §7c): the flow
    rate held to 1e-12 whatever the wall's accuracy, the first state tried from rest and then
    approached in 8 equal steps, and no predictors (each state from the last one)."""
    cp = importlib.import_module("airwayfsi.coupling.clinical_pcrit")

    def approach(solve: Any, wall: Any, settings: Any, p: float, ps: float, steps: int = 8,
                 from_rest: bool = True) -> Any:
        # from rest, then 8 equal steps in ps, each from the last state
        point, sol = cp._attempt(solve, p, ps, None)
        if sol is not None or point.status != "no steady state":
            return point, sol, 1
        count, z = 1, None
        for k in range(1, steps + 1):
            count += 1
            point, sol = cp._attempt(solve, p, p - (p - ps) * k / steps, z)
            if sol is None:
                return point, None, count
            z = sol.state_m
        return (cp.UpstreamPoint(p, "open", sol.fluid.flow_rate_m3_s,
                                 sol.constriction_height_m), sol, count)

    saved = (HyperelasticWall.response_rtol, cp._secant, cp._limited, cp._approach)
    HyperelasticWall.response_rtol = property(lambda self: 0.0)  # type: ignore[assignment]
    cp._secant = lambda wall, settings, p, last, before: None if last is None else last[1]
    cp._limited = lambda wall, settings, current, proposed: current
    cp._approach = approach
    try:
        yield
    finally:
        (HyperelasticWall.response_rtol, cp._secant, cp._limited,  # type: ignore[misc]
         cp._approach) = saved


def large(repeats: int, baseline: bool) -> None:
    print("\n| clinical Pcrit, neo-Hookean palate, ps = -600 Pa | set-up (s) | Pcrit (s) | "
          "× | Pcrit (Pa) | Starling (Pa), points | solves |")
    print("|---|---|---|---|---|---|---|")
    variants = [("previous", previous_search), ("now", contextlib.nullcontext)] if baseline \
        else [("now", contextlib.nullcontext)]
    times: dict[str, list[float]] = {name: [] for name, _ in variants}
    rows: dict[str, str] = {}
    setups: list[float] = []
    for _ in range(max(1, repeats)):  # the variants alternate, so a slow spell hits both
        for name, ctx in variants:
            case, setup = built({"case": "palate", "material": {"model": "neo-hookean"}})
            setups.append(setup)
            with ctx():
                t0 = time.perf_counter()
                res = case.pcrit()
                times[name].append(time.perf_counter() - t0)
            fit = "no fit" if res.starling is None else (
                f"{res.starling.pcrit_Pa:.2f}, {len(res.starling.upstream_pressures_Pa)}")
            rows[name] = f"{res.pressure_Pa:.2f} | {fit} | {res.evaluations}"
    base = statistics.median(times[variants[0][0]])
    for name, _ in variants:
        t = statistics.median(times[name])
        print(f"| {name} | {statistics.median(setups):.2f} | {t:.1f} | {base / t:.2f} | "
              f"{rows[name]} |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--large", action="store_true", help="the neo-Hookean palate's Pcrit too")
    ap.add_argument("--large-repeats", type=int, default=1)
    ap.add_argument("--baseline", action="store_true",
                    help="with --large: the search as it was before, alternating")
    ap.add_argument("--skip-invitro", action="store_true")
    args = ap.parse_args()
    if not args.skip_invitro:
        invitro(args.repeats)
    if args.large:
        large(args.large_repeats, args.baseline)


if __name__ == "__main__":
    main()
