"""The quasi-static coupling loop: fluid → wall pressure → structure → new state → …

The wall has a state ``z`` (:class:`~airwayfsi.coupling.walls.Wall`: the gap reduction ``d`` of
a first-order wall, the wetted nodes' displacement of an exact-geometry wall). Each
iteration::

    channel = wall.channel(z_k)           # the gap the fluid sees
    p, φ = fluid(channel, Δp)             # wall pressure and flow rate
    z̃ = wall.response(p, z_k)             # the wall's state under that load
    r_k = z̃ − z_k                         # fixed-point residual
    z_{k+1} = relaxation(z_k, r_k)        # Aitken, IQN-ILS, Newton, …

until ``‖r_k‖ / ‖z̃‖ < tol_displacement`` and the flow rate on the updated wall ``z̃`` differs
from that of the iterate ``z_k`` by less than ``tol_flow_rate`` (relative). The returned state
is ``z = z̃`` with the fluid solved on it, so the reported constriction height, pressure and
flow rate belong to one consistent wall shape. The recorded flow-rate residuals are the
change between successive iterates while the wall still moves, and that final check after.

**Safe steps.** No iterate may cross the opposite wall: a proposed iterate (a strategy's step,
or the starting state a sweep extrapolates) whose smallest gap is below ``gap_keep_fraction``
(0.5) of the current iterate's is pulled back along its step, ``z_k + α (z_{k+1} − z_k)`` with
α halved until it is not (the fraction-to-the-boundary rule of interior-point methods); the
strategy is told the step it really took. An overshooting iterate is therefore never mistaken
for closure. Closure is reported (:class:`ClosureError`) only when the iterations keep driving
the gap down, to below ``closure_gap_fraction`` of the rest constriction height: there is no
open steady state for them to reach, and contact is off (with ``contact`` a closed channel
is a state: :mod:`airwayfsi.coupling.contact`).

A solve that does not converge raises :class:`ConvergenceError` with the residual history.
Neither error returns a state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial

import numpy as np

from .._types import FloatArray
from ..errors import (
    ClosureError,
    ContactError,
    ConvergenceError,
    FluidModelError,
    SolidModelError,
    SolidSolveError,
)
from ..fluid.base import Channel, FluidModel, FluidSolution
from .contact import (
    WallContact,
    closed_channel_flow,
    contact_response,
    is_closed,
    project_open,
    supports_contact,
)
from .relaxation import AitkenRelaxation, Relaxation
from .walls import Wall


def _jacobian_at(wall: Wall, fluid: FluidModel, state: FloatArray, pressure_drop_Pa: float,
                 outlet_pressure_Pa: float) -> FloatArray:
    jac = wall.response_jacobian(fluid, state, pressure_drop_Pa, outlet_pressure_Pa)
    if jac is None:
        raise ValueError("the Newton strategy needs the wall's Jacobian (a first-order wall: "
                         "coupling.operator = 'compliance' or 'auto')")
    return np.asarray(jac) - np.eye(state.size)


@dataclass(frozen=True)
class CouplingSettings:
    """Convergence control of the coupled solve.

    Attributes
    ----------
    tolerance_displacement : float
        Bound on the relative change of the wall displacement ``‖r‖ / ‖d‖`` (dimensionless).
    tolerance_flow_rate : float
        Bound on the relative change of the flow rate between iterations; never below the
        wall's own accuracy (:func:`flow_rate_tolerance`).
    max_iterations : int
        Iterations allowed before :class:`ConvergenceError`.
    absolute_displacement_m : float
        Floor (m) under ``‖d‖`` in the relative residual, for loads that barely move the wall.
    gap_keep_fraction : float
        A step may narrow the smallest gap to no less than this fraction of the current one
        (0 < · < 1; dimensionless).
    closure_gap_fraction : float
        Closure is reported when a (safe) iterate's smallest gap falls below this fraction of
        the rest constriction height (0 < · < gap_keep_fraction).
    max_step_halvings : int
        Halvings of a step allowed to keep the gap open (the step is then ``2^-n`` of the
        proposal; beyond, closure is reported).
    contact : bool
        Contact with the opposite wall (:mod:`airwayfsi.coupling.contact`): a gap that closes
        is a converged closed state (no flow) instead of :class:`ClosureError`; iterates are
        projected onto ``h ≥ 0`` instead of shortened.
    """

    tolerance_displacement: float = 1e-9
    tolerance_flow_rate: float = 1e-12
    max_iterations: int = 200
    absolute_displacement_m: float = 1e-18
    gap_keep_fraction: float = 0.5
    closure_gap_fraction: float = 1e-3
    max_step_halvings: int = 40
    contact: bool = False

    def __post_init__(self) -> None:
        if not 0 < self.tolerance_displacement < 1:
            raise ValueError("tolerance_displacement must be in (0, 1)")
        if not 0 < self.tolerance_flow_rate < 1:
            raise ValueError("tolerance_flow_rate must be in (0, 1)")
        if self.max_iterations < 1:
            raise ValueError("max_iterations must be >= 1")
        if not 0 < self.gap_keep_fraction < 1:
            raise ValueError("gap_keep_fraction must be in (0, 1)")
        if not 0 < self.closure_gap_fraction < self.gap_keep_fraction:
            raise ValueError("closure_gap_fraction must be in (0, gap_keep_fraction)")
        if self.max_step_halvings < 1:
            raise ValueError("max_step_halvings must be >= 1")


@dataclass(frozen=True)
class CoupledSolution:
    """A converged quasi-static steady state.

    Attributes
    ----------
    pressure_drop_Pa : float
        Imposed ``p0 − ps`` (Pa).
    x_m : (n,) array
        The fluid's stations (m) of the steady state (fixed for a first-order wall; the
        deformed wetted surface for an exact-geometry wall).
    h_rest_m : (n,) array
        The gap at rest (m) at the material points of those stations.
    gap_m : (n,) array
        Deformed gap ``h`` (m).
    displacement_m : (n,) array
        Gap reduction ``h_rest − h`` (m).
    fluid : FluidSolution
        Fluid solution on the deformed gap.
    rigid : FluidSolution
        Fluid solution on the gap at rest (the rigid-wall reference).
    state_m : (m,) array
        The wall's state (m): ``displacement_m`` for a first-order wall, the wetted nodes'
        displacement for an exact-geometry wall.
    constriction_x_m, constriction_height_m : float
        Where the deformed gap is narrowest and its height (m): the minimum of the continuous
        deformed surface for an exact-geometry wall, of the stations otherwise.
    constriction_height_rest_m : float
        The same at rest (m).
    iterations : int
        Coupling iterations used.
    residuals : list of float
        Relative displacement residual at each iteration.
    strategy : str
        Relaxation strategy used.
    contact : WallContact or None
        The contact of the final state (with ``settings.contact``; None otherwise).
    """

    pressure_drop_Pa: float
    x_m: FloatArray
    h_rest_m: FloatArray
    gap_m: FloatArray
    displacement_m: FloatArray
    fluid: FluidSolution
    rigid: FluidSolution
    state_m: FloatArray
    constriction_x_m: float
    constriction_height_m: float
    constriction_height_rest_m: float
    iterations: int
    residuals: list[float] = field(default_factory=list)
    flow_rate_residuals: list[float] = field(default_factory=list)
    strategy: str = "aitken"
    converged: bool = True
    contact: WallContact | None = None

    @property
    def closed(self) -> bool:
        """Whether the wall touches the opposite wall (only with contact)."""
        return self.contact is not None and self.contact.closed


def _open_channel(wall: Wall, state: FloatArray, pressure_drop_Pa: float, k: int,
                  residuals: list[float]) -> Channel:
    """``wall.channel(state)``, or :class:`ClosureError` where its gap is ≤ 0 (a safe
    iteration never produces one; a wall whose response alone closes the gap does)."""
    ch = wall.channel(state)
    if np.any(ch.h_m <= 0):
        i = int(np.argmin(ch.h_m))
        raise ClosureError(
            f"closure at Δp = {pressure_drop_Pa:.6g} Pa: the wall reached the opposite wall "
            f"at x = {ch.x_m[i]:.6g} m (gap {ch.h_m[i]:.3g} m) in iteration {k}; contact is "
            "off (coupling.contact)", pressure_drop_Pa, k, residuals, float(ch.x_m[i]))
    return ch


def _smallest_gap(wall: Wall, state: FloatArray) -> tuple[float, float]:
    """``(min h, x at the minimum)`` (m) of the channel the state gives."""
    ch = wall.channel(state)
    i = int(np.argmin(ch.h_m))
    return float(ch.h_m[i]), float(ch.x_m[i])


def safe_step(wall: Wall, current: FloatArray, proposed: FloatArray, keep: float,
              max_halvings: int) -> tuple[FloatArray, float]:
    """Pull ``proposed`` back along its step until its smallest gap is at least ``keep`` × the
    current one: ``current + α (proposed − current)`` with ``α = 2^-n`` the largest that does.

    Returns ``(state, α)``; ``α = 0`` (the state ``current``) when ``max_halvings`` halvings do
    not suffice, which the caller reports.
    """
    floor = keep * _smallest_gap(wall, current)[0]
    step = proposed - current
    alpha = 1.0
    for _ in range(max_halvings + 1):
        trial = current + alpha * step
        if _smallest_gap(wall, trial)[0] >= floor:
            return trial, alpha
        alpha *= 0.5
    return current.copy(), 0.0


def response_rtol(wall: Wall) -> float:
    """The relative accuracy of the wall's response (-): its ``response_rtol`` (the
    large-deformation wall's Newton increment tolerance), 0 for a wall without one (solved by
    a direct factorisation)."""
    return float(getattr(wall, "response_rtol", 0.0))


def flow_rate_tolerance(wall: Wall, settings: CouplingSettings) -> float:
    """The bound on the relative flow-rate change of a converged state (-):
    ``max(settings.tolerance_flow_rate, wall.response_rtol)``.

    A wall whose response is an iterative solve (the large-deformation solid, Newton to a
    relative increment ``response_rtol``, 1e-9 by default) moves by that much between two
    responses to the same load, and the flow rate with it (measured near the velum's
    closure: 1e-10 to 3e-9 relative, iteration after iteration, once the displacement change
    is below its 1e-9). A flow rate consistent to 1e-12 is then met only when the solid
    happens to return its warm start unchanged, or not within the iteration limit
    (``tests/test_hyperelastic_wall.py``: the neo-Hookean velum at ps = −300 Pa in at most 20
    iterations with this bound, measured 15; 54 without it). Walls solved by a direct
    factorisation (``response_rtol`` absent: 0) keep ``settings.tolerance_flow_rate``."""
    return max(settings.tolerance_flow_rate, response_rtol(wall))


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


def _response(wall: Wall, fluid: FluidSolution, state: FloatArray, pressure_drop_Pa: float,
              k: int, residuals: list[float]) -> FloatArray:
    """``wall.response`` with a nonlinear solid's failures turned into
    :class:`SolidModelError`."""
    try:
        return np.asarray(wall.response(fluid, state))
    except SolidSolveError as err:
        raise _solid_failure(err, pressure_drop_Pa, k, residuals, "") from err


def _solid_failure(err: SolidSolveError, pressure_drop_Pa: float, k: int,
                   residuals: list[float], how: str) -> SolidModelError:
    """The :class:`SolidModelError` of a solid that failed in coupling iteration ``k``."""
    return SolidModelError(
        f"the solid failed at Δp = {pressure_drop_Pa:.6g} Pa in coupling iteration {k}{how}: "
        f"{type(err).__name__}: {err}", pressure_drop_Pa, k, residuals)


def _relative_change(new: float, old: float | None) -> float:
    """``|new − old| / |new|`` (1 without a previous value, 0 when both vanish)."""
    if old is None:
        return 1.0
    if new == 0.0:
        return 0.0 if old == 0.0 else 1.0
    return abs(new - old) / abs(new)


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
    initial_displacement_m : array, optional
        Starting state of the wall (m), e.g. a previous sweep point's ``state_m``; default zero
        (the shape at rest).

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
    zero = np.zeros(wall.state_size)
    rest = wall.channel(zero)
    rigid = _fluid(fluid, rest, pressure_drop_Pa, outlet_pressure_Pa, 0, [])
    x_rest, h_rest_c = wall.constriction(zero)
    z = zero.copy()
    if initial_displacement_m is not None:
        z = np.array(initial_displacement_m, dtype=float, copy=True)
        if _smallest_gap(wall, z)[0] < settings.closure_gap_fraction * h_rest_c:
            # a starting guess that (nearly) closes the gap is a step from rest like any other
            z, _ = safe_step(wall, zero, z, settings.gap_keep_fraction,
                             settings.max_step_halvings)
    residuals: list[float] = []
    phi_residuals: list[float] = []
    phi_prev: float | None = None
    contact = settings.contact
    if contact:
        why = supports_contact(wall)
        if why is not None:
            raise ValueError(f"coupling.contact: {why}")
        z = project_open(wall, z)

    def flow(state: FloatArray, k: int) -> tuple[Channel, FluidSolution]:
        if not contact:
            ch = _open_channel(wall, state, pressure_drop_Pa, k, residuals)
            return ch, _fluid(fluid, ch, pressure_drop_Pa, outlet_pressure_Pa, k, residuals)
        ch = wall.channel(state)
        floor = settings.closure_gap_fraction * h_rest_c
        if is_closed(ch, floor):
            return ch, closed_channel_flow(ch, pressure_drop_Pa, outlet_pressure_Pa,
                                           fluid.name, floor)
        return ch, _fluid(fluid, ch, pressure_drop_Pa, outlet_pressure_Pa, k, residuals)

    touching: WallContact | None = None
    phi_tol = flow_rate_tolerance(wall, settings)
    for k in range(1, settings.max_iterations + 1):
        ch, sol = flow(z, k)
        if contact:
            try:
                z_new, touching = contact_response(wall, sol, z)
            except SolidSolveError as err:
                if isinstance(err, ContactError):  # the contact problem's own failure
                    raise
                raise _solid_failure(err, pressure_drop_Pa, k, residuals,
                                     " (with contact)") from err
        else:
            z_new = _response(wall, sol, z, pressure_drop_Pa, k, residuals)
        r = z_new - z
        res = float(np.linalg.norm(r) / max(np.linalg.norm(z_new),
                                            settings.absolute_displacement_m * np.sqrt(r.size)))
        phi = sol.flow_rate_m3_s
        residuals.append(res)
        if res < settings.tolerance_displacement:
            # the wall has stopped moving: check the flow rate on the updated wall
            ch_new, final = flow(z_new, k)
            res_phi = _relative_change(final.flow_rate_m3_s, phi)
            phi_residuals.append(res_phi)
            if res_phi < phi_tol:
                x_c, h_c = wall.constriction(z_new)
                return CoupledSolution(
                    pressure_drop_Pa=float(pressure_drop_Pa), x_m=ch_new.x_m,
                    h_rest_m=np.asarray(wall.rest_gap(z_new)), gap_m=ch_new.h_m,
                    displacement_m=np.asarray(wall.gap_reduction(z_new)), fluid=final,
                    rigid=rigid, state_m=z_new, constriction_x_m=x_c, constriction_height_m=h_c,
                    constriction_height_rest_m=h_rest_c, iterations=k, residuals=residuals,
                    flow_rate_residuals=phi_residuals, strategy=relax.name, contact=touching)
        else:
            phi_residuals.append(_relative_change(phi, phi_prev))
        phi_prev = phi
        proposed = relax.update(z, r, partial(_jacobian_at, wall, fluid, z, pressure_drop_Pa,
                                              outlet_pressure_Pa))
        if contact:
            z = project_open(wall, proposed)
            continue
        z_next, alpha = safe_step(wall, z, proposed, settings.gap_keep_fraction,
                                  settings.max_step_halvings)
        if alpha < 1.0:
            relax.step_taken(alpha)
        h_min, x_min = _smallest_gap(wall, z_next)
        if alpha == 0.0 or h_min < settings.closure_gap_fraction * h_rest_c:
            raise ClosureError(
                f"closure at Δp = {pressure_drop_Pa:.6g} Pa: the iterations drive the gap to "
                f"zero at x = {x_min:.6g} m (smallest gap {h_min:.3g} m, below "
                f"{settings.closure_gap_fraction:g} of the rest constriction height "
                f"{h_rest_c:.3g} m, after {k} iterations with steps limited to keep "
                f"{settings.gap_keep_fraction:g} of the gap): no open steady state; contact is "
                "off (coupling.contact)", pressure_drop_Pa, k, residuals, x_min)
        z = z_next
    h_min, x_min = _smallest_gap(wall, z)
    raise ConvergenceError(
        f"coupling did not converge at Δp = {pressure_drop_Pa:.6g} Pa in "
        f"{settings.max_iterations} iterations: relative displacement change {residuals[-1]:.3g} "
        f"(tolerance {settings.tolerance_displacement:.3g}), flow-rate change "
        f"{phi_residuals[-1]:.3g} (tolerance {phi_tol:.3g}); smallest gap "
        f"{h_min:.3g} m ({100 * h_min / h_rest_c:.3g} % of the rest constriction height) at "
        f"x = {x_min:.6g} m", pressure_drop_Pa, settings.max_iterations, residuals)
