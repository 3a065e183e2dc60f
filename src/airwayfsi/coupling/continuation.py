r"""Pseudo-arclength continuation of steady states through folds.

A steady state solves ``R(d, λ) = 0`` with ``d`` the gap reduction on the fluid grid (m) and
``λ = Δp`` (Pa). A Δp-parameterised branch may turn back (a fold: ``dλ/ds = 0``), where a
Δp sweep stalls or jumps. Pseudo-arclength continuation (Keller) follows the branch by its arc
length ``s`` instead: from a point ``y_0 = (d_0, λ_0)`` with unit tangent ``t_0`` it predicts
``y_0 + Δs t_0`` and corrects with Newton on

.. math::  R(d, λ) = 0, \qquad t_0 \cdot W (y - y_0) - Δs = 0,

where ``W = diag(1/d_s², 1/λ_s²)`` scales the two kinds of unknown. The tangent solves
``[R_d  R_λ] t = 0`` and keeps its orientation (``t·t_0 > 0``). A fold lies between two points
whose tangents have ``λ`` components of opposite sign; it is located by a secant on that
component and reported with the state there.

A :class:`SteadyProblem` supplies ``R`` and its Jacobians. :class:`WallProblem` wraps any
wall and a fluid model (``R = z − z̃``: for a first-order wall with compliance ``C``,
``R = d − C p``);
:class:`SofteningWinklerProblem` is a manufactured wall whose springs soften,
``k d (1 − d/(2 d*)) = p_ref − p``, so the constriction's branch has a fold at a value that is
known independently.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.sparse as sp

from .._types import FloatArray
from ..errors import ContinuationError
from ..fluid.base import Channel, FluidModel, exact_pressure_jacobian
from .walls import Wall


class SteadyProblem(Protocol):
    """``R(z, λ)`` with its Jacobians; ``z`` (n,) the wall's state (m), ``λ = Δp`` in Pa."""

    def residual(self, d: FloatArray, dp: float) -> FloatArray:
        """``R(z, λ)``, shape (n,)."""
        ...

    def jacobians(self, d: FloatArray, dp: float) -> tuple[FloatArray, FloatArray]:
        """``(∂R/∂z (n, n), ∂R/∂λ (n,))``."""
        ...

    def flow_rate(self, d: FloatArray, dp: float) -> float:
        """Volume flow rate (m³/s) of the state."""
        ...

    def constriction_height(self, d: FloatArray) -> float:
        """The narrowest gap (m) of the state."""
        ...


def _pressure_jacobians(fluid: FluidModel, channel: Channel, dp: float, ps: float,
                        rel_step: float = 1e-6) -> tuple[FloatArray, FloatArray]:
    """``∂p/∂h`` (n, n, dense; exact: central differences where the model has only an
    approximation, since the corrector needs the true Jacobian) and ``∂p/∂λ`` (n,) by central
    differences in Δp."""
    jac = exact_pressure_jacobian(fluid, channel, dp, ps)
    p_h = jac.toarray() if isinstance(jac, sp.csr_matrix) else np.asarray(jac)
    step = rel_step * max(abs(dp), 1.0)
    p_plus = fluid.solve(channel, dp + step, ps).pressure_Pa
    p_minus = fluid.solve(channel, max(dp - step, 0.0), ps).pressure_Pa
    p_l = (p_plus - p_minus) / (dp + step - max(dp - step, 0.0))
    return np.asarray(p_h), np.asarray(p_l)


