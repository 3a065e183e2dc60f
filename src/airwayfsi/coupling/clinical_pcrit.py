r"""Closing pressures with flow: the clinical Pcrit and the Starling-resistor fit.

Clinically, Pcrit is the upstream (nasal) pressure ``P_us`` at which inspiratory flow ceases,
the downstream (hypopharyngeal) suction ``ps`` held: the nasal pressure is lowered breath by
breath until the airway closes. In the model a steady state at ``P_us`` is the coupled state at
``p0 = P_us``, ``Δp = P_us − ps`` (:func:`~airwayfsi.coupling.solve_coupled`), and

.. math::  P_\mathrm{crit} = \inf\{P_{us} > p_s : \text{the steady state at } P_{us}
           \text{ is open}\},

the end of the open branch as ``P_us`` falls. :func:`closing_upstream_pressure` finds such an
end along ``P_us`` in either direction:

1. march from an open state towards the target in equal steps, each state started from the
   last, until a state is not open (closed: the iterations drive the gap to zero, or it is a
   converged state in contact; or no steady state);
2. bisect between the last open and the first non-open pressure to ``xtol_Pa``;
3. when the last open state's gap is small (below ``continuous_fraction`` of the gap at rest)
   the gap closes continuously and is nearly affine in ``P_us`` there: the secant through the
   last open state and one a little further back extrapolates it to zero (the open states end
   a little before, where the iterations' closure floor ``closure_gap_fraction`` of the rest
   gap is reached; the extrapolation is accepted within one march step); otherwise (a
   snap-through) the bisection's end is kept and ``gap_before_m`` says how open the last state
   was.

:func:`clinical_pcrit` does it towards ``ps`` from ``start_Pa`` (raised in steps up to
``highest_Pa`` when the airway is closed there, as continuous positive airway pressure is
titrated), then samples the open branch above Pcrit for the **Starling fit**

.. math::  \varphi_\max(P_{us}) = (P_{us} - P_\mathrm{crit}^{S}) / R_{us}

over its *flow-limited* points: those whose flow no longer follows the downstream pressure,
the normalised downstream slope

.. math::  s = \frac{\partial\varphi/\partial p_s|_{P_{us}}}{\partial\varphi_\mathrm{rigid}
           /\partial p_s|_{P_{us}}} < s_\mathrm{lim}

(by a one-sided difference in ``ps``; 1 in a rigid airway, 0 when the flow is fully limited;
``s_lim = 0.5`` is the flow-limitation onset of the pressure sweeps). Both Pcrit values are
reported; they agree when the flow-limited branch is straight down to closure.

With contact (``coupling.contact``) a closed airway is a steady state, and
:func:`reopening_upstream_pressure` follows the closed branch from below Pcrit as ``P_us``
rises again to where it ends (its contact force, extrapolated to zero when it releases
continuously). Reopening above the closing pressure is hysteresis (open and closed states
both exist between them); below it, neither exists between the two ends, where the
quasi-static iterations alternate between open and closed.

A local (Winkler) wall under Bernoulli flow with separation at ``A = c·Ac`` (``c ≥ 1``) has no
clinical Pcrit above ``ps``: its throat pressure ``p_c = p_s − ½ρ u_s²(c² − 1)`` never exceeds
``ps`` and rises towards it as the flow falls, so lowering ``P_us`` opens its throat. The
airway closes on lowering ``P_us`` only where the upstream pressure holds the tissue open
through its stiffness — the finite-element walls (the velum is pushed forward by the upstream
pressure on its airway face).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from .._types import FloatArray
from ..errors import ClosureError, ContactError, ConvergenceError, PcritError, SolveError
from ..fluid.base import FluidModel
from .iteration import (
    CoupledSolution,
    CouplingSettings,
    response_rtol,
    safe_step,
    solve_coupled,
)
from .relaxation import NewtonStrategy, Relaxation
from .walls import Wall


@dataclass(frozen=True)
class UpstreamPoint:
    """One steady state along the upstream pressure (``ps`` held).

    Attributes
    ----------
    upstream_pressure_Pa : float
        ``P_us = p0`` (Pa, gauge).
    status : str
        ``"open"``, ``"closed"`` (no flow) or ``"no steady state"`` (the coupling did not
        converge: the message is in ``note``).
    flow_rate_m3_s : float
        φ (m³/s); 0 when closed, NaN without a steady state.
    constriction_height_m : float
        Smallest gap (m); NaN unless open.
    downstream_slope : float
        The normalised downstream slope ``s`` (-); NaN where not computed.
    note : str
        Why a state is not open.
    """

    upstream_pressure_Pa: float
    status: str
    flow_rate_m3_s: float
    constriction_height_m: float
    downstream_slope: float = float("nan")
    note: str = ""


@dataclass(frozen=True)
class ClosureBoundary:
    """Where the open states end along ``P_us`` (``ps`` held).

    Attributes
    ----------
    pressure_Pa : float
        ``P_us`` (Pa) at the end of the open branch.
    closure_x_m : float
        Where the last open state is narrowest (m, streamwise).
    gap_before_m : float
        The smallest gap of the last open state (m): small when the gap closes continuously,
        finite at a snap-through.
    continuous : bool
        Whether the end was extrapolated from open states closing continuously.
    beyond : str
        What lies past the end: ``"closed"`` or ``"no steady state"``.
    bracket_Pa : tuple of float
        The last open and the first non-open pressure of the bisection (Pa).
    points : tuple of UpstreamPoint
        The march's states, in the order computed.
    evaluations : int
        Coupled solves used.
    """

    pressure_Pa: float
    closure_x_m: float
    gap_before_m: float
    continuous: bool
    beyond: str
    bracket_Pa: tuple[float, float]
    points: tuple[UpstreamPoint, ...]
    evaluations: int


@dataclass(frozen=True)
class ReopeningBoundary:
    """Where the closed states (in contact) end as ``P_us`` rises, ``ps`` held: the reopening
    pressure of an airway closed at lower upstream pressure (needs ``coupling.contact``).

    Attributes
    ----------
    pressure_Pa : float
        ``P_us`` (Pa) at the end of the closed branch.
    continuous : bool
        Whether it was extrapolated from closed states whose contact force falls continuously
        to zero.
    beyond : str
        What lies past it: ``"open"`` or ``"no steady state"``.
    contact_force_before_N_m : float
        Contact force per unit span of the last closed state (N/m): the contact pressure
        integrated along the stations; small when the contact releases continuously.
    bracket_Pa : tuple of float
        The last closed and the first non-closed pressure of the bisection (Pa).
    points : tuple of UpstreamPoint
        The march's states.
    evaluations : int
        Coupled solves used.
    """

    pressure_Pa: float
    continuous: bool
    beyond: str
    contact_force_before_N_m: float
    bracket_Pa: tuple[float, float]
    points: tuple[UpstreamPoint, ...]
    evaluations: int


@dataclass(frozen=True)
class StarlingFit:
    """``φ = (P_us − Pcrit)/R_us`` fitted over the flow-limited points (least squares).

    Attributes
    ----------
    pcrit_Pa : float
        The fit's zero-flow intercept (Pa).
    resistance_Pa_s_m3 : float
        ``R_us`` (Pa·s/m³), the inverse slope.
    r_squared : float
        Coefficient of determination of the fit (-).
    upstream_pressures_Pa : (k,) array
        The points used (Pa).
    """

    pcrit_Pa: float
    resistance_Pa_s_m3: float
    r_squared: float
    upstream_pressures_Pa: FloatArray


@dataclass(frozen=True)
class ClinicalPcrit:
    """The clinical Pcrit of an airway (module docstring).

    Attributes
    ----------
    pressure_Pa : float
        Pcrit by continuation in ``P_us``: where the open branch ends (Pa, gauge).
    downstream_pressure_Pa : float
        The held ``ps`` (Pa, gauge).
    boundary : ClosureBoundary
        The end of the open branch.
    branch : tuple of UpstreamPoint
        The open branch sampled above Pcrit, from high to low ``P_us``, with its downstream
        slopes.
    starling : StarlingFit or None
        The fit over the flow-limited points of ``branch``; None with ``starling_note`` saying
        why (fewer than three flow-limited points).
    starling_note : str
        How the fit was made or why not.
    evaluations : int
        Coupled solves used in all.
    reopening : ReopeningBoundary or None
        With contact: where the closed branch below Pcrit ends as ``P_us`` rises again; the
        hysteresis is ``reopening.pressure_Pa − pressure_Pa``. None without contact.
    reopening_note : str
        Why there is no reopening pressure, when there is none.
    """

    pressure_Pa: float
    downstream_pressure_Pa: float
    boundary: ClosureBoundary
    branch: tuple[UpstreamPoint, ...]
    starling: StarlingFit | None
    starling_note: str
    evaluations: int
    reopening: ReopeningBoundary | None = None
    reopening_note: str = ""

    @property
    def hysteresis_Pa(self) -> float | None:
        """Reopening minus closing pressure (Pa), when a reopening pressure was found:
        positive, closed and open steady states both exist between them (hysteresis);
        negative, neither does (the iterations alternate between open and closed: no steady
        state in that interval)."""
        return None if self.reopening is None else self.reopening.pressure_Pa - self.pressure_Pa


Solver = Callable[[float, float, FloatArray | None], CoupledSolution]


#: Iterations of the Newton retry of a state whose configured strategy ran out of iterations
#: (Newton started from a neighbouring state of the search converges in 3–6).
NEWTON_RETRY_ITERATIONS = 12


def newton_retry_available(wall: Wall, settings: CouplingSettings) -> bool:
    """Whether a state whose strategy ran out of iterations is retried with Newton: the wall
    has its Jacobian (a linear solid with its compliance operator) and contact is off (the
    Newton Jacobian does not include the contact)."""
    return (not settings.contact and bool(getattr(wall, "supports_compliance", False))
            and getattr(wall, "compliance", None) is not None)


def _solver(wall: Wall, fluid: FluidModel, settings: CouplingSettings,
            relaxation: Callable[[], Relaxation], newton_retry: bool = True) -> Solver:
    """A steady state at ``(P_us, ps)`` from ``start``. A state on which the configured strategy
    runs out of iterations (:class:`~airwayfsi.errors.ConvergenceError`) is retried with
    Newton from the same start, where the wall has its Jacobian
    (:func:`newton_retry_available`): near the end of a branch a fixed-point iteration's
    contraction tends to 1 and its iteration count grows without bound, so that where it stops
    converging is a property of the strategy and its iteration budget, not of the airway (on
    the in-vitro tube at E = 5 kPa, Aitken's 200 iterations ended the open branch 69 Pa, 4 %,
    before Newton's and the continuation's end; ``tests/test_clinical_pcrit.py``). Only a state
    that Newton does not reach either counts as having no steady state.

    Once a state has needed the retry, the states after it (the search moves on towards the
    end, where the contraction is worse) are tried with Newton first and with the configured
    strategy only when Newton fails: a state that neither reaches has no steady state, as
    before, without the configured strategy's whole iteration budget spent first on every
    state that Newton reaches (on the in-vitro closing search at E = 5 kPa, 20 of its 36
    states needed the retry, and their 4000 Aitken iterations were 70 % of its time)."""
    retry = newton_retry and newton_retry_available(wall, settings)
    newton = replace(settings, max_iterations=NEWTON_RETRY_ITERATIONS)
    newton_first = False

    def by_newton(dp: float, downstream_Pa: float, start: FloatArray | None
                  ) -> CoupledSolution:
        return solve_coupled(wall, fluid, dp, downstream_Pa, newton,
                             NewtonStrategy(broyden=fluid.jacobian_kind == "approximate"),
                             start)

    def solve(upstream_Pa: float, downstream_Pa: float,
              start: FloatArray | None) -> CoupledSolution:
        nonlocal newton_first
        dp = upstream_Pa - downstream_Pa
        if newton_first:
            try:
                return by_newton(dp, downstream_Pa, start)
            except (ConvergenceError, ClosureError):
                pass
        strategy = relaxation()
        try:
            return solve_coupled(wall, fluid, dp, downstream_Pa, settings, strategy, start)
        except ConvergenceError as err:
            if not retry or newton_first or isinstance(strategy, NewtonStrategy):
                raise
            try:
                sol = by_newton(dp, downstream_Pa, start)
            except (ConvergenceError, ClosureError):
                raise err from None
            newton_first = True
            return sol
    return solve


def _attempt(solve: Solver, p: float, ps: float, start: FloatArray | None
             ) -> tuple[UpstreamPoint, CoupledSolution | None]:
    """The state at ``P_us = p``: a point, and the solution when open."""
    try:
        sol = solve(p, ps, start)
    except (ClosureError, ContactError) as err:
        return UpstreamPoint(p, "closed", 0.0, float("nan"), note=str(err)), None
    except (ConvergenceError, SolveError) as err:
        return UpstreamPoint(p, "no steady state", float("nan"), float("nan"),
                             note=str(err)), None
    if _shut(sol):
        return UpstreamPoint(p, "closed", 0.0, float("nan"), note="no flow (contact or a gap "
                             "below the closure floor)"), None
    return UpstreamPoint(p, "open", sol.fluid.flow_rate_m3_s, sol.constriction_height_m), sol


def _limited(wall: Wall, settings: CouplingSettings, current: FloatArray,
             proposed: FloatArray) -> FloatArray:
    """A predicted start: the step from ``current`` limited so that it keeps
    ``settings.gap_keep_fraction`` of the smallest gap (:func:`safe_step`)."""
    return safe_step(wall, current, proposed, settings.gap_keep_fraction,
                     settings.max_step_halvings)[0]


def _secant(wall: Wall, settings: CouplingSettings, p: float,
            last: tuple[float, FloatArray] | None, before: tuple[float, FloatArray] | None
            ) -> FloatArray | None:
    """The start of the state at ``P_us = p``: the secant through the last two states
    ``(P_us, state)`` of a branch (extrapolated by at most their own distance), or the last
    state alone, limited as by :func:`_limited`."""
    if last is None:
        return None
    p1, z1 = last
    if before is None or before[0] == p1:
        return z1
    p0, z0 = before
    # at most one step's change ahead: a step longer than the last (the approach's doubling
    # steps) is not extrapolated beyond it, where a saturating response would overshoot
    ratio = min((p - p1) / (p1 - p0), 1.0)
    return _limited(wall, settings, z1, z1 + (z1 - z0) * ratio)


def _nonlinear(wall: Wall) -> bool:
    """Whether the wall's response is an iterative nonlinear solve (:func:`response_rtol`
    above 0: the large-deformation solid), each of its states costing a second where a
    linear wall's costs milliseconds."""
    return response_rtol(wall) > 0


