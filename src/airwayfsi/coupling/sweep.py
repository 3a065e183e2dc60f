"""Pressure sweeps: the same case at a range of Δp, each point started from a predictor.

Points run in order of increasing Δp. The first starts from the rigid shape; the next ones from
a secant extrapolation of the last two converged states (``d`` grows roughly linearly with Δp),
pulled back along the extrapolation so that it keeps half of the last state's smallest gap (a
predictor never crosses the opposite wall). A point that does not converge is retried in
smaller steps (2, 4, then 8 intermediate Δp values from the last converged point); a point that
still fails, or closes the channel, is recorded with its reason and the sweep goes on from the
last converged state.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._types import FloatArray
from ..errors import ClosureError, CouplingError, SolveError
from ..fluid.base import Channel, FluidModel, FluidSolution, Jacobian, JacobianKind
from .iteration import CoupledSolution, CouplingSettings, safe_step, solve_coupled
from .relaxation import Relaxation
from .walls import Wall


@dataclass(frozen=True)
class SweepPoint:
    """One Δp of a sweep: a converged solution, or the reason it failed.

    Attributes
    ----------
    pressure_drop_Pa : float
        Δp (Pa).
    flow_rate_rigid_m3_s : float
        Flow rate with rigid walls (m³/s).
    outcome : str
        ``"converged"``, ``"not-converged"``, ``"fluid-failed"`` or ``"closure"``.
    solution : CoupledSolution or None
        The steady state when converged.
    message : str
        Why the point failed (empty when converged): the point's Δp, and the sub-step that
        failed when the point was retried in smaller steps.
    iterations : int
        Coupling iterations spent on the point, retries and intermediate steps included.
    """

    pressure_drop_Pa: float
    flow_rate_rigid_m3_s: float
    constriction_height_rest_m: float
    outcome: str
    solution: CoupledSolution | None
    message: str
    iterations: int

    @property
    def flow_rate_m3_s(self) -> float:
        """Deformable-wall flow rate (m³/s), NaN if the point failed."""
        return self.solution.fluid.flow_rate_m3_s if self.solution else float("nan")

    @property
    def converged(self) -> bool:
        """True when the point has a steady state."""
        return self.outcome == "converged"


@dataclass(frozen=True)
class SweepResult:
    """All points of a sweep, in order of Δp."""

    points: list[SweepPoint]

    def normalised_slope(self) -> FloatArray:
        """``s = (dφ/dΔp) / (dφ_rigid/dΔp)`` at each point (-): 1 for a rigid wall, below 0.5
        where flow limitation sets in, near 0 on a plateau, negative past a maximum.

        Central differences between the neighbouring converged points (one-sided at the ends),
        of both curves on the same Δp; NaN where a point or both neighbours failed.
        """
        dp = self.column("pressure_drop_Pa")
        q = self.column("flow_rate_m3_s")
        qr = self.column("flow_rate_rigid_m3_s")
        out = np.full(dp.size, np.nan)
        ok = np.flatnonzero(np.isfinite(q) & np.isfinite(qr))
        for k, i in enumerate(ok):
            lo = ok[k - 1] if k > 0 else i
            hi = ok[k + 1] if k + 1 < ok.size else i
            if hi == lo or qr[hi] == qr[lo]:
                continue
            out[i] = (q[hi] - q[lo]) / (qr[hi] - qr[lo])
        return out

    def flow_limitation(self) -> dict[str, Any]:
        """Flow limitation judged as in the clinic, from the flow–pressure curve.

        With the normalised slope ``s`` (:meth:`normalised_slope`, computed between consecutive
        points and interpolated linearly in Δp):

        * ``onset_Pa``: the first Δp where ``s`` falls below :data:`ONSET_SLOPE` (0.5): the
          flow rate grows at half the rate of the rigid channel's;
        * ``plateau_Pa``: the first Δp where ``s`` falls below :data:`PLATEAU_SLOPE` (0.1):
          the flow rate no longer grows with the effort;
        * ``max_flow_rate_m3_s`` and ``pressure_drop_at_max_flow_Pa``; ``interior`` is True when
          the maximum lies inside the range (the flow rate falls again beyond it);
        * ``verdict``: ``"flow-limited (hypopnea)"`` where the plateau or an interior maximum is
          reached, ``"flow limitation begins"`` where only the onset is, and
          ``"narrows, no flow limitation"`` otherwise; ``None`` onset/plateau when not reached.
        """
        return flow_limitation_of_curve(self.column("pressure_drop_Pa"),
                                        self.column("flow_rate_m3_s"),
                                        self.column("flow_rate_rigid_m3_s"))

    def column(self, name: str) -> FloatArray:
        """A curve column as an array (NaN where the point failed).

        Names: ``pressure_drop_Pa``, ``flow_rate_rigid_m3_s``, ``flow_rate_m3_s``,
        ``constriction_height_m``, ``constriction_height_ratio``, ``iterations``,
        ``normalised_slope``.
        """
        if name == "normalised_slope":
            return self.normalised_slope()
        out = []
        for pt in self.points:
            s = pt.solution
            value: float
            if name == "pressure_drop_Pa":
                value = pt.pressure_drop_Pa
            elif name == "flow_rate_rigid_m3_s":
                value = pt.flow_rate_rigid_m3_s
            elif name == "iterations":
                value = float(pt.iterations)
            elif s is None:
                value = np.nan
            elif name == "flow_rate_m3_s":
                value = s.fluid.flow_rate_m3_s
            elif name == "constriction_height_m":
                value = s.constriction_height_m
            elif name == "constriction_height_ratio":
                value = s.constriction_height_m / s.constriction_height_rest_m
            else:
                raise KeyError(name)
            out.append(value)
        return np.asarray(out, dtype=float)


#: Normalised slope below which flow limitation sets in (-).
ONSET_SLOPE = 0.5
#: Normalised slope below which the flow rate has reached its plateau (-).
PLATEAU_SLOPE = 0.1


def _first_below(x: FloatArray, s: FloatArray, level: float) -> float | None:
    """The first ``x`` where ``s`` falls below ``level`` (linear between samples), or None."""
    below = np.flatnonzero(np.isfinite(s) & (s < level))
    if below.size == 0:
        return None
    j = int(below[0])
    if j == 0 or not np.isfinite(s[j - 1]):
        return float(x[j])
    t = (s[j - 1] - level) / (s[j - 1] - s[j])
    return float(x[j - 1] + t * (x[j] - x[j - 1]))


def flow_limitation_of_curve(dp: FloatArray, q: FloatArray, q_rigid: FloatArray,
                             ) -> dict[str, Any]:
    """:meth:`SweepResult.flow_limitation` of a flow–pressure curve: Δp (Pa), the deformable
    and the rigid flow rates (m³/s), shape (n,) each, NaN where a point failed.

    The normalised slope between consecutive valid points, ``Δφ/Δφ_rigid``, stands at the
    midpoint of their Δp, where it is a second-order estimate of the derivative ratio; the
    onset and plateau interpolate it linearly there.
    """
    none: dict[str, Any] = {"max_flow_rate_m3_s": None, "pressure_drop_at_max_flow_Pa": None,
                            "interior": None, "onset_Pa": None, "plateau_Pa": None,
                            "min_normalised_slope": None, "verdict": None}
    if not np.any(np.isfinite(q)):
        return none
    i = int(np.nanargmax(q))
    last = int(np.nonzero(np.isfinite(q))[0][-1])
    interior = bool(i < last)
    ok = np.flatnonzero(np.isfinite(q) & np.isfinite(q_rigid))
    mid = 0.5 * (dp[ok[1:]] + dp[ok[:-1]])
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.diff(q[ok]) / np.diff(q_rigid[ok])
    onset = _first_below(mid, slope, ONSET_SLOPE)
    plateau = _first_below(mid, slope, PLATEAU_SLOPE)
    if plateau is not None or interior:
        verdict = "flow-limited (hypopnea)"
    elif onset is not None:
        verdict = "flow limitation begins"
    else:
        verdict = "narrows, no flow limitation"
    return {"max_flow_rate_m3_s": float(q[i]), "pressure_drop_at_max_flow_Pa": float(dp[i]),
            "interior": interior, "onset_Pa": onset, "plateau_Pa": plateau,
            "min_normalised_slope": float(np.nanmin(slope)) if slope.size else None,
            "verdict": verdict}


class _RigidOnce:
    """``fluid`` with one solve remembered: the rigid channel ``rest`` at ``Δp``, ``ps``.

    A sweep solves the rigid channel for each point's rigid flow rate (before the coupling, to
    report a model that fails there), and :func:`~airwayfsi.coupling.iteration.solve_coupled`
    solves it again for its solution's; with this the second call returns the first one's
    result (the same arguments, so the same numbers) instead of solving again (an RNS/P solve
    is a root find of about four marches). Every other call goes to ``fluid``."""

    def __init__(self, fluid: FluidModel, rest: Channel, pressure_drop_Pa: float,
                 outlet_pressure_Pa: float, solution: FluidSolution) -> None:
        self.fluid = fluid
        self._key = (rest, float(pressure_drop_Pa), float(outlet_pressure_Pa))
        self._solution = solution

    @property
    def name(self) -> str:
        return self.fluid.name

    @property
    def jacobian_kind(self) -> JacobianKind:
        return self.fluid.jacobian_kind

    def _is_rest(self, channel: Channel, pressure_drop_Pa: float,
                 outlet_pressure_Pa: float) -> bool:
        rest, dp, ps = self._key
        lower, lower_rest = channel.lower_wall_m, rest.lower_wall_m
        return (float(pressure_drop_Pa) == dp and float(outlet_pressure_Pa) == ps
                and channel.width_m == rest.width_m
                and channel.inlet_height_m == rest.inlet_height_m
                and np.array_equal(channel.x_m, rest.x_m) and np.array_equal(channel.h_m, rest.h_m)
                and (lower is None) == (lower_rest is None)
                and (lower is None or lower_rest is None or np.array_equal(lower, lower_rest)))

    def solve(self, channel: Channel, pressure_drop_Pa: float,
              outlet_pressure_Pa: float = 0.0) -> FluidSolution:
        if self._is_rest(channel, pressure_drop_Pa, outlet_pressure_Pa):
            return self._solution
        return self.fluid.solve(channel, pressure_drop_Pa, outlet_pressure_Pa)

    def solve_flow_rate(self, channel: Channel, flow_rate_m3_s: float,
                        outlet_pressure_Pa: float = 0.0) -> FluidSolution:
        return self.fluid.solve_flow_rate(channel, flow_rate_m3_s, outlet_pressure_Pa)

    def pressure_jacobian(self, channel: Channel, pressure_drop_Pa: float,
                          outlet_pressure_Pa: float = 0.0) -> Jacobian:
        return self.fluid.pressure_jacobian(channel, pressure_drop_Pa, outlet_pressure_Pa)


def pressure_range(minimum_Pa: float, maximum_Pa: float, points: int) -> FloatArray:
    """Evenly spaced Δp values (Pa) from ``minimum_Pa`` to ``maximum_Pa`` inclusive."""
    if not 0 <= minimum_Pa < maximum_Pa:
        raise ValueError(
            f"study range must satisfy 0 <= minimum < maximum, got {minimum_Pa}, {maximum_Pa}")
    if points < 2:
        raise ValueError(f"study.points must be >= 2, got {points}")
    return np.linspace(minimum_Pa, maximum_Pa, points)


def sweep(
    wall: Wall,
    fluid: FluidModel,
    pressure_drops_Pa: Sequence[float] | FloatArray,
    outlet_pressure_Pa: float = 0.0,
    settings: CouplingSettings | None = None,
    relaxation_factory: Callable[[], Relaxation] | None = None,
    progress: Callable[[SweepPoint], None] | None = None,
) -> SweepResult:
    """Solve the coupled problem at each Δp, in increasing order; see the module docstring.

    ``progress`` is called after each point (for a progress bar); it must not modify anything.
    """
    dps = np.sort(np.asarray(pressure_drops_Pa, dtype=float))
    history: list[tuple[float, FloatArray]] = []
    points: list[SweepPoint] = []
    zero = np.zeros(wall.state_size)
    rest = wall.channel(zero)
    _, h_rest_c = wall.constriction(zero)

    safety = settings or CouplingSettings()

    def predictor(dp: float) -> FloatArray | None:
        if len(history) >= 2:
            (p0, d0), (p1, d1) = history[-2], history[-1]
            guess = d1 + (d1 - d0) * (dp - p1) / (p1 - p0) if p1 != p0 else d1
        elif len(history) == 1:
            p1, d1 = history[-1]
            guess = d1 * (dp / p1) if p1 > 0 else d1
        else:
            return None
        # an extrapolation is a step from the last state: it may not cross the opposite wall
        return safe_step(wall, d1, guess, safety.gap_keep_fraction,
                         safety.max_step_halvings)[0]

    def attempt(dp: float, model: FluidModel = fluid) -> CoupledSolution:
        relaxation = relaxation_factory() if relaxation_factory else None
        return solve_coupled(wall, model, dp, outlet_pressure_Pa, settings, relaxation,
                             predictor(dp))

    for dp in dps:
        try:
            rigid = fluid.solve(rest, float(dp), outlet_pressure_Pa)
        except (SolveError, ValueError, ArithmeticError) as err:
            pt = SweepPoint(float(dp), float("nan"), h_rest_c, "fluid-failed",
                            None, f"at Δp = {dp:g} Pa the {fluid.name} model failed on the rigid "
                            f"channel: {type(err).__name__}: {err}", 0)
            points.append(pt)
            if progress:
                progress(pt)
            continue
        spent = 0
        message = ""
        try:
            sol = attempt(float(dp), _RigidOnce(fluid, rest, float(dp), outlet_pressure_Pa,
                                                rigid))
            spent = sol.iterations
        except CouplingError as err:
            spent += err.iterations
            sol, failure = None, err
            message = str(err)  # names the point's Δp
            if history and not isinstance(err, ClosureError):
                # retry with smaller steps: converge intermediate Δp values first
                for parts in (2, 4, 8):
                    start = history[-1][0]
                    subs = np.linspace(start, float(dp), parts + 1)[1:]
                    try:
                        for k in range(parts):
                            sub = float(subs[k])
                            sol = attempt(sub)
                            spent += sol.iterations
                            history.append((sub, sol.state_m))
                        break
                    except CouplingError as err2:
                        spent += err2.iterations
                        sol, failure = None, err2
                        message = (f"at Δp = {dp:g} Pa, after retrying in up to {parts} "
                                   f"sub-steps from {start:g} Pa: sub-step {k + 1} of {parts} "
                                   f"(Δp = {sub:g} Pa) failed: {err2}")
        if sol is not None:
            pt = SweepPoint(float(dp), rigid.flow_rate_m3_s, h_rest_c, "converged", sol, "",
                            spent)
            if not history or history[-1][0] != float(dp):
                history.append((float(dp), sol.state_m))
        else:
            pt = SweepPoint(float(dp), rigid.flow_rate_m3_s, h_rest_c, failure.outcome, None,
                            message, spent)
        points.append(pt)
        if progress:
            progress(pt)
    return SweepResult(points)