@dataclass
class WallProblem:
    """``R = z − z̃(z; Δp)`` for any wall (:class:`~airwayfsi.coupling.walls.Wall`): for a
    first-order wall with compliance ``C``, ``R = d − C p(h_rest − d; Δp)``.

    ``∂R/∂z = I − ∂z̃/∂z`` from the wall's exact Jacobian; ``∂R/∂λ = −∂z̃/∂λ`` by central
    differences in Δp.
    """

    wall: Wall
    fluid: FluidModel
    outlet_pressure_Pa: float = 0.0
    rel_step: float = 1e-6

    def _response(self, z: FloatArray, dp: float) -> FloatArray:
        sol = self.fluid.solve(self.wall.channel(z), dp, self.outlet_pressure_Pa)
        return np.asarray(self.wall.response(sol, z))

    def residual(self, d: FloatArray, dp: float) -> FloatArray:
        """``z − z̃``."""
        return np.asarray(d - self._response(d, dp))

    def jacobians(self, d: FloatArray, dp: float) -> tuple[FloatArray, FloatArray]:
        """``(I − ∂z̃/∂z, −∂z̃/∂λ)``."""
        jac = self.wall.response_jacobian(self.fluid, d, dp, self.outlet_pressure_Pa, exact=True)
        if jac is None:
            raise ValueError("continuation needs the wall's Jacobian (a first-order wall: its "
                             "compliance matrix)")
        step = self.rel_step * max(abs(dp), 1.0)
        lo = max(dp - step, 0.0)
        z_l = (self._response(d, dp + step) - self._response(d, lo)) / (dp + step - lo)
        return np.eye(d.size) - np.asarray(jac), -z_l

    def flow_rate(self, d: FloatArray, dp: float) -> float:
        """Flow rate (m³/s)."""
        return self.fluid.solve(self.wall.channel(d), dp,
                                self.outlet_pressure_Pa).flow_rate_m3_s

    def constriction_height(self, d: FloatArray) -> float:
        """The wall's narrowest gap (m)."""
        return self.wall.constriction(d)[1]


@dataclass
class SofteningWinklerProblem:
    """Springs that soften: ``k d (1 − d/(2 d*)) = p_ref − p`` at every station.

    The spring force peaks at ``d = d*`` (force ``k d*/2``), so a constriction pulled by a
    growing suction reaches a fold: past it the steady branch continues to larger ``d`` with a
    *decreasing* Δp.
    """

    x_m: FloatArray
    h_rest_m: FloatArray
    stiffness_Pa_m: float
    softening_m: float
    width_m: float
    inlet_height_m: float
    fluid: FluidModel
    reference_pressure_Pa: float = 0.0
    outlet_pressure_Pa: float = 0.0

    def _channel(self, d: FloatArray) -> Channel:
        return Channel(self.x_m, self.h_rest_m - d, self.width_m, self.inlet_height_m)

    def spring(self, d: FloatArray) -> FloatArray:
        """Spring force per area (Pa)."""
        return self.stiffness_Pa_m * d * (1 - d / (2 * self.softening_m))

    def residual(self, d: FloatArray, dp: float) -> FloatArray:
        """``k d (1 − d/2d*) − (p_ref − p)``."""
        p = self.fluid.solve(self._channel(d), dp, self.outlet_pressure_Pa).pressure_Pa
        return self.spring(d) - (self.reference_pressure_Pa - p)

    def jacobians(self, d: FloatArray, dp: float) -> tuple[FloatArray, FloatArray]:
        """``(diag(k(1 − d/d*)) − ∂p/∂h, ∂p/∂λ)``."""
        p_h, p_l = _pressure_jacobians(self.fluid, self._channel(d), dp, self.outlet_pressure_Pa)
        return np.diag(self.stiffness_Pa_m * (1 - d / self.softening_m)) - p_h, p_l

    def flow_rate(self, d: FloatArray, dp: float) -> float:
        """Flow rate (m³/s)."""
        return self.fluid.solve(self._channel(d), dp, self.outlet_pressure_Pa).flow_rate_m3_s

    def constriction_height(self, d: FloatArray) -> float:
        """The narrowest gap (m)."""
        return float(np.min(self.h_rest_m - d))


@dataclass(frozen=True)
class BranchPoint:
    """A converged point of a traced branch (``tangent`` is the unit tangent (n + 1,))."""

    pressure_drop_Pa: float
    displacement_m: FloatArray
    tangent: FloatArray
    flow_rate_m3_s: float
    constriction_height_m: float
    newton_iterations: int

    @property
    def tangent_dp(self) -> float:
        """``dλ/ds``: changes sign at a fold."""
        return float(self.tangent[-1])


@dataclass(frozen=True)
class Fold:
    """A turning point of the Δp-parameterised branch (interpolated between two points)."""

    pressure_drop_Pa: float
    constriction_height_m: float
    flow_rate_m3_s: float
    index: int  # the fold lies between points[index] and points[index + 1]