def _march_predictor(wall: Wall, settings: CouplingSettings) -> Predictor | None:
    """The start of a march's states (:func:`_branch_end`): the secant on a nonlinear wall,
    where it saves a third of the march's iterations; on a linear wall none (the last
    state): there it saves no measurable time, and at a fold, where whether a state
    converges depends on its start, it moved the velum's Pcrit on the exact wall by 1.7 Pa
    (benchmarks/RESULTS.md §7c, measured)."""
    if not _nonlinear(wall):
        return None
    return lambda p, last, before: _secant(wall, settings, p, last, before)


def _shut(sol: CoupledSolution) -> bool:
    """A converged state that carries no flow: in contact, or (with contact) a gap below the
    closure floor, whose channel is closed."""
    return sol.closed or sol.fluid.flow_rate_m3_s == 0.0


def _approach(solve: Solver, wall: Wall, settings: CouplingSettings, p: float, ps: float,
              steps: int = 8, from_rest: bool = True
              ) -> tuple[UpstreamPoint, CoupledSolution | None, int]:
    """The state at ``P_us = p`` from rest (with ``from_rest``); when that does not converge
    (e.g. a large-deformation wall started far from its state), or without ``from_rest``,
    reached by lowering the downstream pressure from ``p`` to ``ps``, each state started from
    the secant through the last two (:func:`_secant`), in steps that start at
    ``(p − ps)/steps``, double after each state that converges and halve after one that does
    not, down to a quarter of the first (the neo-Hookean velum, ps = −600 Pa: −75, −225, −525,
    −600 Pa, half the time of 8 equal steps; benchmarks/RESULTS.md §7c). Returns the point,
    the solution when open, and the coupled solves used."""
    count = 0
    if from_rest:
        point, sol = _attempt(solve, p, ps, None)
        if sol is not None or point.status != "no steady state":
            return point, sol, 1
        count = 1
    last: tuple[float, FloatArray] | None = None
    before: tuple[float, FloatArray] | None = None
    span = p - ps
    step = span / steps
    lowered = 0.0
    while lowered < span:
        trial = min(lowered + step, span)
        ps_k = ps if trial >= span else p - trial
        count += 1
        point, sol = _attempt(solve, p, ps_k, _secant(wall, settings, ps_k, last, before))
        if sol is None:
            step = 0.5 * (trial - lowered)
            if point.status != "no steady state" or step < 0.25 * span / steps:
                return point, None, count
            continue
        lowered = trial
        before, last = last, (ps_k, sol.state_m)
        step *= 2.0
    assert sol is not None
    return (UpstreamPoint(p, "open", sol.fluid.flow_rate_m3_s, sol.constriction_height_m,
                          note="reached by lowering the downstream pressure"), sol, count)


