"""The quasi-static coupling loop: fluid → wall pressure → structure → new gap → …

Each iteration::

    h = h_rest − d_k                      # gap seen by the fluid
    p, φ = fluid(h, Δp)                   # wall pressure and flow rate
    d̃ = wall(p)                           # gap reduction under that pressure
    r_k = d̃ − d_k                         # fixed-point residual
    d_{k+1} = relaxation(d_k, r_k)        # Aitken or constant under-relaxation

until ``‖r_k‖ / ‖d̃‖ < tol_displacement`` and the flow rate on the updated wall ``d̃`` differs
from that of the iterate ``d_k`` by less than ``tol_flow_rate`` (relative). The returned state
is ``d = d̃`` with the fluid solved on it, so the reported constriction height, pressure and
flow rate belong to one consistent wall shape. The recorded flow-rate residuals are the
change between successive iterates while the wall still moves, and that final check after.

A solve that does not converge raises :class:`ConvergenceError` with the residual history; a gap
that closes (h ≤ 0 somewhere) raises :class:`ClosureError`. Neither returns a state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial

import numpy as np

from .._types import FloatArray
from ..errors import (
    ClosureError,
    ConvergenceError,
    FluidModelError,
)
from ..fluid.base import Channel, FluidModel, FluidSolution
from .relaxation import AitkenRelaxation, Relaxation
from .walls import Wall


def _jacobian_at(wall: Wall, fluid: FluidModel, gap: FloatArray, pressure_drop_Pa: float,
                 outlet_pressure_Pa: float) -> FloatArray:
    jac = residual_jacobian(wall, fluid, gap, pressure_drop_Pa, outlet_pressure_Pa)
    if jac is None:
        raise ValueError("the Newton strategy needs the wall's compliance matrix "
                         "(coupling.operator = 'compliance' or 'auto')")
    return jac


@dataclass(frozen=True)
class CouplingSettings:
    """Convergence control of the coupled solve.

    Attributes
    ----------
    tolerance_displacement : float
        Bound on the relative change of the wall displacement ``‖r‖ / ‖d‖`` (dimensionless).
    tolerance_flow_rate : float
        Bound on the relative change of the flow rate between iterations.
    max_iterations : int
        Iterations allowed before :class:`ConvergenceError`.
    absolute_displacement_m : float
        Floor (m) under ``‖d‖`` in the relative residual, for loads that barely move the wall.
    """

    tolerance_displacement: float = 1e-9
    tolerance_flow_rate: float = 1e-12
    max_iterations: int = 200
    absolute_displacement_m: float = 1e-18

    def __post_init__(self) -> None:
        if not 0 < self.tolerance_displacement < 1:
            raise ValueError("tolerance_displacement must be in (0, 1)")
        if not 0 < self.tolerance_flow_rate < 1:
            raise ValueError("tolerance_flow_rate must be in (0, 1)")
        if self.max_iterations < 1:
            raise ValueError("max_iterations must be >= 1")


@dataclass(frozen=True)
class CoupledSolution:
    """A converged quasi-static steady state.

    Attributes
    ----------
    pressure_drop_Pa : float
        Imposed ``p0 − ps`` (Pa).
    gap_m : (n,) array
        Deformed gap ``h = h_rest − d`` (m) on the wall's grid.
    displacement_m : (n,) array
        Gap reduction ``d`` (m).
    fluid : FluidSolution
        Fluid solution on the deformed gap.
    rigid : FluidSolution
        Fluid solution on the gap at rest (the rigid-wall reference).
    iterations : int
        Coupling iterations used.
    residuals : list of float
        Relative displacement residual at each iteration.
    strategy : str
        Relaxation strategy used.
    """

    pressure_drop_Pa: float
    x_m: FloatArray
    h_rest_m: FloatArray
    gap_m: FloatArray
    displacement_m: FloatArray
    fluid: FluidSolution
    rigid: FluidSolution
    iterations: int
    residuals: list[float] = field(default_factory=list)
    flow_rate_residuals: list[float] = field(default_factory=list)
    strategy: str = "aitken"
    converged: bool = True

    @property
    def constriction_height_m(self) -> float:
        """Minimum deformed gap (m)."""
        return self.fluid.constriction_height_m

    @property
    def constriction_height_rest_m(self) -> float:
        """Minimum gap at rest (m)."""
        return self.rigid.constriction_height_m


def _channel(wall: Wall, gap: FloatArray) -> Channel:
    return Channel(wall.x_m, gap, wall.width_m, wall.inlet_height_m)


def _fluid(fluid: FluidModel, channel: Channel, pressure_drop_Pa: float,
           outlet_pressure_Pa: float, k: int, residuals: list[float]) -> FluidSolution:
    """``fluid.solve`` with its failures turned into :class:`FluidModelError`."""
    try:
        return fluid.solve(channel, pressure_drop_Pa, outlet_pressure_Pa)
    except (RuntimeError, ValueError, ArithmeticError) as err:
        where = "on the rigid channel" if k == 0 else f"in coupling iteration {k}"
        raise FluidModelError(
            f"the {fluid.name} model failed at Δp = {pressure_drop_Pa:.6g} "
            f"Pa {where} (minimum gap {float(np.min(channel.h_m)):.6g} m): "
            f"{type(err).__name__}: {err}", pressure_drop_Pa, k, residuals) from err


def _wall_response(wall: Wall, sol: FluidSolution) -> FloatArray:
    """The wall's gap reduction under the fluid's pressure, and its shear when the wall
    applies it (``wall.applies_shear``) and the model computes it."""
    shear = sol.wall_shear_lower_Pa if wall.applies_shear else None
    return np.asarray(wall.displacement(sol.pressure_Pa, shear))


def _relative_change(new: float, old: float | None) -> float:
    """``|new − old| / |new|`` (1 without a previous value, 0 when both vanish)."""
    if old is None:
        return 1.0
    if new == 0.0:
        return 0.0 if old == 0.0 else 1.0
    return abs(new - old) / abs(new)


def residual_jacobian(wall: Wall, fluid: FluidModel, gap: FloatArray, pressure_drop_Pa: float,
                      outlet_pressure_Pa: float) -> FloatArray | None:
    """``∂r/∂d = −C ∂p/∂h − I`` (n, n) at the gap ``h``, or None without a compliance matrix.

    ``C`` is the wall's compliance; ``∂p/∂h`` the fluid model's ``pressure_jacobian`` (exact,
    or the approximation that the Newton strategy corrects by Broyden updates, as the model
    declares in ``jacobian_kind``).
    """
    compliance = wall.compliance
    if compliance is None:
        return None
    p_h = fluid.pressure_jacobian(_channel(wall, gap), pressure_drop_Pa, outlet_pressure_Pa)
    cp = compliance @ p_h  # dense @ sparse (Bernoulli) or dense @ dense
    return np.asarray(-np.asarray(cp) - np.eye(gap.size))


def solve_coupled(
    wall: Wall,
    fluid: FluidModel,
    pressure_drop_Pa: float,
    outlet_pressure_Pa: float = 0.0,
    settings: CouplingSettings | None = None,
    relaxation: Relaxation | None = None,
    initial_displacement_m: FloatArray | None = None,
) -> CoupledSolution:
    """Iterate fluid and wall to a quasi-static steady state; see the module docstring.

    Parameters
    ----------
    wall : Wall
        The structure on the fluid grid.
    fluid : FluidModel
        The fluid model.
    pressure_drop_Pa : float
        ``Δp = p0 − ps`` (Pa).
    outlet_pressure_Pa : float
        ``ps`` (Pa, gauge).
    settings : CouplingSettings, optional
        Tolerances and iteration limit.
    relaxation : Relaxation, optional
        Update strategy (default Aitken from ω = 0.5); it is reset before use.
    initial_displacement_m : (n,) array, optional
        Starting gap reduction (m), e.g. a previous sweep point; default zero (rigid shape).

    Raises
    ------
    ConvergenceError
        If the tolerances are not met within ``settings.max_iterations``.
    ClosureError
        If the gap becomes ≤ 0 somewhere.
    """
    settings = settings or CouplingSettings()
    relax = relaxation if relaxation is not None else AitkenRelaxation()
    relax.reset()
    h_rest = wall.h_rest_m
    rigid = _fluid(fluid, _channel(wall, h_rest), pressure_drop_Pa, outlet_pressure_Pa, 0, [])
    d = (np.zeros_like(h_rest) if initial_displacement_m is None
         else np.array(initial_displacement_m, dtype=float, copy=True))
    residuals: list[float] = []
    phi_residuals: list[float] = []
    phi_prev: float | None = None
    for k in range(1, settings.max_iterations + 1):
        gap = h_rest - d
        if np.any(gap <= 0):
            i = int(np.argmin(gap))
            raise ClosureError(
                f"closure at Δp = {pressure_drop_Pa:.6g} Pa: the wall reached the opposite wall "
                f"at x = {wall.x_m[i]:.6g} m (gap {gap[i]:.3g} m) in iteration {k}; contact is "
                "not modelled", pressure_drop_Pa, k, residuals, float(wall.x_m[i]))
        sol = _fluid(fluid, _channel(wall, gap), pressure_drop_Pa, outlet_pressure_Pa, k,
                     residuals)
        d_new = _wall_response(wall, sol)
        r = d_new - d
        res = float(np.linalg.norm(r) / max(np.linalg.norm(d_new),
                                            settings.absolute_displacement_m * np.sqrt(r.size)))
        phi = sol.flow_rate_m3_s
        residuals.append(res)
        if res < settings.tolerance_displacement:
            # the wall has stopped moving: check the flow rate on the updated wall
            gap_new = h_rest - d_new
            if np.any(gap_new <= 0):
                i = int(np.argmin(gap_new))
                raise ClosureError(
                    f"closure at Δp = {pressure_drop_Pa:.6g} Pa at x = {wall.x_m[i]:.6g} m",
                    pressure_drop_Pa, k, residuals, float(wall.x_m[i]))
            final = _fluid(fluid, _channel(wall, gap_new), pressure_drop_Pa,
                           outlet_pressure_Pa, k, residuals)
            res_phi = _relative_change(final.flow_rate_m3_s, phi)
            phi_residuals.append(res_phi)
            if res_phi < settings.tolerance_flow_rate:
                return CoupledSolution(
                    pressure_drop_Pa=float(pressure_drop_Pa), x_m=wall.x_m, h_rest_m=h_rest,
                    gap_m=gap_new, displacement_m=d_new, fluid=final, rigid=rigid,
                    iterations=k, residuals=residuals, flow_rate_residuals=phi_residuals,
                    strategy=relax.name)
        else:
            phi_residuals.append(_relative_change(phi, phi_prev))
        phi_prev = phi
        d = relax.update(d, r, partial(_jacobian_at, wall, fluid, gap, pressure_drop_Pa,
                                       outlet_pressure_Pa))
    raise ConvergenceError(
        f"coupling did not converge at Δp = {pressure_drop_Pa:.6g} Pa in "
        f"{settings.max_iterations} iterations: relative displacement change {residuals[-1]:.3g} "
        f"(tolerance {settings.tolerance_displacement:.3g}), flow-rate change "
        f"{phi_residuals[-1]:.3g} (tolerance {settings.tolerance_flow_rate:.3g})",
        pressure_drop_Pa, settings.max_iterations, residuals)
