r"""The 3D tube and its fluid as spanwise strips of a 1D channel model.

The tube spans the pipe's width ``−W/2 ≤ z ≤ W/2``; the fluid is ``n`` strips of width
``W/n`` (the follow-up papers' approach), strip ``j`` a 1D channel (Bernoulli or RNS/P) along
the line ``z = z_j`` (its centre) at the common pressure drop ``Δp``. Its gap is the first-order
gap of the in-vitro wall (:class:`~airwayfsi.coupling.walls.FEWall`) sampled on that line,

.. math::  h_j(x_i) = h_{rest}(x_i) - d_{ij}, \qquad
           d_{ij} = u_y(x_i, y_i, z_j) - y'(x_i)\,u_x(x_i, y_i, z_j),

at the stations ``x_i`` (the wetted P2 nodes of the cross-section, the same on every line).
Strip ``j``'s wall pressure ``p_j(x)`` (piecewise linear on the stations, constant beyond)
loads the wetted surface over the strip's band ``z_j − W/2n ≤ z < z_j + W/2n``. The state is the
stacked ``d`` (``n·m``); the solid being linear, ``d = C (p − p_tissue)`` with the dense
compliance ``C = S K⁻¹ G`` (``S`` the sampling on the lines, ``G`` the band loads), built from
the Schur complement of the 3D system on the wetted surface's dofs
(:meth:`~airwayfsi.solid.LinearElasticSolid.flexibility`: one factorisation with those dofs
last, which then serves every solve; 1.6× faster than a solve per interface load at the
default mesh).
The flow rate is the sum of the strips'.

:func:`solve_strips` iterates the stacked state with the coupling's strategies (Aitken,
IQN-ILS, constant or Newton, whose Jacobian is ``−C·blockdiag(∂p_j/∂h_j) − I``), each step
shortened so that no gap falls below ``gap_keep_fraction`` of the current smallest.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator

from .._types import FloatArray
from ..errors import ClosureError, ConvergenceError, FluidModelError
from ..fluid.base import Channel, FluidModel, FluidSolution
from ..solid import FilledCavitySolid, SolidState
from ..solid.linear3d import LinearElasticSolid3D
from .iteration import CouplingSettings
from .relaxation import AitkenRelaxation, Relaxation
from .walls import LinearFEWall, check_operator, unit_pressure_load

__all__ = ["StripSolution", "StripWall", "solve_strips", "strip_jacobian_operator"]


class StripWall(LinearFEWall):
    """The 3D tube's wetted surface as ``n`` strips of first-order gaps (module docstring).

    Parameters
    ----------
    solid : LinearElasticSolid3D or FilledCavitySolid
        The tube (assembled; factorised on first use): solid, or a shell around a water core
        (:class:`~airwayfsi.solid.FilledCavitySolid` on a 3D base).
    boundary : str
        The wetted boundary.
    opposite_wall_y_m : float
        Height of the flat rigid opposite wall (m).
    slope : callable
        ``y'(x)`` of the wetted surface at rest (for the first-order gap).
    x_range_m : (float, float)
        The stations are the wetted nodes with ``x`` in this range.
    strip_edges_m, strip_centres_m : arrays (n+1,), (n,)
        The strips' edges and centre lines ``z_j`` (m): mesh levels.
    width_m, inlet_height_m : float
        The pipe's full width ``W`` and the inlet height ``H0`` (m); each strip's channel has
        the width of its band.
    operator : "auto", "compliance" or "direct"
        As :class:`~airwayfsi.coupling.walls.FEWall`.
    reference_pressure_Pa : float
        A pressure ``p_ref`` (Pa) on ``reference_boundaries`` at rest (the water core's
        pre-pressure on a shell's cavity): its gap reduction ``d_ref`` is added to every
        response, ``d = C (p − p_tissue) + d_ref``.
    reference_boundaries : sequence of str
        The boundaries ``p_ref`` loads.

    Raises
    ------
    ValueError
        If a centre line holds fewer than 3 stations, or the lines' stations differ.
    """

    _key_tag = b"airwayfsi-strip-compliance-v1"

    def __init__(self, solid: LinearElasticSolid3D | FilledCavitySolid, boundary: str,
                 opposite_wall_y_m: float,
                 slope: Callable[[FloatArray], FloatArray], x_range_m: tuple[float, float],
                 strip_edges_m: FloatArray, strip_centres_m: FloatArray, width_m: float,
                 inlet_height_m: float,
                 operator: Literal["auto", "compliance", "direct"] = "auto",
                 reference_pressure_Pa: float = 0.0,
                 reference_boundaries: Sequence[str] = ()) -> None:
        check_operator(operator)
        edges = np.asarray(strip_edges_m, dtype=float)
        centres = np.asarray(strip_centres_m, dtype=float)
        dofs = solid.node_dofs(boundary)
        pts = solid.basis_u.doflocs[:, dofs[0]]
        tol = 1e-9 * max(float(np.ptp(pts[2])), float(np.ptp(pts[0])))
        rows_x, rows_y, ys = [], [], []
        x_ref: FloatArray | None = None
        for zc in centres:
            on = ((np.abs(pts[2] - zc) <= tol) & (pts[0] >= x_range_m[0])
                  & (pts[0] <= x_range_m[1]))
            order = np.argsort(pts[0, on])
            x = pts[0, on][order]
            if x.size < 3 or np.any(np.diff(x) <= 0):
                raise ValueError(f"the wetted surface on the line z = {zc:g} m must be a graph "
                                 f"y(x) with >= 3 nodes in x_range_m")
            if x_ref is None:
                x_ref = x
            elif x.shape != x_ref.shape or np.max(np.abs(x - x_ref)) > tol:
                raise ValueError("the strips' centre lines must hold the same stations (an "
                                 "extruded mesh)")
            rows_x.append(dofs[0, on][order])
            rows_y.append(dofs[1, on][order])
            ys.append(pts[1, on][order])
        assert x_ref is not None
        self.solid = solid
        self.boundary = boundary
        self.x_m = x_ref.copy()
        self.y_rest_m = np.asarray(ys[0])
        self.strip_edges_m = edges
        self.strip_centres_m = centres
        self.n_strips = int(centres.size)
        self.width_m = float(width_m)
        self.strip_width_m = self.width_m / self.n_strips
        self.inlet_height_m = float(inlet_height_m)
        self.opposite_wall_y_m = float(opposite_wall_y_m)
        self.h_rest_m = np.tile(opposite_wall_y_m - self.y_rest_m, self.n_strips)
        m = self.x_m.size
        n = self.n_strips * m
        slopes = np.tile(np.asarray(slope(self.x_m), dtype=float), self.n_strips)
        rows = np.concatenate([np.arange(n), np.arange(n)])
        cols = np.concatenate([np.concatenate(rows_y), np.concatenate(rows_x)])
        self.sampling = sp.csr_matrix((np.concatenate([np.ones(n), -slopes]), (rows, cols)),
                                      shape=(n, solid.ndofs_u))
        self.load_operator = solid.band_pressure_operator(boundary, self.x_m, edges).tocsc()
        self.reference_pressure_Pa = float(reference_pressure_Pa)
        self.reference_load = unit_pressure_load(solid, reference_boundaries)
        self._d_ref: FloatArray | None = None
        self.tissue_pressure_Pa = 0.0
        self.operator = operator
        self.solves = 0
        self._compliance: FloatArray | None = None
        if operator == "compliance":
            self._compliance = self.compliance_matrix()

    # ------------------------------------------------------------------ operator

    @property
    def state_size(self) -> int:
        """``n_strips · m``."""
        return int(self.h_rest_m.size)

    @property
    def compliance_shape(self) -> tuple[int, int]:
        """``(n_strips·m, n_strips·m)``."""
        return (self.state_size, self.state_size)

    # ------------------------------------------------------------------ wall

    def strip_channels(self, state: FloatArray) -> list[Channel]:
        """Strip ``j``'s channel ``h_rest − d_j`` (unchecked: its gap may be ≤ 0)."""
        h = (self.h_rest_m - np.asarray(state)).reshape(self.n_strips, -1)
        return [Channel.unchecked(self.x_m, h[j], self.strip_width_m, self.inlet_height_m)
                for j in range(self.n_strips)]

    def reference_displacement(self) -> FloatArray:
        """``d_ref`` (m) (n·m,): the gap reduction of the reference pressure at rest (zero
        without one; one solve, then kept)."""
        if self._d_ref is None:
            if self.reference_pressure_Pa != 0.0 and np.any(self.reference_load):
                self.solves += 1
                self._d_ref = np.asarray(self.sampling @ self.solid.solve(
                    self.reference_pressure_Pa * self.reference_load).displacement)
            else:
                self._d_ref = np.zeros(self.state_size)
        return self._d_ref

    def scale_reference(self, factor: float) -> None:
        """``d_ref`` times ``factor`` (a copy of the wall whose solid's modulus is divided by
        it), as a new array."""
        self._d_ref = np.asarray(self.reference_displacement() * factor)

    def displacement(self, pressure_Pa: FloatArray) -> FloatArray:
        """Stacked gap reduction ``d`` (m) for the stacked wall pressure (Pa) (n·m,), the
        reference pressure's included."""
        if self._compliance is not None:
            return np.asarray(self._compliance @ pressure_Pa + self.reference_displacement())
        return np.asarray(self.sampling @ self.state(pressure_Pa).displacement)

    def linear_response(self, pressure_Pa: FloatArray) -> FloatArray:
        """``C p`` (m) (n·m,) without the reference pressure: the derivative of
        :meth:`displacement` (one solve without the compliance matrix)."""
        if self._compliance is not None:
            return np.asarray(self._compliance @ pressure_Pa)
        self.solves += 1
        return np.asarray(self.sampling @ self.solid.solve(
            self.load_operator @ np.asarray(pressure_Pa)).displacement)

    def state(self, pressure_Pa: FloatArray) -> SolidState:
        """The solid state under the stacked wall pressure (Pa) and the reference pressure."""
        self.solves += 1
        load = self.load_operator @ np.asarray(pressure_Pa)
        if self.reference_pressure_Pa != 0.0:
            load = load + self.reference_pressure_Pa * self.reference_load
        return self.solid.solve(load)

    def solid_state(self, fluid: FluidSolution, state: FloatArray) -> SolidState:
        """Not used: a strip state has one fluid solution per strip (:meth:`state`)."""
        raise NotImplementedError("use StripWall.state with the stacked strip pressures")

    # ------------------------------------------------------------------ the Wall protocol
    # (for what a case reads of any wall; the strips' coupling is :func:`solve_strips`)

    def channel(self, state: FloatArray) -> Channel:
        """The channel of the strip with the narrowest gap."""
        chans = self.strip_channels(state)
        return chans[int(np.argmin([float(np.min(c.h_m)) for c in chans]))]

    def response(self, fluid: FluidSolution, state: FloatArray) -> FloatArray:
        """Not defined for one fluid solution: the strips' response is :meth:`displacement`
        of every strip's pressure (:func:`solve_strips`)."""
        raise NotImplementedError("the strips are coupled by solve_strips")

    def gap_reduction(self, state: FloatArray) -> FloatArray:
        """The stacked state itself (m)."""
        return np.asarray(state)

    def rest_gap(self, state: FloatArray) -> FloatArray:
        """The stacked gap at rest (m)."""
        return self.h_rest_m

    def constriction(self, state: FloatArray) -> tuple[float, float]:
        """Station and height (m) of the narrowest gap over all strips."""
        h = (self.h_rest_m - np.asarray(state)).reshape(self.n_strips, -1)
        k = int(np.argmin(h))
        return float(self.x_m[k % self.x_m.size]), float(h.flat[k])

    def response_jacobian(self, fluid: FluidModel, state: FloatArray, pressure_drop_Pa: float,
                          outlet_pressure_Pa: float, exact: bool = False) -> FloatArray | None:
        """The strips' ``∂d̃/∂d = −C·blockdiag(∂p_j/∂h_j)``, or None without ``C``."""
        if self._compliance is None:
            return None
        return strip_jacobian(self, fluid, state, pressure_drop_Pa, outlet_pressure_Pa) \
            + np.eye(self.state_size)


@dataclass(frozen=True)
class StripSolution:
    """A converged steady state of the strips.

    Attributes
    ----------
    pressure_drop_Pa : float
        ``Δp`` (Pa).
    state_m : (n·m,) array
        Stacked gap reductions ``d`` (m), strip by strip.
    fluids, rigid : list of FluidSolution
        Each strip's flow on the deformed and on the rest gap (flow rates through the strip's
        width).
    iterations : int
        Coupling iterations.
    residuals : list of float
        Relative change of the state at each iteration.
    strategy : str
        The update strategy.
    """

    pressure_drop_Pa: float
    state_m: FloatArray
    fluids: list[FluidSolution]
    rigid: list[FluidSolution]
    iterations: int
    residuals: list[float] = field(default_factory=list)
    strategy: str = "aitken"

    @property
    def flow_rate_m3_s(self) -> float:
        """Total flow rate (m³/s): the sum of the strips'."""
        return float(sum(f.flow_rate_m3_s for f in self.fluids))

    @property
    def rigid_flow_rate_m3_s(self) -> float:
        """Total flow rate of the rigid tube (m³/s)."""
        return float(sum(f.flow_rate_m3_s for f in self.rigid))

    @property
    def pressure_Pa(self) -> FloatArray:
        """Stacked wall pressures (Pa) (n·m,)."""
        return np.concatenate([f.pressure_Pa for f in self.fluids])


def _strip_flows(wall: StripWall, fluid: FluidModel, state: FloatArray, dp: float, ps: float,
                 k: int, residuals: list[float]) -> list[FluidSolution]:
    out = []
    for j, ch in enumerate(wall.strip_channels(state)):
        if np.any(ch.h_m <= 0):
            i = int(np.argmin(ch.h_m))
            raise ClosureError(f"closure at Δp = {dp:.6g} Pa: strip {j} (z = "
                               f"{wall.strip_centres_m[j]:.6g} m) reached the opposite wall at "
                               f"x = {ch.x_m[i]:.6g} m in iteration {k}", dp, k, residuals,
                               float(ch.x_m[i]))
        try:
            out.append(fluid.solve(ch, dp, ps))
        except (RuntimeError, ValueError, ArithmeticError) as err:
            raise FluidModelError(f"the {fluid.name} model failed at Δp = {dp:.6g} Pa on strip "
                                  f"{j} (z = {wall.strip_centres_m[j]:.6g} m) in coupling "
                                  f"iteration {k}: {type(err).__name__}: {err}", dp, k,
                                  residuals) from err
    return out


def rigid_strip_flows(wall: StripWall, fluid: FluidModel, dp: float, ps: float
                      ) -> list[FluidSolution]:
    """Each strip's flow through the rigid tube (the wall at rest) at ``dp`` (Pa), outlet
    pressure ``ps`` (Pa); :class:`~airwayfsi.errors.FluidModelError` where the fluid model
    fails, naming the strip."""
    return _strip_flows(wall, fluid, np.zeros(wall.state_size), dp, ps, 0, [])


def strip_jacobian_operator(wall: StripWall, fluid: FluidModel, state: FloatArray, dp: float,
                            ps: float) -> LinearOperator:
    """``∂r/∂d = −C·blockdiag(∂p_j/∂h_j) − I`` as a matrix-free operator (n·m, n·m): each
    product one solve of the solid (:meth:`StripWall.linear_response`), for Newton–Krylov
    where the compliance matrix is not built."""
    pj = sp.block_diag([sp.csr_matrix(fluid.pressure_jacobian(ch, dp, ps))
                        for ch in wall.strip_channels(state)], format="csr")

    def product(v: FloatArray) -> FloatArray:
        return -wall.linear_response(pj @ v) - v

    n = wall.state_size
    return LinearOperator((n, n), matvec=product, dtype=float)


def strip_jacobian(wall: StripWall, fluid: FluidModel, state: FloatArray, dp: float,
                   ps: float) -> FloatArray:
    """``∂r/∂d = −C·blockdiag(∂p_j/∂h_j) − I`` (n·m, n·m) of the residual ``r = C p − d``."""
    if wall.compliance is None:
        raise ValueError("the dense Jacobian needs the strips' compliance operator "
                         "(coupling.operator = 'compliance' or 'auto'); without it use "
                         "strip_jacobian_operator")
    blocks = [np.asarray(sp.csr_matrix(fluid.pressure_jacobian(ch, dp, ps)).toarray())
              for ch in wall.strip_channels(state)]
    m = wall.x_m.size
    jac = np.zeros(wall.compliance_shape)
    for j, b in enumerate(blocks):
        jac[:, j * m:(j + 1) * m] = -wall.compliance[:, j * m:(j + 1) * m] @ b
    return jac - np.eye(jac.shape[0])


def solve_strips(wall: StripWall, fluid: FluidModel, pressure_drop_Pa: float,
                 outlet_pressure_Pa: float = 0.0, settings: CouplingSettings | None = None,
                 relaxation: Relaxation | None = None,
                 initial_state_m: FloatArray | None = None) -> StripSolution:
    """The strips' coupled steady state at ``Δp`` (module docstring), from rest or from
    ``initial_state_m`` (a stacked state, e.g. the previous point of a sweep).

    Converged when the relative change of the stacked state is below
    ``settings.tolerance_displacement`` and the total flow rate on the updated wall differs
    from the iterate's by less than ``settings.tolerance_flow_rate``.

    Raises
    ------
    ConvergenceError
        Not converged in ``settings.max_iterations`` (the message gives the residuals).
    ClosureError
        A strip's gap reaches zero (contact is not modelled for the strips).
    FluidModelError
        A strip's fluid model fails (the strip and iteration are named).
    """
    settings = settings or CouplingSettings()
    relax = relaxation if relaxation is not None else AitkenRelaxation()
    relax.reset()
    dp, ps = float(pressure_drop_Pa), float(outlet_pressure_Pa)
    n = wall.state_size
    z = np.zeros(n)
    residuals: list[float] = []
    rigid = _strip_flows(wall, fluid, z, dp, ps, 0, residuals)
    h_rest_min = float(np.min(wall.h_rest_m))
    flows = rigid
    if initial_state_m is not None:
        z = np.array(initial_state_m, dtype=float)
        if z.shape != (n,):
            raise ValueError(f"initial_state_m must have shape ({n},), got {z.shape}")
        if float(np.min(wall.h_rest_m - z)) < settings.gap_keep_fraction * h_rest_min:
            z = np.zeros(n)  # a start that nearly closes the gap: start from rest
        else:
            flows = _strip_flows(wall, fluid, z, dp, ps, 0, residuals)

    def total(fl: list[FluidSolution]) -> float:
        return float(sum(f.flow_rate_m3_s for f in fl))

    for k in range(1, settings.max_iterations + 1):
        p = np.concatenate([f.pressure_Pa for f in flows]) - wall.tissue_pressure_Pa
        z_new = wall.displacement(p)
        r = z_new - z
        res = float(np.linalg.norm(r) / max(np.linalg.norm(z_new),
                                            settings.absolute_displacement_m * np.sqrt(n)))
        residuals.append(res)
        if res < settings.tolerance_displacement:
            final = _strip_flows(wall, fluid, z_new, dp, ps, k, residuals)
            phi, phi_new = total(flows), total(final)
            if abs(phi_new - phi) <= settings.tolerance_flow_rate * abs(phi_new):
                return StripSolution(dp, z_new, final, rigid, k, residuals, relax.name)
        z_at = z

        def jacobian(z_at: FloatArray = z_at) -> FloatArray | LinearOperator:
            if wall.compliance is None:  # Newton–Krylov: a solve per product
                return strip_jacobian_operator(wall, fluid, z_at, dp, ps)
            return strip_jacobian(wall, fluid, z_at, dp, ps)

        proposed = relax.update(z, r, jacobian)
        floor = settings.gap_keep_fraction * float(np.min(wall.h_rest_m - z))
        alpha = 1.0
        for _ in range(settings.max_step_halvings):
            if float(np.min(wall.h_rest_m - (z + alpha * (proposed - z)))) >= floor:
                break
            alpha *= 0.5
        else:
            alpha = 0.0
        if alpha < 1.0:
            relax.step_taken(alpha)
        z = z + alpha * (proposed - z)
        h_min = float(np.min(wall.h_rest_m - z))
        if alpha == 0.0 or h_min < settings.closure_gap_fraction * h_rest_min:
            raise ClosureError(f"closure at Δp = {dp:.6g} Pa: the strips' iterations drive the "
                               f"gap to {h_min:.3g} m (rest {h_rest_min:.3g} m) after {k} "
                               "iterations: no open steady state", dp, k, residuals, 0.0)
        flows = _strip_flows(wall, fluid, z, dp, ps, k, residuals)
    raise ConvergenceError(f"the strips' coupling did not converge at Δp = {dp:.6g} Pa in "
                           f"{settings.max_iterations} iterations: relative state change "
                           f"{residuals[-1]:.3g} (tolerance {settings.tolerance_displacement:.3g})",
                           dp, settings.max_iterations, residuals)