State = Callable[[float, FloatArray | None], tuple[UpstreamPoint, CoupledSolution | None]]
#: A start for ``P_us`` from the last state of a branch and the one before it (as ``_secant``).
Predictor = Callable[[float, tuple[float, FloatArray] | None, tuple[float, FloatArray] | None],
                     FloatArray | None]


@dataclass(frozen=True)
class _BranchEnd:
    """Where a branch of states ends along ``P_us`` (:func:`_branch_end`)."""

    pressure_Pa: float
    continuous: bool
    last_Pa: float
    last: CoupledSolution
    bad_Pa: float
    bad: UpstreamPoint
    points: tuple[UpstreamPoint, ...]
    evaluations: int


def _branch_end(state: State, ps: float, start_p: float, start: CoupledSolution,
                target_Pa: float, steps: int, xtol_Pa: float,
                measure: Callable[[CoupledSolution], float], small: float,
                predict: Predictor | None = None) -> _BranchEnd | CoupledSolution:
    """The end of the branch that ``state`` accepts (it returns the solution of a state on the
    branch, else None), from ``start`` at ``start_p`` towards ``target_Pa``: march in ``steps``
    equal steps, each state started from the last or, with ``predict``, from its prediction
    through the last two (:func:`_march_predictor`); bisect to ``xtol_Pa``; when ``measure``
    (the gap, the contact force) of the last state on the branch is below ``small``, the
    secant through it and a state a little further back extrapolates it to zero (accepted
    within one march step: the branch ends where the iterations' floor is reached, just short
    of the zero). When the branch reaches ``target_Pa``: its last state."""
    count = 0
    points: list[UpstreamPoint] = []
    last_p, last = start_p, start
    marched: tuple[float, FloatArray] | None = None  # the march's state before ``last``
    step = (target_Pa - start_p) / steps
    i = 0
    while True:
        bad_p: float | None = None
        bad: UpstreamPoint | None = None
        while i < steps:
            i += 1
            p = start_p + i * step
            count += 1
            z = last.state_m if predict is None else predict(p, (last_p, last.state_m),
                                                             marched)
            point, sol = state(p, z)
            points.append(point)
            if sol is None:
                bad_p, bad = p, point
                break
            marched = (last_p, last.state_m)
            last_p, last = p, sol
        if bad_p is None or bad is None:
            return last
        march_bad = bad_p
        while abs(bad_p - last_p) > xtol_Pa:
            mid = 0.5 * (bad_p + last_p)
            count += 1
            point, sol = state(mid, last.state_m)
            if sol is None:
                bad_p, bad = mid, point
            else:
                last_p, last = mid, sol
        if bad_p != march_bad:
            break
        # every state below the march's failure is on the branch: that failure was seen from a
        # state a whole step away; seen again from one within xtol_Pa, it may be on the branch
        # too (a start-dependent failure), and the march goes on from it
        count += 1
        point, sol = state(bad_p, last.state_m)
        if sol is None:
            bad = point
            break
        last_p, last = bad_p, sol
    p_end, continuous = last_p, False
    value = measure(last)
    if value < small:
        back = np.sign(bad_p - last_p) * max(10.0 * xtol_Pa, 1e-3 * abs(last_p - ps))
        count += 1
        _, prev = state(last_p - back, last.state_m)
        if prev is not None and measure(prev) > value:
            candidate = last_p + back * value / (measure(prev) - value)
            ahead = (candidate - last_p) * np.sign(bad_p - last_p)
            if -xtol_Pa <= ahead <= abs(step):
                p_end, continuous = float(candidate), True
    return _BranchEnd(float(p_end), continuous, float(last_p), last, float(bad_p), bad,
                      tuple(points), count)


