"""Where the open branch ends: the in-vitro closing search and the large-deformation Pcrit.

Run:  .venv/bin/python benchmarks/bench_closure.py [--repeats 3] [--large]

Medians, in one process, after meshing, assembly and the compliance operator (each timed case
is built once), each as a multiple of one steady state of the same case at Table 1 measured
in the same run:

* the in-vitro tube's closing search (``closing_upstream_pressure``, ps = 0, P_us raised in
  20 steps from 1 % of 4000 Pa to 4000 Pa, the end bisected to 1e-3 Pa) at E = 5 kPa — the
  soft tube of the reproduction's collapse section — on its exact and its first-order wall;
* with ``--large``: the clinical Pcrit of the soft palate with the neo-Hookean solid
  (``Case.pcrit()``, ps = −600 Pa), once (a search takes minutes).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from _timing import median_time

import airwayfsi as af
from airwayfsi.cases.base import coupling_settings
from airwayfsi.config import config_from_dict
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


def large() -> None:
    case, setup = built({"case": "palate", "material": {"model": "neo-hookean"}})
    t0 = time.perf_counter()
    case.solve()
    one = time.perf_counter() - t0
    case, setup = built({"case": "palate", "material": {"model": "neo-hookean"}})
    t0 = time.perf_counter()
    res = case.pcrit()
    t = time.perf_counter() - t0
    fit = "no fit" if res.starling is None else f"Starling {res.starling.pcrit_Pa:.2f} Pa"
    print("\n| clinical Pcrit, neo-Hookean palate | set-up (s) | one steady state (s) | "
          "Pcrit (s) | ratio | result |")
    print("|---|---|---|---|---|---|")
    print(f"| ps = {res.downstream_pressure_Pa:g} Pa | {setup:.2f} | {one:.2f} | {t:.1f} | "
          f"{t / one:.0f} | {res.pressure_Pa:.2f} Pa ({fit}), {res.evaluations} solves |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--large", action="store_true", help="the neo-Hookean palate's Pcrit too")
    args = ap.parse_args()
    invitro(args.repeats)
    if args.large:
        large()


if __name__ == "__main__":
    main()
