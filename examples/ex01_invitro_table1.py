"""In-vitro hypopnea at the paper's Table 1, through the Python API.

A water-filled latex cylinder (radius 12.5 mm) rests on the lower wall of a rigid pipe; the
flat upper wall leaves a 1.1 mm gap over its top. Air driven by Δp = 600 Pa accelerates through
the gap; Bernoulli's suction at the constriction (≈ p0 − c²Δp = −61 Pa) pulls the top of the
cylinder up while the upstream overpressure pushes it back and down. The coupled steady state
narrows the gap by about 0.19 % at E = 8e5 Pa, and the flow rate falls below the rigid-wall
value: the first step of flow limitation.

Run:  python examples/ex01_invitro_table1.py            (1.7 s: median of 3, 2 cores, warm)

Module-level results (used by tests/test_examples.py): ``solution``, ``narrowing``.
"""

from __future__ import annotations

import airwayfsi as af
from airwayfsi.config import config_from_dict

# Parameters (everything else: the defaults, i.e. Table 1 and model-defaults §1)
MESH_SIZE_MIN_M = 2e-4  # element size at the constriction
PRESSURE_DROP_PA = 600.0

config = config_from_dict({"mesh": {"size_min_m": MESH_SIZE_MIN_M},
                           "fluid": {"pressure_drop_Pa": PRESSURE_DROP_PA}})
case = af.build_case(config)
solution = case.solve()
narrowing = 1 - solution.constriction_height_m / solution.constriction_height_rest_m


def visualize() -> None:
    """Write the wall and pressure figures next to this script."""
    from pathlib import Path

    from airwayfsi import plotting

    here = Path(__file__).parent
    plotting.save(plotting.wall_figure(solution), here / "ex01_wall.png")
    plotting.save(plotting.pressure_figure(solution), here / "ex01_pressure.png")


if __name__ == "__main__":
    print(f"converged in {solution.iterations} iterations; residuals {solution.residuals}")
    print(f"h_c: {solution.constriction_height_rest_m * 1e3:.4f} mm -> "
          f"{solution.constriction_height_m * 1e3:.6f} mm (narrowing {narrowing * 100:.4f} %)")
    print(f"flow rate {solution.fluid.flow_rate_m3_s * 1e3:.5f} L/s "
          f"(rigid {solution.rigid.flow_rate_m3_s * 1e3:.5f} L/s)")
    visualize()