def _boundary(solve: Solver, ps: float, open_p: float, open_sol: CoupledSolution,
              target_Pa: float, steps: int, xtol_Pa: float, continuous_fraction: float,
              what: str, predict: Predictor | None = None) -> ClosureBoundary:
    """Where the open states end going from ``open_p`` (open) towards ``target_Pa``; the gap
    is extrapolated to zero when it closes continuously (:func:`_branch_end`, its march
    started from ``predict``)."""
    h_rest = open_sol.constriction_height_rest_m
    end = _branch_end(lambda p, z: _attempt(solve, p, ps, z), ps, open_p, open_sol,
                      target_Pa, steps, xtol_Pa, lambda s: s.constriction_height_m,
                      continuous_fraction * h_rest, predict)
    if not isinstance(end, _BranchEnd):
        raise PcritError(
            f"{what}: the airway stays open from P_us = {open_p:.6g} Pa to "
            f"{target_Pa:.6g} Pa (ps = {ps:.6g} Pa held; smallest gap there "
            f"{end.constriction_height_m:.3g} m of {h_rest:.3g} m at rest): no closure in "
            "that range")
    last = end.last
    return ClosureBoundary(end.pressure_Pa, float(last.constriction_x_m),
                           float(last.constriction_height_m), end.continuous, end.bad.status,
                           (end.last_Pa, end.bad_Pa), end.points, end.evaluations)


