"""Bernoulli and RNS/P on a rigid channel, with the Navier–Stokes reference.

A slender Gaussian bump (height 0.25 of the 2 mm gap, width 2.5 gaps) at a modest Reynolds
number: the viscous models (RNS/P, marching the boundary-layer equations; the steady 2D
Navier–Stokes equations) agree within a few percent on the pressure drop, while inviscid
Bernoulli, which knows nothing of wall friction, underestimates it.

Run:  python examples/ex03_bernoulli_vs_rnsp_channel.py   (4.7 s: median of 3, 2 cores)

Module-level results: ``drops`` (Pa, by model).
"""

from __future__ import annotations

import numpy as np

from airwayfsi.fluid import Bernoulli, Channel
from airwayfsi.fluid.navier_stokes import solve_navier_stokes
from airwayfsi.fluid.rnsp import solve_rnsp

# Parameters
GAP_M = 2e-3
WIDTH_M = 0.025
FLOW_RATE_M3_S = 1.5e-5  # Re = q/ν = 40
x = np.linspace(-10 * GAP_M, 20 * GAP_M, 301)
y_lower = 0.25 * GAP_M * np.exp(-((x / (2.5 * GAP_M)) ** 2))
y_upper = np.full_like(x, GAP_M)

ns = solve_navier_stokes(x, y_lower, y_upper, FLOW_RATE_M3_S, width_m=WIDTH_M)
rn = solve_rnsp(x, y_lower, y_upper, FLOW_RATE_M3_S, width_m=WIDTH_M)
# Bernoulli at the same flow rate: Δp(φ) is quadratic, so scale a unit-Δp solve
channel = Channel.from_profile(x, y_upper - y_lower, WIDTH_M)
unit = Bernoulli(1.05).solve(channel, 1.0)
drops = {"navier-stokes": float(-ns.pressure_Pa[-1]), "rnsp": float(-rn.pressure_Pa[-1]),
         "bernoulli": float((FLOW_RATE_M3_S / unit.flow_rate_m3_s) ** 2)}

if __name__ == "__main__":
    for name, dp in drops.items():
        print(f"{name:14s} Δp = {dp:.4f} Pa  ({(dp / drops['navier-stokes'] - 1) * 100:+.1f} % "
              "vs Navier–Stokes)")
