"""The Navier–Stokes reference as a fluid model: a :class:`~airwayfsi.fluid.base.Channel` in,
a :class:`~airwayfsi.fluid.base.FluidSolution` out, like the reduced models.

It solves the steady 2D Navier–Stokes equations between the channel's two walls
(:mod:`.solver`): the lower wall ``channel.lower_wall_m`` (flat at 0 if the channel gives only
the gap) and the upper wall ``lower + h``. Unlike the reduced models it depends on both walls,
not only on the gap, and it is slow (seconds to a minute), so it checks the reduced models on
a rigid geometry; it is not offered to the coupling (``fluid.model`` does not list it).

The returned pressure is gauge: the mean wall pressure, ``p0 = ps + Δp`` at the first station
and ``ps`` at the last; the wall shear is the fluid's on each wall.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..._types import FloatArray
from ...constants import AIR_DENSITY_KG_M3, AIR_VISCOSITY_PA_S
from .._checks import int_in, positive_float
from ..base import Channel, FluidSolution, JacobianKind, finite_difference_jacobian
from .solver import NavierStokesResult, solve_navier_stokes, solve_navier_stokes_pressure_drop


@dataclass(frozen=True)
class NavierStokes:
    """Steady Navier–Stokes flow in a rigid channel (Taylor–Hood, Newton, Re continuation).

    Attributes
    ----------
    density_kg_m3, viscosity_Pa_s : float
        ρ (kg/m³) and μ (Pa·s), > 0.
    mesh_size : float
        Streamwise cell length over the constriction, in units of the smallest gap, > 0.
    cells_across : int
        Cells across the channel, in [2, 400].
    pressure_drop_rtol : float
        Relative tolerance on Δp of the flow-rate root find, in [1e-8, 1e-2].
    """

    density_kg_m3: float = AIR_DENSITY_KG_M3
    viscosity_Pa_s: float = AIR_VISCOSITY_PA_S
    mesh_size: float = 0.1
    cells_across: int = 16
    pressure_drop_rtol: float = 1e-4
    name: str = "navier-stokes"

    def __post_init__(self) -> None:
        positive_float("density_kg_m3", self.density_kg_m3)
        positive_float("viscosity_Pa_s", self.viscosity_Pa_s)
        positive_float("mesh_size", self.mesh_size)
        int_in("cells_across", self.cells_across, 2, 400)
        if not 1e-8 <= self.pressure_drop_rtol <= 1e-2:
            raise ValueError(f"pressure_drop_rtol must lie in [1e-8, 1e-2], got "
                             f"{self.pressure_drop_rtol!r}")

    @property
    def jacobian_kind(self) -> JacobianKind:
        """``"finite-difference"``: no cheaper Jacobian than two solves per station."""
        return "finite-difference"

    def pressure_jacobian(self, channel: Channel, pressure_drop_Pa: float,
                          outlet_pressure_Pa: float = 0.0) -> FloatArray | sp.csr_matrix:
        """``∂p/∂h`` (Pa/m), shape (n, n), by central differences (two solves per station)."""
        return finite_difference_jacobian(self, channel, pressure_drop_Pa, outlet_pressure_Pa)

    def solve(self, channel: Channel, pressure_drop_Pa: float,
              outlet_pressure_Pa: float = 0.0) -> FluidSolution:
        """Mean wall pressure (Pa) and flow rate (m³/s) for ``Δp = p0 − ps`` > 0 (Pa)."""
        positive_float("pressure_drop_Pa", pressure_drop_Pa)
        lower, upper = channel.walls_m
        t0 = time.perf_counter()
        res = solve_navier_stokes_pressure_drop(
            channel.x_m, lower, upper, pressure_drop_Pa, width_m=channel.width_m,
            density_kg_m3=self.density_kg_m3, viscosity_Pa_s=self.viscosity_Pa_s,
            mesh_size=self.mesh_size, cells_across=self.cells_across,
            rtol=self.pressure_drop_rtol)
        return self._solution(channel, res, outlet_pressure_Pa, time.perf_counter() - t0)

    def solve_flow_rate(self, channel: Channel, flow_rate_m3_s: float,
                        outlet_pressure_Pa: float = 0.0) -> FluidSolution:
        """The solution at an imposed flow rate ``Q`` (m³/s); Δp is an output."""
        lower, upper = channel.walls_m
        t0 = time.perf_counter()
        res = solve_navier_stokes(
            channel.x_m, lower, upper, flow_rate_m3_s, width_m=channel.width_m,
            density_kg_m3=self.density_kg_m3, viscosity_Pa_s=self.viscosity_Pa_s,
            mesh_size=self.mesh_size, cells_across=self.cells_across)
        return self._solution(channel, res, outlet_pressure_Pa, time.perf_counter() - t0)

    def _solution(self, channel: Channel, res: NavierStokesResult, ps: float,
                  seconds: float) -> FluidSolution:
        x, h = channel.x_m, channel.h_m
        drop = float(-res.pressure_Pa[-1])
        i_min = int(np.argmin(h))
        tau = np.maximum(np.abs(res.tau_lower_Pa), np.abs(res.tau_upper_Pa))
        k_max = int(np.argmax(tau))
        return FluidSolution(
            x_m=x, pressure_Pa=ps + drop + res.pressure_Pa, flow_rate_m3_s=res.flow_rate_m3_s,
            constriction_x_m=float(x[i_min]), constriction_height_m=float(h[i_min]),
            separation_x_m=res.separation_x_m, pressure_drop_Pa=drop, model=self.name,
            extras={"reynolds_number": res.reynolds_number,
                    "wall_shear_max_Pa": float(tau[k_max]),
                    "wall_shear_max_x_m": float(x[k_max]),
                    "solve_time_s": seconds},
            wall_shear_lower_Pa=np.asarray(res.tau_lower_Pa),
            wall_shear_upper_Pa=np.asarray(res.tau_upper_Pa),
            reattachment_x_m=res.reattachment_x_m)