def closing_upstream_pressure(
    wall: Wall, fluid: FluidModel, downstream_Pa: float, start_Pa: float, target_Pa: float,
    settings: CouplingSettings, relaxation: Callable[[], Relaxation], steps: int = 16,
    xtol_Pa: float = 1e-3, continuous_fraction: float = 0.01, newton_retry: bool = True,
) -> ClosureBoundary:
    """Where the open steady states end along ``P_us`` from ``start_Pa`` towards
    ``target_Pa``, ``ps = downstream_Pa`` held (module docstring). Towards higher ``P_us``
    it is the closing pressure of a hypopnea turning into apnea as the pressure drop grows.
    With ``newton_retry`` a state on which the strategy runs out of iterations is retried with
    Newton where the wall allows it (:func:`newton_retry_available`).

    Raises
    ------
    PcritError
        The state at ``start_Pa`` is not open, or the airway stays open up to ``target_Pa``
        (the message names the range).
    """
    _check(steps, xtol_Pa, continuous_fraction)
    solve = _solver(wall, fluid, settings, relaxation, newton_retry)
    point, sol = _attempt(solve, start_Pa, downstream_Pa, None)
    if sol is None:
        raise PcritError(f"closing pressure: the state at P_us = {start_Pa:.6g} Pa (ps = "
                         f"{downstream_Pa:.6g} Pa) is not open ({point.status}: {point.note})")
    b = _boundary(solve, downstream_Pa, start_Pa, sol, target_Pa, steps, xtol_Pa,
                  continuous_fraction, "closing pressure", _march_predictor(wall, settings))
    return ClosureBoundary(b.pressure_Pa, b.closure_x_m, b.gap_before_m, b.continuous,
                           b.beyond, b.bracket_Pa, (point, *b.points), b.evaluations + 1)