@dataclass(frozen=True)
class Branch:
    """Points along the arc length, the folds found, and the flow-limitation point."""

    points: list[BranchPoint]
    folds: list[Fold] = field(default_factory=list)
    stop_reason: str = ""

    def column(self, name: str) -> FloatArray:
        """``pressure_drop_Pa``, ``flow_rate_m3_s`` or ``constriction_height_m`` along s."""
        return np.array([getattr(p, name) for p in self.points], dtype=float)

    @property
    def max_flow_rate(self) -> tuple[float, float]:
        """``(φ_max (m³/s), Δp at φ_max (Pa))`` over the traced points."""
        q = self.column("flow_rate_m3_s")
        i = int(np.argmax(q))
        return float(q[i]), float(self.points[i].pressure_drop_Pa)

    def columns(self) -> dict[str, FloatArray]:
        """The branch as a table (``branch.csv``): Δp (Pa), φ (m³/s), h_c (m) and dΔp/ds."""
        return {"pressure_drop_Pa": self.column("pressure_drop_Pa"),
                "flow_rate_m3_s": self.column("flow_rate_m3_s"),
                "constriction_height_m": self.column("constriction_height_m"),
                "dpressure_ds": np.array([p.tangent_dp for p in self.points], dtype=float)}

    def summary(self) -> dict[str, Any]:
        """Points traced, why the trace stopped, the folds, and the largest flow rate."""
        q_max, dp_q_max = self.max_flow_rate
        return {"points": len(self.points), "stop_reason": self.stop_reason,
                "folds": [{"pressure_drop_Pa": f.pressure_drop_Pa,
                           "constriction_height_m": f.constriction_height_m,
                           "flow_rate_m3_s": f.flow_rate_m3_s} for f in self.folds],
                "max_flow_rate_m3_s": q_max, "pressure_drop_at_max_flow_Pa": dp_q_max}


def _newton_corrector(problem: SteadyProblem, y0: FloatArray, t0: FloatArray, ds: float,
                      scale: FloatArray, tol: float, max_iter: int) -> tuple[FloatArray, int]:
    n = y0.size - 1
    y = y0 + ds * t0
    for it in range(1, max_iter + 1):
        d, lam = y[:n], float(y[n])
        r = problem.residual(d, lam)
        arc = float(t0 @ ((y - y0) / scale**2) - ds)
        rd, rl = problem.jacobians(d, lam)
        a = np.zeros((n + 1, n + 1))
        a[:n, :n] = rd
        a[:n, n] = rl
        a[n, :] = t0 / scale**2
        delta = np.linalg.solve(a, -np.concatenate([r, [arc]]))
        y = y + delta
        if np.all(np.abs(delta) <= tol * scale):
            return y, it
    raise ContinuationError(f"corrector did not converge in {max_iter} iterations")


def _tangent(problem: SteadyProblem, y: FloatArray, prev: FloatArray | None,
             scale: FloatArray) -> FloatArray:
    """Unit tangent (scaled norm) from ``[[R_d, R_λ], [t_prevᵀ W]] t = [0, 1]``.

    The bordered system stays regular at a fold, where ``R_d`` alone is singular; the first
    tangent is bordered with ``e_λ`` (the branch starts towards increasing Δp).
    """
    n = y.size - 1
    rd, rl = problem.jacobians(y[:n], float(y[n]))
    border = np.zeros(n + 1)
    if prev is None:
        border[n] = 1.0
    else:
        border = prev / scale**2
    a = np.zeros((n + 1, n + 1))
    a[:n, :n] = rd
    a[:n, n] = rl
    a[n] = border
    rhs = np.zeros(n + 1)
    rhs[n] = 1.0
    t = np.linalg.solve(a, rhs)
    return np.asarray(t / np.linalg.norm(t / scale))


def _point(problem: SteadyProblem, y: FloatArray, t: FloatArray, its: int) -> BranchPoint:
    n = y.size - 1
    d = y[:n].copy()
    return BranchPoint(float(y[n]), d, t.copy(), problem.flow_rate(d, float(y[n])),
                       problem.constriction_height(d), its)


