"""Flow limitation of a soft tube: sweep Δp and find the maximal flow rate.

The latex cylinder's effective stiffness is uncertain (published effective moduli of
water-filled latex tubes are tens of kPa). With E = 5 kPa the narrowing grows to 32 % at
600 Pa, and the deformable-wall flow rate stops growing: judged as physiologists do, by the
slope of φ against Δp normalised by the rigid wall's, flow limitation sets in (slope < 0.5) at
312 Pa, reaches its plateau (slope < 0.1) at 561 Pa, and φ peaks at 650 Pa and falls beyond.

The model here is the paper's: linear elasticity and the first-order gap ``d = u_y − y′u_x``.
At this softness the wall moves by a sizeable fraction of the gap, outside the range of the
first-order gap (docs/assumptions.md). The same tube measured on its exact deformed surface
(``wall.geometry = "exact"``, the default) has no peak: flow limitation only begins (onset at
404 Pa, smallest normalised slope 0.31 up to 900 Pa). The peak belongs to the first-order
gap, not to the tube.

Run:  python examples/ex02_flow_limitation_soft_tube.py   (1.7 s: median of 3, 2 cores, warm)

Module-level results: ``curve`` and ``limitation`` (the paper's model), ``curve_exact`` and
``limitation_exact`` (the exact wall).
"""

from __future__ import annotations

import numpy as np

import airwayfsi as af
from airwayfsi.config import config_from_dict

# Parameters
YOUNGS_MODULUS_PA = 5e3
PRESSURE_DROPS_PA = np.linspace(0.0, 900.0, 19)
MESH = {"size_min_m": 4e-4, "size_max_m": 2e-3}  # coarse: the narrowing converges fast

config = config_from_dict({"mesh": MESH, "material": {"youngs_modulus_Pa": YOUNGS_MODULUS_PA},
                           "coupling": {"strategy": "newton"},
                           "wall": {"geometry": "linearised"}})  # the paper's model
case = af.build_case(config)
curve = case.sweep(PRESSURE_DROPS_PA)
limitation = curve.flow_limitation()

exact = config_from_dict({"mesh": MESH, "material": {"youngs_modulus_Pa": YOUNGS_MODULUS_PA},
                          "coupling": {"strategy": "newton"}})  # wall.geometry = "exact"
curve_exact = af.build_case(exact).sweep(PRESSURE_DROPS_PA)
limitation_exact = curve_exact.flow_limitation()


def visualize() -> None:
    """Write the flow-rate and constriction-height curves next to this script."""
    from pathlib import Path

    from airwayfsi import plotting

    here = Path(__file__).parent
    plotting.save(plotting.flow_rate_figure(curve), here / "ex02_flow_rate.png")
    plotting.save(plotting.constriction_figure(curve), here / "ex02_constriction.png")


if __name__ == "__main__":
    for p in curve.points:
        ratio = p.solution.constriction_height_m / p.constriction_height_rest_m if p.solution \
            else float("nan")
        print(f"Δp = {p.pressure_drop_Pa:6.1f} Pa  {p.outcome:9s}  h_c/h_c,rest = {ratio:.4f}  "
              f"φ = {p.flow_rate_m3_s * 1e3:.4f} L/s (rigid {p.flow_rate_rigid_m3_s * 1e3:.4f})")
    print("flow limitation (first-order gap):", limitation)
    print("flow limitation (exact wall):", limitation_exact)
    visualize()