def _check(steps: int, xtol_Pa: float, continuous_fraction: float) -> None:
    if steps < 2:
        raise ValueError(f"pcrit.steps must be >= 2, got {steps!r}")
    if not xtol_Pa > 0:
        raise ValueError(f"pcrit.xtol_Pa must be > 0, got {xtol_Pa!r}")
    if not 0 < continuous_fraction < 1:
        raise ValueError(f"continuous_fraction must be in (0, 1), got {continuous_fraction!r}")


def _contact_force(sol: CoupledSolution) -> float:
    """Contact pressure integrated along the stations (N/m), trapezoidal."""
    if sol.contact is None:
        return 0.0
    x, lam = sol.contact.x_m, sol.contact.load
    return float(np.sum(0.5 * (lam[1:] + lam[:-1]) * np.diff(x)))


def reopening_upstream_pressure(
    wall: Wall, fluid: FluidModel, downstream_Pa: float, start_Pa: float, target_Pa: float,
    settings: CouplingSettings, relaxation: Callable[[], Relaxation], steps: int = 16,
    xtol_Pa: float = 1e-3, start_state: FloatArray | None = None,
) -> ReopeningBoundary:
    """Where the closed states end along ``P_us`` from ``start_Pa`` (closed) towards
    ``target_Pa``, ``ps = downstream_Pa`` held: march in equal steps, each state started from
    the last, until a state is not closed; bisect to ``xtol_Pa``; when the contact force of the
    last closed state has fallen below 1 % of the first one's, extrapolate it to zero by the
    secant through it and one a little further back (accepted within one step).

    Raises
    ------
    PcritError
        ``settings.contact`` is off, the state at ``start_Pa`` is not closed, or the airway
        stays closed up to ``target_Pa`` (the message names the range).
    """
    _check(steps, xtol_Pa, 0.01)
    if not settings.contact:
        raise PcritError("reopening pressure: closed states need coupling.contact = true")
    solve = _solver(wall, fluid, settings, relaxation)
    ps = float(downstream_Pa)

    def closed_state(p: float, z: FloatArray | None) -> tuple[UpstreamPoint,
                                                               CoupledSolution | None]:
        try:
            sol = solve(p, ps, z)
        except (ConvergenceError, SolveError) as err:
            return UpstreamPoint(p, "no steady state", float("nan"), float("nan"),
                                 note=str(err)), None
        if _shut(sol):
            return UpstreamPoint(p, "closed", 0.0, float("nan")), sol
        return UpstreamPoint(p, "open", sol.fluid.flow_rate_m3_s,
                             sol.constriction_height_m), None

    first, sol = closed_state(start_Pa, start_state)
    if sol is None:
        raise PcritError(f"reopening pressure: the state at P_us = {start_Pa:.6g} Pa (ps = "
                         f"{ps:.6g} Pa) is not closed ({first.status})")
    end = _branch_end(closed_state, ps, start_Pa, sol, target_Pa, steps, xtol_Pa,
                      _contact_force, 0.01 * _contact_force(sol))
    if not isinstance(end, _BranchEnd):
        raise PcritError(f"reopening pressure: the airway stays closed from P_us = "
                         f"{start_Pa:.6g} Pa to {target_Pa:.6g} Pa (ps = {ps:.6g} Pa held)")
    return ReopeningBoundary(end.pressure_Pa, end.continuous, end.bad.status,
                             _contact_force(end.last), (end.last_Pa, end.bad_Pa),
                             (first, *end.points), end.evaluations + 1)