def _locate_fold(problem: SteadyProblem, a: BranchPoint, b: BranchPoint, scale: FloatArray,
                 tol: float, max_iter: int, index: int) -> Fold:
    """Secant iterations on the arc length from ``a`` for ``dλ/ds = 0``."""
    ya = np.concatenate([a.displacement_m, [a.pressure_drop_Pa]])
    yb = np.concatenate([b.displacement_m, [b.pressure_drop_Pa]])
    s_b = float(a.tangent @ ((yb - ya) / scale**2))
    s0, f0, s1, f1 = 0.0, a.tangent_dp, s_b, b.tangent_dp
    best = a
    for _ in range(30):
        s = s1 - f1 * (s1 - s0) / (f1 - f0)
        y, its = _newton_corrector(problem, ya, a.tangent, s, scale, tol, max_iter)
        best = _point(problem, y, _tangent(problem, y, a.tangent, scale), its)
        f = best.tangent_dp
        s0, f0, s1, f1 = s1, f1, s, f
        if abs(f) < 1e-10 or abs(s1 - s0) < 1e-12 * max(abs(s_b), 1e-300):
            break
    return Fold(best.pressure_drop_Pa, best.constriction_height_m, best.flow_rate_m3_s, index)


def trace_branch(
    problem: SteadyProblem,
    start_displacement_m: FloatArray,
    start_pressure_drop_Pa: float,
    step: float,
    steps: int,
    displacement_scale_m: float | None = None,
    pressure_scale_Pa: float | None = None,
    tol: float = 1e-10,
    max_iter: int = 12,
    min_step: float = 1e-4,
    stop_below_Pa: float = 0.0,
) -> Branch:
    """Follow the branch from a converged state by pseudo-arclength continuation.

    Parameters
    ----------
    problem : SteadyProblem
        Residual and Jacobians.
    start_displacement_m, start_pressure_drop_Pa
        A converged state (e.g. from :func:`airwayfsi.coupling.solve_coupled`).
    step : float
        Arc-length step in scaled units (≈ fraction of the scales below per step).
    steps : int
        Number of points to add.
    displacement_scale_m, pressure_scale_Pa : float, optional
        Scales of the two unknowns (default: the start's max |d| or 1e-6 m, and its Δp).
    tol : float
        Corrector tolerance on every scaled unknown.
    min_step : float
        A corrector that fails halves the step down to this; the trace then stops and says
        why in ``Branch.stop_reason`` (the points traced so far are kept).
    stop_below_Pa : float
        Stop when the branch comes back (decreasing Δp) below this Δp.
    """
    d0 = np.asarray(start_displacement_m, dtype=float)
    n = d0.size
    ds_scale = displacement_scale_m or max(float(np.max(np.abs(d0))), 1e-6)
    dp_scale = pressure_scale_Pa or max(abs(start_pressure_drop_Pa), 1.0)
    # the n displacement unknowns share one weight so that together they count like λ
    scale = np.concatenate([np.full(n, ds_scale * np.sqrt(n)), [dp_scale]])
    y = np.concatenate([d0, [start_pressure_drop_Pa]])
    t = _tangent(problem, y, None, scale)

    def point(y: FloatArray, t: FloatArray, its: int) -> BranchPoint:
        return _point(problem, y, t, its)

    points = [point(y, t, 0)]
    h = step
    stop = f"{steps} steps done"
    while len(points) <= steps:
        try:
            y_new, its = _newton_corrector(problem, y, t, h, scale, tol, max_iter)
        except (ContinuationError, np.linalg.LinAlgError, ValueError):
            h /= 2
            if h < min_step:
                stop = (f"corrector failed at Δp = {y[n]:.6g} Pa with steps down to "
                        f"{min_step:g}")
                break
            continue
        t_new = _tangent(problem, y_new, t, scale)
        y, t = y_new, t_new
        points.append(point(y, t, its))
        h = min(step, 1.5 * h)
        if y[n] < stop_below_Pa and t[n] < 0:
            stop = f"Δp fell below {stop_below_Pa:g} Pa"
            break
    folds = []
    for i in range(len(points) - 1):
        a, b = points[i], points[i + 1]
        if a.tangent_dp * b.tangent_dp < 0:
            folds.append(_locate_fold(problem, a, b, scale, tol, max_iter, i))
    return Branch(points, folds, stop)
