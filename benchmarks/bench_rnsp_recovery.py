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
Navier–Stokes references of ``tests/test_rnsp_sweeps.py`` and the swept RNS/P at the same
flow rate: the rigid in-vitro channel of the coarse test mesh extended by a straight
continuation of 100 mm at the outlet gap, Re = 100, as the rig (flat wall and cylinder) and
as the symmetric channel of the same gap (a few minutes each).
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


#: Length (m) of the straight continuation at the outlet gap behind the in-vitro channel for
#: the Navier–Stokes comparison (both bubbles close inside it: NS and RNS/P reattach ≈ 41 mm
#: behind the last table station at Re = 100).
EXTENSION_M = 0.1


def extended_stations(ch: Channel, length_m: float = EXTENSION_M) -> tuple[np.ndarray, np.ndarray]:
    """RNS/P stations and gaps of ``ch`` (``RNSP().march_grid``: from h = 5 hc to the last
    table station) followed by a straight continuation at the outlet gap, ``length_m`` long,
    in steps of 4× the last march step (the same stations as ``tests/test_rnsp_sweeps.py``)."""
    grid = RNSP().march_grid(ch)
    n = int(np.ceil(length_m / (4.0 * (grid.x_m[-1] - grid.x_m[-2]))))
    x_ext = grid.x_m[-1] + np.linspace(0.0, length_m, n + 1)[1:]
    return (np.concatenate([grid.x_m, x_ext]),
            np.concatenate([grid.h_m, np.full(n, grid.h_m[-1])]))


def navier_stokes_reference() -> None:
    """NS and swept RNS/P at Re = 100 on the coarse test mesh's in-vitro channel, extended by
    a straight continuation: the rig (flat lower wall, cylinder above) and the symmetric
    channel of the same gap (walls ∓h/2), which is the problem RNS/P solves for either (its
    equations depend on the gap only: Prandtl's transposition)."""
    from airwayfsi.fluid.navier_stokes import solve_navier_stokes
    from airwayfsi.fluid.rnsp import solve_rnsp

    case = af.build_case(config_from_dict({"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}))
    w = case.wall
    ch = Channel(w.x_m, w.h_rest_m, w.width_m, w.inlet_height_m)
    q = 100.0 * 1.5e-5 * ch.width_m
    x, h = extended_stations(ch)
    rn = solve_rnsp(x, 0.0, h, q, width_m=ch.width_m, inlet="flat", n_eta=100,
                    eta_clustering=0.0, newton_tol=1e-8, reversed_flow="sweeps")
    # NS: the table's stations upstream of the RNS/P start too, and its default inlet (a
    # Poiseuille profile 5 h0 upstream of the first table station), so that the flow arrives
    # at the RNS/P start as in the rig; PCHIP walls (the RNS/P gap; a clamped cubic spline
    # rings where the cylinder, slope 2.9 at the table's end, meets the straight continuation)
    up = ch.x_m < x[0] - 1e-9
    x_ns = np.concatenate([ch.x_m[up], x])
    h_ns = np.concatenate([ch.h_m[up], h])
    k0 = int(np.count_nonzero(up))  # NS station of the RNS/P start
    assert rn.separation_x_m is not None and rn.reattachment_x_m is not None
    x_s, x_r = rn.separation_x_m, rn.reattachment_x_m
    x_mm = np.array([-6.0, -4.0, -2.0, 0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 20.0, 40.0, 60.0,
                     80.0, 100.0])
    print(f"RNS/P ({x.size} stations to {1e3 * x[-1]:.2f} mm, {rn.sweeps} sweeps): separation "
          f"{1e3 * x_s:.4f} mm, reattachment {1e3 * x_r:.4f} mm")
    print("x (mm):", x_mm.tolist(), "end", round(1e3 * x[-1], 3))
    print("RNS/P p (Pa):", [round(float(v), 4) for v in np.interp(x_mm * 1e-3, x, rn.pressure_Pa)],
          round(float(rn.pressure_Pa[-1]), 4))
    for name, lower in (("symmetric", -0.5 * h_ns), ("rig", np.zeros_like(h_ns))):
        t0 = time.perf_counter()
        ns = solve_navier_stokes(x_ns, lower, lower + h_ns, q, width_m=ch.width_m,
                                 wall_interpolation="pchip")
        t_ns = time.perf_counter() - t0
        p_ns = ns.pressure_Pa[k0:] - ns.pressure_Pa[k0]
        drop = -p_ns[-1]
        err = np.abs(rn.pressure_Pa - p_ns) / drop
        print(f"\n{name}: Navier–Stokes {t_ns:.0f} s, {ns.n_dofs} unknowns, Re "
              f"{ns.reynolds_number:g}, Δp from the RNS/P start {drop:.4f} Pa")
        print("NS p (Pa):", [round(float(v), 4) for v in np.interp(x_mm * 1e-3, x, p_ns)],
              round(float(p_ns[-1]), 4))
        print(f"largest |p_RNSP − p_NS| / drop: {100 * err.max():.2f} % at "
              f"x = {1e3 * x[np.argmax(err)]:.2f} mm")
        for wall, s_ns, r_ns in (("lower", ns.separation_lower_x_m, ns.reattachment_lower_x_m),
                                 ("upper", ns.separation_upper_x_m, ns.reattachment_upper_x_m)):
            print(f"NS {wall} wall: separation", s_ns and round(1e3 * s_ns, 4),
                  "mm, reattachment", r_ns and round(1e3 * r_ns, 4), "mm")
        s_u, r_u = ns.separation_upper_x_m, ns.reattachment_upper_x_m
        if s_u is not None and r_u is not None:
            print(f"RNS/P − NS (upper wall): separation {100 * (x_s / s_u - 1):+.2f} % of the "
                  f"distance from the throat, reattachment {100 * (x_r / r_u - 1):+.2f} %, "
                  f"bubble length {100 * ((x_r - x_s) / (r_u - s_u) - 1):+.2f} %")


if __name__ == "__main__":
    main()
