"""RNS/P with pressure recovery behind the in-vitro cylinder against the jet and Bernoulli.

Run:  .venv/bin/python benchmarks/bench_rnsp_recovery.py [--dp 50 200 600] [--coupled] [--ns]

On the in-vitro case of Table 1 (default mesh), for each pressure drop Δp: the rigid-channel
flow rate and throat pressure of Bernoulli (the case's model), RNS/P with the jet (default) and
RNS/P in recovery mode (``downstream="recovery"``, ``reversed_flow="sweeps"``, uniform
cross-channel grid: on the tanh-clustered default the sweeps fail at the outlet from
Δp ≈ 200 Pa), with the wall time and the sweeps of the last march, and the one-way narrowing
``hc_rest − hc`` of the wall loaded by that rigid-channel pressure (one wall response, no
feedback; it differs from the coupled narrowing by the small change of the load as the gap
narrows by 0.2 %). With ``--coupled`` also the coupled narrowing of each model (slow in
recovery mode: every coupling iteration is a swept root find). With ``--ns`` only the
Navier–Stokes reference of ``tests/test_rnsp_sweeps.py`` (rigid in-vitro channel of the
coarse test mesh, Re = 100; about 6 min) and the swept RNS/P at the same flow rate.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.coupling import solve_coupled
from airwayfsi.fluid import RNSP, Channel, FluidModel


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dp", type=float, nargs="+", default=[50.0, 100.0, 200.0, 400.0, 600.0])
    ap.add_argument("--coupled", action="store_true")
    ap.add_argument("--ns", action="store_true")
    args = ap.parse_args()
    if args.ns:
        navier_stokes_reference()
        return
    case = af.build_case(config_from_dict({}))
    w = case.wall
    ch = Channel(w.x_m, w.h_rest_m, w.width_m, w.inlet_height_m)
    models: dict[str, FluidModel] = {
        "Bernoulli": case.fluid,
        "RNS/P jet": RNSP(),
        "RNS/P recovery": RNSP(downstream="recovery", reversed_flow="sweeps",
                               eta_clustering=0.0, pressure_drop_rtol=1e-9),
    }
    head = ("| Δp (Pa) | model | Q (L/s) | throat p (Pa) | solve (s) | sweeps |"
            " one-way hc_rest − hc (µm) |")
    if args.coupled:
        head += " coupled hc_rest − hc (µm) | coupled (s) |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for dp in args.dp:
        for name, model in models.items():
            t0 = time.perf_counter()
            if isinstance(model, RNSP):
                sol, march = model.solve_detailed(ch, dp)
                sweeps = str(march.sweeps) if march is not None else "-"
            else:
                sol = model.solve(ch, dp)
                sweeps = "-"
            t_solve = time.perf_counter() - t0
            zero = np.zeros(case.wall.state_size)
            z = case.wall.response(sol, zero)
            one_way = 1e6 * (case.wall.constriction(zero)[1] - case.wall.constriction(z)[1])
            row = (f"| {dp:g} | {name} | {1e3 * sol.flow_rate_m3_s:.5f} | "
                   f"{float(np.min(sol.pressure_Pa)):.2f} | {t_solve:.1f} | {sweeps} | "
                   f"{one_way:.4f} |")
            if args.coupled:
                t0 = time.perf_counter()
                cs = solve_coupled(case.wall, model, dp)
                d = 1e6 * (cs.constriction_height_rest_m - cs.constriction_height_m)
                row += f" {d:.4f} | {time.perf_counter() - t0:.0f} |"
            print(row, flush=True)


def navier_stokes_reference() -> None:
    """NS and swept RNS/P at Re = 100 on the coarse test mesh's in-vitro channel."""
    from airwayfsi.fluid.navier_stokes import solve_navier_stokes
    from airwayfsi.fluid.rnsp import solve_rnsp

    case = af.build_case(config_from_dict({"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}))
    w = case.wall
    ch = Channel(w.x_m, w.h_rest_m, w.width_m, w.inlet_height_m)
    lower, upper = ch.walls_m
    q = 100.0 * 1.5e-5 * ch.width_m
    t0 = time.perf_counter()
    ns = solve_navier_stokes(ch.x_m, lower, upper, q, width_m=ch.width_m)
    t_ns = time.perf_counter() - t0
    grid = RNSP().march_grid(ch)
    rn = solve_rnsp(grid.x_m, 0.0, grid.h_m, q, width_m=ch.width_m, inlet="flat", n_eta=100,
                    eta_clustering=0.0, newton_tol=1e-8, reversed_flow="sweeps")
    p_ns = np.interp(rn.x_m, ns.x_m, ns.pressure_Pa)
    p_ns -= p_ns[0]
    x_mm = np.array([-6.0, -4.0, -2.0, 0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0])
    print(f"Navier–Stokes {t_ns:.0f} s, Re {ns.reynolds_number:g}, Δp {-ns.pressure_Pa[-1]:.4f} Pa")
    print("x (mm):", list(x_mm), "end", round(1e3 * rn.x_m[-1], 3))
    print("NS p (Pa):", [round(float(v), 4) for v in np.interp(x_mm * 1e-3, rn.x_m, p_ns)],
          round(float(p_ns[-1]), 4))
    print("RNS/P p (Pa):", [round(float(v), 4) for v in np.interp(x_mm * 1e-3, rn.x_m,
                                                                     rn.pressure_Pa)],
          round(float(rn.pressure_Pa[-1]), 4), f"({rn.sweeps} sweeps)")
    err = np.max(np.abs(rn.pressure_Pa - p_ns)) / -p_ns[-1]
    print(f"largest |p_RNSP − p_NS| / drop: {100 * err:.1f} %")
    print("separation (mm): NS", ns.separation_x_m and 1e3 * ns.separation_x_m,
          "RNS/P", rn.separation_x_m and 1e3 * rn.separation_x_m)
    print("shear on the cylinder wall, last 4 NS stations (Pa):", ns.tau_upper_Pa[-4:])


if __name__ == "__main__":
    main()
