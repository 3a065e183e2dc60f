"""Pressure sweeps: the same case at a range of Δp, each point started from a predictor.

Points run in order of increasing Δp. The first starts from the rigid shape; the next ones from
a secant extrapolation of the last two converged gap reductions (``d`` grows roughly linearly
with Δp). A point that does not converge is retried in smaller steps (2, 4, then 8
intermediate Δp values from the last converged point); a point that still fails, or closes the
channel, is recorded with its reason and the sweep goes on from the last converged state.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from ..errors import ClosureError, CouplingError, SolveError
from ..fluid.base import Channel, FluidModel
from .iteration import CoupledSolution, CouplingSettings, solve_coupled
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

    def flow_limitation(self) -> dict[str, float | None]:
        """The largest deformable-wall flow rate and the Δp where it occurs.

        ``interior`` is True when the maximum is inside the range (the flow rate falls again at
        larger Δp: flow limitation proper); at the range's end the curve has only bent.
        """
        q = self.column("flow_rate_m3_s")
        if not np.any(np.isfinite(q)):
            return {"max_flow_rate_m3_s": None, "pressure_drop_at_max_flow_Pa": None,
                    "interior": None}
        i = int(np.nanargmax(q))
        last = int(np.nonzero(np.isfinite(q))[0][-1])
        return {"max_flow_rate_m3_s": float(q[i]),
                "pressure_drop_at_max_flow_Pa": self.points[i].pressure_drop_Pa,
                "interior": bool(i < last)}

    def column(self, name: str) -> FloatArray:
        """A curve column as an array (NaN where the point failed).

        Names: ``pressure_drop_Pa``, ``flow_rate_rigid_m3_s``, ``flow_rate_m3_s``,
        ``constriction_height_m``, ``constriction_height_ratio``, ``iterations``.
        """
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
    rest = Channel(wall.x_m, wall.h_rest_m, wall.width_m, wall.inlet_height_m)

    def predictor(dp: float) -> FloatArray | None:
        if len(history) >= 2:
            (p0, d0), (p1, d1) = history[-2], history[-1]
            return d1 + (d1 - d0) * (dp - p1) / (p1 - p0) if p1 != p0 else d1
        if len(history) == 1:
            p1, d1 = history[-1]
            return d1 * (dp / p1) if p1 > 0 else d1
        return None

    def attempt(dp: float) -> CoupledSolution:
        relaxation = relaxation_factory() if relaxation_factory else None
        return solve_coupled(wall, fluid, dp, outlet_pressure_Pa, settings, relaxation,
                             predictor(dp))

    for dp in dps:
        try:
            rigid = fluid.solve(rest, float(dp), outlet_pressure_Pa)
        except (SolveError, ValueError, ArithmeticError) as err:
            pt = SweepPoint(float(dp), float("nan"), float(np.min(wall.h_rest_m)), "fluid-failed",
                            None, f"at Δp = {dp:g} Pa the {fluid.name} model failed on the rigid "
                            f"channel: {type(err).__name__}: {err}", 0)
            points.append(pt)
            if progress:
                progress(pt)
            continue
        spent = 0
        message = ""
        try:
            sol = attempt(float(dp))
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
                            history.append((sub, sol.displacement_m))
                        break
                    except CouplingError as err2:
                        spent += err2.iterations
                        sol, failure = None, err2
                        message = (f"at Δp = {dp:g} Pa, after retrying in up to {parts} "
                                   f"sub-steps from {start:g} Pa: sub-step {k + 1} of {parts} "
                                   f"(Δp = {sub:g} Pa) failed: {err2}")
        if sol is not None:
            pt = SweepPoint(float(dp), rigid.flow_rate_m3_s, rigid.constriction_height_m,
                            "converged", sol, "", spent)
            if not history or history[-1][0] != float(dp):
                history.append((float(dp), sol.displacement_m))
        else:
            pt = SweepPoint(float(dp), rigid.flow_rate_m3_s, rigid.constriction_height_m,
                            failure.outcome, None, message, spent)
        points.append(pt)
        if progress:
            progress(pt)
    return SweepResult(points)