def starling_fit(points: tuple[UpstreamPoint, ...] | list[UpstreamPoint],
                 limited_below: float = 0.5) -> tuple[StarlingFit | None, str]:
    """Fit ``φ = (P_us − Pcrit)/R_us`` to the open points whose downstream slope is below
    ``limited_below``; None (and why) with fewer than three such points or a flat fit."""
    used = [q for q in points if q.status == "open" and np.isfinite(q.downstream_slope)
            and q.downstream_slope < limited_below]
    if len(used) < 3:
        return None, (f"{len(used)} flow-limited point(s) (normalised downstream slope < "
                      f"{limited_below:g}) on the branch; the fit needs 3")
    p = np.array([q.upstream_pressure_Pa for q in used])
    phi = np.array([q.flow_rate_m3_s for q in used])
    slope, intercept = np.polyfit(p, phi, 1)
    if not slope > 0:
        return None, (f"the flow over the {len(used)} flow-limited points does not rise with "
                      f"P_us (slope {slope:.3g} m³/(s·Pa))")
    fitted = slope * p + intercept
    ss = float(np.sum((phi - np.mean(phi)) ** 2))
    r2 = 1.0 - float(np.sum((phi - fitted) ** 2)) / ss if ss > 0 else 1.0
    return (StarlingFit(float(-intercept / slope), float(1.0 / slope), r2, p),
            f"least squares over {len(used)} flow-limited points (normalised downstream slope "
            f"< {limited_below:g})")


