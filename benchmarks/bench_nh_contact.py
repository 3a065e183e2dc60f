"""The large-deformation (neo-Hookean) velum closed by its tissue pressure: contact from rest.

Run:  .venv/bin/python benchmarks/bench_nh_contact.py [--tissue 300 600 900 1500]
      [--baseline]

For each tissue pressure (Pa, gauge) the coarse palate mesh of the tests (size 0.8–1.5 mm)
with ``material.model = "neo-hookean"`` and contact is built once, and the wall's equilibrium
with no intraluminal pressure is solved with contact from rest (``contact_response``: the
load steps of ``solve_with_obstacle``). Printed: the time, the semi-smooth iterations, the
nodes in contact, the peak contact pressure, and how often the monolithic Newton took over a
load step. With ``--baseline`` the same solve with the semi-smooth iteration alone (the
solver as it was before the monolithic fallback), in the same process.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import airwayfsi as af
import airwayfsi.solid.hyperelastic_contact as hc
from airwayfsi.config import config_from_dict
from airwayfsi.coupling.contact import contact_response
from airwayfsi.errors import SolidSolveError
from airwayfsi.fluid.base import FluidSolution


def solve(tissue_Pa: float) -> str:
    case = af.build_case(config_from_dict({
        "case": "palate", "material": {"model": "neo-hookean"},
        "mesh": {"size_min_m": 8e-4, "size_max_m": 1.5e-3},
        "fluid": {"tissue_pressure_Pa": tissue_Pa}, "coupling": {"contact": True}}))
    wall = case.wall
    z0 = np.zeros(wall.state_size)
    x = wall.channel(z0).x_m
    fluid = FluidSolution(x, np.zeros(x.size), 0.0, float(x[0]), 0.0, None, 0.0, "none")
    calls = {"monolithic": 0, "failed": 0}
    inner = hc._monolithic

    def counted(*args, **kwargs):  # type: ignore[no-untyped-def]
        calls["monolithic"] += 1
        try:
            return inner(*args, **kwargs)
        except SolidSolveError:
            calls["failed"] += 1
            raise

    hc._monolithic = counted
    t0 = time.perf_counter()
    try:
        _, c = contact_response(wall, fluid, z0)
        out = (f"closed, {c.iterations} iterations, {int(np.sum(c.active))} nodes in contact, "
               f"peak {float(np.max(c.load)):.0f} Pa")
    except SolidSolveError as err:
        out = f"FAILED: {str(err)[:90]}"
    finally:
        hc._monolithic = inner
    return (f"{time.perf_counter() - t0:7.1f} s  {out}; monolithic {calls['monolithic']} "
            f"(failed {calls['failed']})")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tissue", type=float, nargs="+", default=[300.0, 600.0, 900.0, 1500.0])
    ap.add_argument("--baseline", action="store_true")
    a = ap.parse_args()
    robust = hc._robust
    for tp in a.tissue:
        print(f"tissue {tp:6.0f} Pa  now      {solve(tp)}", flush=True)
        if a.baseline:
            def semismooth_only(args, base, pressures, initial, lam, quick=False):  # type: ignore[no-untyped-def]
                return hc._semismooth(*args, base, pressures, initial, lam), False
            hc._robust = semismooth_only
            try:
                print(f"tissue {tp:6.0f} Pa  baseline {solve(tp)}", flush=True)
            finally:
                hc._robust = robust


if __name__ == "__main__":
    main()