def clinical_pcrit(
    wall: Wall, fluid: FluidModel, downstream_Pa: float, settings: CouplingSettings,
    relaxation: Callable[[], Relaxation], start_Pa: float = 0.0, highest_Pa: float = 2000.0,
    steps: int = 16, branch_points: int = 12, xtol_Pa: float = 1e-3,
    limited_below: float = 0.5, slope_step_Pa: float | None = None,
    newton_retry: bool = True,
) -> ClinicalPcrit:
    """The clinical Pcrit with ``ps = downstream_Pa`` held (module docstring).

    ``start_Pa`` is where the upstream pressure starts (atmospheric by default); if the airway
    is not open there, ``P_us`` is raised in ``steps`` equal steps up to ``highest_Pa`` until
    it is. ``branch_points`` states between that open pressure and Pcrit (excluded) carry the
    downstream slope (a one-sided difference in ``ps`` of ``slope_step_Pa``, default 1 % of
    ``P_us − ps``) for the Starling fit. ``newton_retry`` as for
    :func:`closing_upstream_pressure`.

    Raises
    ------
    PcritError
        No open state from ``start_Pa`` up to ``highest_Pa``, or the airway stays open down to
        ``P_us → ps`` (flow ceases only with the pressure drop: Pcrit ≤ ps), each naming the
        range; ``start_Pa`` not above ``ps``.
    """
    _check(steps, xtol_Pa, 0.01)
    ps = float(downstream_Pa)
    if not start_Pa > ps:
        raise PcritError(f"Pcrit: pcrit.upstream_start_Pa ({start_Pa:.6g} Pa) must be above the "
                         f"downstream pressure pcrit.downstream_pressure_Pa ({ps:.6g} Pa)")
    if not highest_Pa >= start_Pa:
        raise PcritError(f"Pcrit: pcrit.upstream_max_Pa ({highest_Pa:.6g} Pa) must not be below "
                         f"pcrit.upstream_start_Pa ({start_Pa:.6g} Pa)")
    if branch_points < 3:
        raise ValueError(f"pcrit.branch_points must be >= 3, got {branch_points!r}")
    solve = _solver(wall, fluid, settings, relaxation, newton_retry)
    # a wall whose response is a nonlinear solve is approached by steps in ps: from rest its
    # first iterate carries the rigid channel's wall pressure at the whole pressure drop,
    # which the neo-Hookean velum's load steps do not (ps = −600 Pa: they fail after 9 s)
    from_rest = not _nonlinear(wall)
    first, sol, count = _approach(solve, wall, settings, start_Pa, ps, from_rest=from_rest)
    tried = [first]
    p_open = start_Pa
    rise = (highest_Pa - start_Pa) / steps
    while sol is None and rise > 0 and p_open < highest_Pa:
        p_open = min(p_open + rise, highest_Pa)
        point, sol, used = _approach(solve, wall, settings, p_open, ps, from_rest=from_rest)
        count += used
        tried.append(point)
    if sol is None:
        raise PcritError(
            f"Pcrit: the airway is not open for upstream pressures from {start_Pa:.6g} Pa to "
            f"{highest_Pa:.6g} Pa (ps = {ps:.6g} Pa held; last: {tried[-1].status}); raise "
            "pcrit.upstream_max_Pa or the downstream pressure")
    # the lowest P_us marched to: a pressure drop of 0.1 % of the open one (P_us → ps)
    target = ps + 1e-3 * (p_open - ps)
    b = _boundary(solve, ps, p_open, sol, target, steps, xtol_Pa, 0.01, "Pcrit",
                  _march_predictor(wall, settings))
    count += b.evaluations
    # the branch above Pcrit, with the downstream slopes
    pressures = np.linspace(p_open, b.pressure_Pa, branch_points + 1)[:-1]
    branch: list[UpstreamPoint] = []
    # each state started from the secant through the last two on the branch, each slope solve
    # from its state plus the last slope solve's change per pascal (both steps limited to keep
    # coupling.gap_keep_fraction of the gap); the first branch point is the open state found
    # (benchmarks/RESULTS.md §7c: what this saves on the neo-Hookean velum)
    last: tuple[float, FloatArray] | None = None
    before: tuple[float, FloatArray] | None = None
    per_Pa: FloatArray | None = None
    for p in pressures:
        if p == p_open:
            s: CoupledSolution | None = sol
        else:
            count += 1
            point, s = _attempt(solve, float(p), ps, _secant(wall, settings, p, last, before))
        if s is None:
            branch.append(point)
            before = None
            continue
        before, last = last, (float(p), s.state_m)
        z = s.state_m
        dps = slope_step_Pa if slope_step_Pa is not None else 0.01 * (p - ps)
        count += 1
        start = z if per_Pa is None else _limited(wall, settings, z, z + per_Pa * dps)
        _, s_low = _attempt(solve, float(p), ps - dps, start)
        slope = float("nan")
        if s_low is not None:
            per_Pa = (s_low.state_m - z) / dps
            # the rigid flow at (P_us, ps − dps): the coupled solve's own rigid solution
            d_rigid = s_low.rigid.flow_rate_m3_s - s.rigid.flow_rate_m3_s
            if d_rigid != 0:
                slope = (s_low.fluid.flow_rate_m3_s - s.fluid.flow_rate_m3_s) / d_rigid
        branch.append(UpstreamPoint(float(p), "open", s.fluid.flow_rate_m3_s,
                                    s.constriction_height_m, slope))
    fit, note = starling_fit(branch, limited_below)
    reopening: ReopeningBoundary | None = None
    why = "contact is off (coupling.contact): no closed states to reopen"
    if settings.contact:
        # from a closed state below Pcrit (a tenth of its distance to ps), P_us rising
        low = b.pressure_Pa - 0.1 * (b.pressure_Pa - ps)
        try:
            reopening = reopening_upstream_pressure(wall, fluid, ps, low, p_open, settings,
                                                    relaxation, steps, xtol_Pa)
        except PcritError as err:
            why = str(err)
        else:
            count += reopening.evaluations
            why = ""
    return ClinicalPcrit(b.pressure_Pa, ps, ClosureBoundary(
        b.pressure_Pa, b.closure_x_m, b.gap_before_m, b.continuous, b.beyond, b.bracket_Pa,
        (*tried, *b.points), b.evaluations), tuple(branch), fit, note, count, reopening, why)
