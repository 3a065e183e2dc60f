r"""Steady 2D incompressible Navier–Stokes flow in a rigid channel: a reference solver.

This is the independent check of the reduced fluid models (Bernoulli, RNS/P): the full steady
Navier–Stokes equations in the channel between the walls ``y = F1(x)`` (lower) and
``y = F2(x)`` (upper), with a given volume flow rate, solved with Taylor–Hood finite elements
(scikit-fem) and Newton's method with continuation in the Reynolds number. It is meant for
rigid-geometry validation runs (seconds to a minute), not for the FSI loop.

Equations
---------
With the reference gap ``h0 = F2(x0) − F1(x0)`` (first station), the flow per unit span
``q = Q/w``, the bulk velocity ``U0 = q/h0`` and ``Re = U0 h0/ν = q/ν`` (the Reynolds number
of :mod:`airwayfsi.fluid.rnsp`), lengths are scaled by h0, velocities by U0 and pressure by
``ρU0²``; then

.. math::

    (\mathbf u\cdot\nabla)\mathbf u + \nabla p - \frac{1}{Re}\Delta\mathbf u = 0, \qquad
    \nabla\cdot\mathbf u = 0 \quad\text{in } \Omega,

    \mathbf u = 0 \text{ on the walls}, \qquad
    \mathbf u = \bigl(6\eta(1-\eta),\,0\bigr) \text{ at the inlet}, \qquad
    \frac{1}{Re}\,\partial_n\mathbf u - p\,\mathbf n = 0 \text{ at the outlet},

with ``η = (y − F1)/(F2 − F1)``. The weak form uses the gradient form of the viscous term,
``(1/Re)∫∇u:∇v``, so the natural ("do-nothing") outlet condition is the one above, which
fully developed Poiseuille flow satisfies exactly; it also fixes the pressure level
(p = 0 at the outlet for Poiseuille outflow), so no pressure gauge is imposed.

Domain and boundary conditions
------------------------------
The walls are interpolated from the tables (``wall_interpolation``: a cubic spline with
zero end slopes, or PCHIP) and extended with straight walls by ``inlet_length_m`` upstream
of the first station and ``outlet_length_m`` downstream of the last one. The inlet profile is
the fully developed parabola of the first-station gap, which is exact if the upstream duct is
long and straight (so start the table a few gaps upstream of any constriction, where the
walls are straight: NS, unlike RNS/P, has upstream influence, and the first-station gap is
also the reference length h0 of the scales). The do-nothing outlet is exact for Poiseuille
outflow and a good approximation once the flow has nearly recovered (the defaults put the
outlet at least ``max(10, Re/20)`` gaps downstream of the last station; a separated jet needs more).

Discretisation
--------------
* Mesh: a structured mapped mesh. A tensor grid of the computational rectangle
  ``(x, η) ∈ [x_in, x_out] × [0, 1]`` is cut into triangles, and every node (vertices and edge
  midpoints) is mapped by ``y = F1(x) + η (F2(x) − F1(x))``: quadratic isoparametric
  triangles (``MeshTri2``), so the walls are represented to O(Δx³). Streamwise cells have
  the length ``mesh_size·h_min`` over the curved part of the walls (h_min: the smallest gap)
  and grow linearly with the distance from it (by 0.25·mesh_size·(distance)) up to
  ``4·mesh_size·h_min`` (a straight channel gets ``4·mesh_size·h_min`` everywhere); the η
  grid has ``cells_across`` cells, tanh-clustered to both walls (``wall_clustering``).
  Refining ``mesh_size`` and ``cells_across`` gives a smooth family of meshes (the spacing
  functions are fixed).
* Elements: Taylor–Hood P2/P1 (continuous quadratic velocity, linear pressure); quadrature
  of order 5 (the convection term is integrated exactly on straight-sided cells).
* Newton's method on the discrete equations, with the exact Jacobian
  ``(1/Re)∇δu:∇v + ((∇δu)u + (∇u)δu)·v − δp ∇·v − q ∇·δu`` (in scikit-fem:
  ``mul(grad(du), u) + mul(grad(u), du)``; ``dot(grad(du), u)`` would be ``(∇δu)ᵀu``, a
  gradient-like term that silently yields Stokes-like flow). Each linear system is solved with
  SuperLU. A Newton step is damped so that ``max|δu| ≤ 2 U0``. An iterate is accepted when the
  *undamped* update satisfies ``max|δu| ≤ newton_tol·max(1, max|u|)`` and
  ``max|δp| ≤ newton_tol·max(1, max|p|)`` (scaled units; the convergence is quadratic, so the
  error of the accepted iterate is far below the tolerance).
* Continuation in Re: the first step starts from the Stokes solution at the first Reynolds
  number, every further step from the linear extrapolation of the two previous solutions. If
  Newton fails at a step, the step is halved (up to ``max_step_halvings`` times in a row);
  then :class:`NavierStokesConvergenceError` is raised. No unconverged result is returned.

Outputs (SI)
------------
At the wall points ``(x_m, F1(x_m))`` and ``(x_m, F2(x_m))`` of the given stations:

* wall pressures ``pressure_lower_Pa``, ``pressure_upper_Pa`` and their mean ``pressure_Pa``,
  all relative to the mean of the two wall pressures at the first station
  (``pressure_Pa[0] == 0``, as in RNS/P);
* wall shear stress, the tangential traction of the fluid on each wall,
  ``τ = μ t·(∇u + ∇uᵀ)·n`` with t the wall tangent pointing downstream and n the wall normal
  pointing into the fluid. It is positive for attached forward flow on both walls
  (``τ_lower = μ ∂u/∂y``, ``τ_upper = −μ ∂u/∂y`` on flat walls), the convention of
  :mod:`airwayfsi.fluid.rnsp`. It is the FE gradient evaluated on the (isoparametric) wall;
* separation / reattachment points: sign changes of τ between stations, interpolated linearly
  (so they are resolved to the spacing of the stations);
* the fields: the mesh (metres), the P2 velocity (m/s) and the P1 pressure (Pa, same gauge)
  degree-of-freedom vectors, and :meth:`NavierStokesResult.point_data` for VTU output with
  ``result.mesh.save("flow.vtu", point_data=result.point_data())``.

Pressure-driven flow
--------------------
The solver takes the flow rate. :func:`solve_navier_stokes_pressure_drop` finds the flow rate
of a prescribed pressure drop by a safeguarded secant iteration on ln Δp(ln Q), re-using one
mesh and warm-starting every solve from the nearest flow rate already solved; it costs about
3–6 flow solves.

Accuracy and cost (measured, 2 shared cores)
--------------------------------------------
* Straight channel: Poiseuille flow lies in the discrete space, so pressure gradient, profile
  and wall shear are exact to round-off (≈ 1e-14 relative).
* Smooth constriction (gap 0.7, λ = h0, Re = 100): the downstream pressure converges with a
  fitted order ≈ 4 under refinement of ``(mesh_size, cells_across)``, the throat wall shear
  with order ≈ 2–3; pointwise wall pressure in a strongly curved region is the P1 pressure
  (O(Δx²), not monotone in the mesh).
* Slender bump of the RNSP notes §5.4 (gap 0.5, λ = 2.5 h0): ``mesh_size=0.2,
  cells_across=10`` (21k unknowns, 3 s at Re = 100, 10 s at Re = 400) gives p(0), p(10),
  p(20) within 0.02 % of a 260k-unknown mesh and within 0.1 % of the notes' NS values;
  separation/reattachment at Re = 400: 1.72 / 6.31 h0.
* The default mesh (``mesh_size=0.1, cells_across=16``) of that case has ≈ 65k unknowns and
  takes 1.5–3 s per Newton iteration with 4–5 iterations per continuation step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline, PchipInterpolator
from skfem import (
    Basis,
    BilinearForm,
    ElementTriP1,
    ElementTriP2,
    ElementVector,
    MeshTri1,
    MeshTri2,
    asm,
    condense,
)
from skfem.helpers import ddot, div, dot, grad, mul

from ..._types import FloatArray
from ...constants import AIR_DENSITY_KG_M3, AIR_VISCOSITY_PA_S
from ...errors import FluidSolveError
from .._checks import channel_walls as _geometry
from .._checks import int_in as _int_in
from .._checks import nonnegative_float as _nonnegative_float
from .._checks import positive_float as _positive_float
from .._checks import readonly as _readonly
from .._checks import zero_crossings as _zero_crossings
from .._flow_rate import bernoulli_poiseuille_flow_rate, flow_rate_for_pressure_drop
from .._scales import ChannelFlowScales

WallInterpolation = Literal["cubic", "pchip"]

_INTORDER = 5
_SLOPE_TOL = 1e-3  # |F'| above which a wall counts as curved/sloped (mesh refinement zone)
_GROWTH = 0.25  # streamwise cell length grows by _GROWTH·mesh_size per unit distance
_CAP = 4.0  # ... up to _CAP·mesh_size·h_min
_MAX_VELOCITY_STEP = 2.0  # Newton damping: max|δu| ≤ this (scaled)
_MAX_CELLS = 2_000_000

__all__ = [
    "NavierStokesBracketError",
    "NavierStokesConvergenceError",
    "NavierStokesResult",
    "WallInterpolation",
    "solve_navier_stokes",
    "solve_navier_stokes_pressure_drop",
]


class NavierStokesConvergenceError(FluidSolveError):
    """Newton's method failed at a step of the Reynolds-number continuation.

    Attributes
    ----------
    reynolds_number : float
        Reynolds number of the failing continuation step.
    step : int
        Index of the failing continuation step (0 = first Reynolds number tried).
    iterations : int
        Newton iterations done at that step.
    residual : float
        Max-norm of the discrete residual (scaled units) at the last iterate.
    last_update : float
        Max-norm of the last undamped Newton update of the scaled velocity.
    """

    def __init__(
        self,
        reynolds_number: float,
        step: int,
        iterations: int,
        residual: float,
        last_update: float,
        reason: str = "Newton iteration did not converge",
    ) -> None:
        self.reynolds_number = float(reynolds_number)
        self.step = int(step)
        self.iterations = int(iterations)
        self.residual = float(residual)
        self.last_update = float(last_update)
        super().__init__(
            f"Navier-Stokes Newton iteration failed at Re = {reynolds_number:.6g} "
            f"(continuation step {step}): {reason}; residual {residual:.3e}, "
            f"last update max|du| {last_update:.3e}, after {iterations} iterations"
        )


class NavierStokesBracketError(FluidSolveError):
    """The flow-rate root find did not reach the requested pressure drop."""


# ----------------------------------------------------------------------------------------
# Result
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class NavierStokesResult(ChannelFlowScales):
    """Steady Navier–Stokes solution in a rigid channel (SI units).

    Attributes
    ----------
    x_m : (n,) array
        Wall stations (m), as given.
    y_lower_m, y_upper_m : (n,) arrays
        Wall positions F1, F2 (m) at the stations, as given.
    pressure_Pa : (n,) array
        Mean of the two wall pressures, relative to its value at the first station (Pa);
        ``pressure_Pa[0] == 0``. Comparable with ``RNSPResult.pressure_Pa``.
    pressure_lower_Pa, pressure_upper_Pa : (n,) arrays
        Pressure on the lower / upper wall (Pa), same gauge as ``pressure_Pa``.
    tau_lower_Pa, tau_upper_Pa : (n,) arrays
        Wall shear stress of the fluid on the lower / upper wall (Pa), positive downstream for
        attached forward flow on both walls: ``τ = μ t·(∇u + ∇uᵀ)·n`` (t: downstream wall
        tangent, n: normal into the fluid).
    separation_x_m, reattachment_x_m : float or None
        First downstream zero crossing of ``min(τ_lower, τ_upper)`` from > 0 to ≤ 0, and the
        next crossing back to > 0 (m), interpolated linearly between stations; None if absent.
    separation_lower_x_m, reattachment_lower_x_m, separation_upper_x_m, reattachment_upper_x_m
        The same for each wall separately (m or None).
    reynolds_number : float
        ``Re = q/ν = Q/(w ν)``.
    flow_rate_m3_s, width_m, density_kg_m3, viscosity_Pa_s : float
        The physical parameters of the solve.
    x_inlet_m, x_outlet_m : float
        Streamwise positions of the inlet (Poiseuille profile) and outlet (do-nothing) (m).
    reynolds_steps : tuple of float
        The Reynolds numbers of the converged continuation steps, the last being
        ``reynolds_number`` (for a pressure-driven solve: those of the last warm-started
        continuation).
    newton_iterations : tuple of int
        Newton iterations of each converged continuation step.
    mesh : skfem.MeshTri2
        The quadratic triangular mesh (coordinates in m).
    velocity_m_s : (n_u,) array
        Velocity degrees of freedom (m/s) of ``ElementVector(ElementTriP2())`` on ``mesh``
        (see :meth:`velocity_basis`).
    pressure_field_Pa : (n_p,) array
        Pressure degrees of freedom (Pa) of ``ElementTriP1()`` on ``mesh``, same gauge as
        ``pressure_Pa`` (see :meth:`pressure_basis`).
    x_nodes_m : (nx + 1,) array
        Streamwise positions of the mesh columns (m).
    eta_nodes : (ny + 1,) array
        Normalised cross-channel coordinates ``η = (y − F1)/(F2 − F1)`` of the mesh rows.
    """

    x_m: FloatArray
    y_lower_m: FloatArray
    y_upper_m: FloatArray
    pressure_Pa: FloatArray
    pressure_lower_Pa: FloatArray
    pressure_upper_Pa: FloatArray
    tau_lower_Pa: FloatArray
    tau_upper_Pa: FloatArray
    separation_x_m: float | None
    reattachment_x_m: float | None
    separation_lower_x_m: float | None
    reattachment_lower_x_m: float | None
    separation_upper_x_m: float | None
    reattachment_upper_x_m: float | None
    reynolds_number: float
    flow_rate_m3_s: float
    width_m: float
    density_kg_m3: float
    viscosity_Pa_s: float
    x_inlet_m: float
    x_outlet_m: float
    reynolds_steps: tuple[float, ...]
    newton_iterations: tuple[int, ...]
    mesh: Any = field(repr=False)
    velocity_m_s: FloatArray = field(repr=False)
    pressure_field_Pa: FloatArray = field(repr=False)
    x_nodes_m: FloatArray = field(repr=False)
    eta_nodes: FloatArray = field(repr=False)
    _evaluator: Any = field(repr=False, compare=False)

    # --- scales -------------------------------------------------------------------------
    @property
    def pressure_drop_Pa(self) -> float:
        """``p(x0) − p(x_end)`` from the mean wall pressure (Pa)."""
        return float(-self.pressure_Pa[-1])

    @property
    def n_dofs(self) -> int:
        """Number of unknowns (velocity and pressure degrees of freedom)."""
        return int(self.velocity_m_s.size + self.pressure_field_Pa.size)

    # --- fields -------------------------------------------------------------------------
    def velocity_basis(self) -> Basis:
        """The scikit-fem basis of ``velocity_m_s`` (vector P2 on ``mesh``)."""
        return Basis(self.mesh, ElementVector(ElementTriP2()), intorder=_INTORDER)

    def pressure_basis(self) -> Basis:
        """The scikit-fem basis of ``pressure_field_Pa`` (P1 on ``mesh``)."""
        return Basis(self.mesh, ElementTriP1(), intorder=_INTORDER)

    def point_data(self) -> dict[str, FloatArray]:
        """Nodal fields on all mesh nodes (vertices, then edge midpoints), for VTU output.

        Returns
        -------
        dict
            ``"velocity_m_s"``: (n_nodes, 2) array; ``"pressure_Pa"``: (n_nodes,) array (the
            P1 pressure at the edge midpoints is the mean of the edge's end values). Use
            ``result.mesh.save("flow.vtu", point_data=result.point_data())``.
        """
        ev: _Evaluator = self._evaluator
        u = self.velocity_m_s
        ux = np.concatenate([u[ev.nodal_dofs[0]], u[ev.facet_dofs[0]]])
        uy = np.concatenate([u[ev.nodal_dofs[1]], u[ev.facet_dofs[1]]])
        p = self.pressure_field_Pa
        pm = 0.5 * (p[ev.facets[0]] + p[ev.facets[1]])
        return {
            "velocity_m_s": np.column_stack([ux, uy]),
            "pressure_Pa": np.concatenate([p, pm]),
        }

    def profile_at(self, x_m: float, n_points: int = 101) -> tuple[FloatArray, FloatArray]:
        """Velocity profile across the channel at one streamwise position.

        The points are ``η = 0 … 1`` (uniform) in the mapped coordinates of the mesh; their
        physical positions are those of the isoparametric mesh (within O(Δx³) of the walls).

        Parameters
        ----------
        x_m : float
            Position (m), within ``[x_inlet_m, x_outlet_m]``.
        n_points : int
            Number of points across, ≥ 2.

        Returns
        -------
        y_m : (n_points,) array
            Positions (m) from the lower to the upper wall.
        velocity_m_s : (n_points, 2) array
            Velocity components (u, v) (m/s).
        """
        x = float(x_m)
        if not (self.x_inlet_m <= x <= self.x_outlet_m):
            raise ValueError(
                f"x_m must lie in [{self.x_inlet_m!r}, {self.x_outlet_m!r}] m, got {x!r}"
            )
        if isinstance(n_points, bool) or not isinstance(n_points, int | np.integer):
            raise ValueError(f"n_points must be an integer >= 2, got {n_points!r}")
        if n_points < 2:
            raise ValueError(f"n_points must be an integer >= 2, got {n_points!r}")
        ev: _Evaluator = self._evaluator
        eta = np.linspace(0.0, 1.0, int(n_points))
        xs = np.full_like(eta, x / ev.h0)
        loc = ev.locate(xs, eta)
        phys = ev.physical_points(loc) * ev.h0
        uval, _ = ev.velocity(loc, self.velocity_m_s)
        return phys[1], uval.T


# ----------------------------------------------------------------------------------------
# Geometry
# ----------------------------------------------------------------------------------------
class _Walls:
    """Scaled walls F̄1, F̄2 (lengths / h0), interpolated and extended with straight walls."""

    def __init__(self, x: FloatArray, yl: FloatArray, yu: FloatArray, h0: float, kind: str) -> None:
        self.x0 = float(x[0] / h0)
        self.x1 = float(x[-1] / h0)
        xs = x / h0
        self._f: list[Any] = []
        for y in (yl / h0, yu / h0):
            if kind == "cubic":
                self._f.append(CubicSpline(xs, y, bc_type="clamped"))
            else:
                self._f.append(PchipInterpolator(xs, y))

    def _clip(self, x: FloatArray) -> FloatArray:
        return np.clip(x, self.x0, self.x1)

    def lower(self, x: FloatArray) -> FloatArray:
        return np.asarray(self._f[0](self._clip(x)), dtype=float)

    def upper(self, x: FloatArray) -> FloatArray:
        return np.asarray(self._f[1](self._clip(x)), dtype=float)

    def slopes(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        inside = (x >= self.x0) & (x <= self.x1)
        xc = self._clip(x)
        s1 = np.where(inside, self._f[0](xc, 1), 0.0)
        s2 = np.where(inside, self._f[1](xc, 1), 0.0)
        return np.asarray(s1, dtype=float), np.asarray(s2, dtype=float)


def _x_nodes(
    walls: _Walls, x_in: float, x_out: float, mesh_size: float, h_min: float
) -> FloatArray:
    """Streamwise mesh columns (scaled): fine on the curved part, graded outside it."""
    n_fine = 20001
    xs = np.linspace(x_in, x_out, n_fine)
    xt = np.linspace(walls.x0, walls.x1, 4001)
    s1, s2 = walls.slopes(xt)
    curved = np.maximum(np.abs(s1), np.abs(s2)) > _SLOPE_TOL
    if np.any(curved):
        a, b = float(xt[curved][0]), float(xt[curved][-1])
        dist = np.maximum(np.maximum(a - xs, xs - b), 0.0)
        g = np.minimum(h_min + _GROWTH * dist, _CAP * h_min)
    else:
        g = np.full_like(xs, _CAP * h_min)
    inv = 1.0 / (mesh_size * g)
    s = np.concatenate(([0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(xs))))
    n = max(int(math.ceil(s[-1] - 1e-9)), 4)
    if n > _MAX_CELLS:
        raise ValueError(f"mesh_size {mesh_size!r} gives too many streamwise cells ({n})")
    nodes = np.interp(np.linspace(0.0, s[-1], n + 1), s, xs)
    nodes[0], nodes[-1] = x_in, x_out
    return nodes


def _eta_nodes(cells_across: int, clustering: float) -> FloatArray:
    z = np.linspace(0.0, 1.0, cells_across + 1)
    if clustering > 0.0:
        eta = 0.5 * (1.0 + np.tanh(clustering * (2.0 * z - 1.0)) / np.tanh(clustering))
    else:
        eta = z
    eta[0], eta[-1] = 0.0, 1.0
    return eta


# ----------------------------------------------------------------------------------------
# Discrete problem
# ----------------------------------------------------------------------------------------
@BilinearForm
def _laplace(u: Any, v: Any, w: Any) -> Any:
    return ddot(grad(u), grad(v))


@BilinearForm
def _divergence(u: Any, q: Any, w: Any) -> Any:
    return q * div(u)


@BilinearForm
def _convection_jacobian(u: Any, v: Any, w: Any) -> Any:
    # (u0·∇)δu + (δu·∇)u0 ; grad(u)[i, j] = ∂u_i/∂x_j, so mul(grad(u), u0) = (u0·∇)u.
    return dot(mul(grad(u), w["u0"]) + mul(grad(w["u0"]), u), v)


@dataclass(frozen=True)
class _Location:
    cells: NDArray[np.int64]
    ref: FloatArray  # (2, npts, 1) reference coordinates


@dataclass
class _Evaluator:
    """Point evaluation on the structured mapped mesh via computational coordinates."""

    h0: float
    x_nodes: FloatArray  # scaled
    eta_nodes: FloatArray
    basis_u: Any
    basis_p: Any
    nodal_dofs: NDArray[np.int64] = field(init=False)
    facet_dofs: NDArray[np.int64] = field(init=False)
    facets: NDArray[np.int64] = field(init=False)

    def __post_init__(self) -> None:
        self.nodal_dofs = np.asarray(self.basis_u.nodal_dofs)
        self.facet_dofs = np.asarray(self.basis_u.facet_dofs)
        self.facets = np.asarray(self.basis_u.mesh.facets)

    def locate(self, x: FloatArray, eta: FloatArray) -> _Location:
        nx, ny = self.x_nodes.size - 1, self.eta_nodes.size - 1
        i = np.clip(np.searchsorted(self.x_nodes, x, side="right") - 1, 0, nx - 1)
        j = np.clip(np.searchsorted(self.eta_nodes, eta, side="right") - 1, 0, ny - 1)
        s = (x - self.x_nodes[i]) / (self.x_nodes[i + 1] - self.x_nodes[i])
        t = (eta - self.eta_nodes[j]) / (self.eta_nodes[j + 1] - self.eta_nodes[j])
        s, t = np.clip(s, 0.0, 1.0), np.clip(t, 0.0, 1.0)
        lower = s >= t  # triangle (i,j),(i+1,j),(i+1,j+1)
        q = i * ny + j
        cells = np.where(lower, 2 * q, 2 * q + 1).astype(np.int64)
        xr = np.where(lower, s - t, s)
        yr = np.where(lower, t, t - s)
        return _Location(cells, np.stack([xr, yr])[:, :, None])

    def physical_points(self, loc: _Location) -> FloatArray:
        """Scaled physical coordinates (2, npts) of located points."""
        out = self.basis_u.mapping.F(loc.ref, tind=loc.cells)
        return np.asarray(out)[:, :, 0]

    def _eval(self, basis: Any, loc: _Location, dofs: FloatArray) -> tuple[Any, Any]:
        val = None
        gr = None
        edofs = basis.element_dofs[:, loc.cells]
        for k in range(basis.Nbfun):
            f = basis.elem.gbasis(basis.mapping, loc.ref, k, tind=loc.cells)[0]
            c = dofs[edofs[k]][:, None]
            v, g = np.asarray(f) * c, np.asarray(f.grad) * c
            val = v if val is None else val + v
            gr = g if gr is None else gr + g
        assert val is not None and gr is not None
        return val[..., 0], gr[..., 0]

    def velocity(self, loc: _Location, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Velocity (2, npts) and its gradient (2, 2, npts), ``grad[i, j] = ∂u_i/∂x_j``."""
        v, g = self._eval(self.basis_u, loc, u)
        return np.asarray(v), np.asarray(g)

    def pressure(self, loc: _Location, p: FloatArray) -> FloatArray:
        v, _ = self._eval(self.basis_p, loc, p)
        return np.asarray(v)


class _Problem:
    """Taylor–Hood discretisation of the scaled steady NS equations on a mapped mesh."""

    def __init__(self, walls: _Walls, x_nodes: FloatArray, eta_nodes: FloatArray) -> None:
        self.walls = walls
        nx, ny = x_nodes.size - 1, eta_nodes.size - 1
        xg, eg = np.meshgrid(x_nodes, eta_nodes, indexing="ij")
        p = np.vstack([xg.ravel(), eg.ravel()])
        ig, jg = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        ii, jj = ig.ravel(), jg.ravel()

        def node(i: NDArray[np.int64], j: NDArray[np.int64]) -> NDArray[np.int64]:
            return i * (ny + 1) + j

        t = np.empty((3, 2 * nx * ny), dtype=np.int64)
        t[:, 0::2] = np.vstack([node(ii, jj), node(ii + 1, jj), node(ii + 1, jj + 1)])
        t[:, 1::2] = np.vstack([node(ii, jj), node(ii + 1, jj + 1), node(ii, jj + 1)])
        m1 = MeshTri1(p, t, sort_t=False)
        bf = m1.boundary_facets()
        mid = m1.p[:, m1.facets[:, bf]].mean(axis=1)
        tol = 1e-12 * max(1.0, abs(x_nodes[0]), abs(x_nodes[-1]))
        f_in = bf[np.abs(mid[0] - x_nodes[0]) < tol]
        f_wall = bf[(mid[1] < 1e-12) | (mid[1] > 1.0 - 1e-12)]
        m2 = MeshTri2.from_mesh(m1)
        d = np.array(m2.doflocs, dtype=float)
        xc, ec = d[0].copy(), d[1].copy()
        f1, f2 = walls.lower(xc), walls.upper(xc)
        d[1] = f1 + ec * (f2 - f1)
        self.mesh = replace(m2, doflocs=d)
        self.x_nodes, self.eta_nodes = x_nodes, eta_nodes
        self.basis_u = Basis(self.mesh, ElementVector(ElementTriP2()), intorder=_INTORDER)
        self.basis_p = self.basis_u.with_element(ElementTriP1())
        self.nu, self.np_ = self.basis_u.N, self.basis_p.N
        self.A = asm(_laplace, self.basis_u).tocsr()
        self.B = asm(_divergence, self.basis_u, self.basis_p).tocsr()
        d_in = self.basis_u.get_dofs(f_in)
        d_wall = self.basis_u.get_dofs(f_wall)
        self.D = np.unique(np.concatenate([d_in.all(), d_wall.all()]))
        # Dirichlet values: Poiseuille 6η(1−η) (unit flux on the unit inlet gap), 0 elsewhere.
        x_bc = np.zeros(self.nu + self.np_)
        dx_in = d_in.all("u^1")
        # η of inlet dofs (the inlet walls are straight, at the first-station positions).
        yl0 = float(walls.lower(np.array([walls.x0]))[0])
        yu0 = float(walls.upper(np.array([walls.x0]))[0])
        eta_in = (self.basis_u.doflocs[1, dx_in] - yl0) / (yu0 - yl0)
        x_bc[dx_in] = 6.0 * eta_in * (1.0 - eta_in) / (yu0 - yl0)
        self.x_bc = x_bc
        self.interior = np.setdiff1d(np.arange(self.nu + self.np_), self.D)
        self.evaluator = _Evaluator(1.0, x_nodes, eta_nodes, self.basis_u, self.basis_p)

    def _solve(self, J: Any, rhs: FloatArray) -> FloatArray:
        """Solve J δ = rhs with δ = 0 on the Dirichlet dofs."""
        Ai, bi, _, idx = condense(J, rhs, D=self.D)
        lu = spla.splu(sp.csc_matrix(Ai), permc_spec="COLAMD")
        out = np.zeros(self.nu + self.np_)
        out[idx] = lu.solve(bi)
        return out

    def stokes(self, re: float) -> FloatArray:
        J = sp.bmat([[self.A / re, -self.B.T], [-self.B, None]], format="csr")
        x = self.x_bc.copy()
        return x + self._solve(J, -(J @ x))

    def residual_and_jacobian(self, x: FloatArray, re: float) -> tuple[FloatArray, Any]:
        u, p = x[: self.nu], x[self.nu :]
        K = asm(_convection_jacobian, self.basis_u, u0=self.basis_u.interpolate(u)).tocsr()
        # K(u) u = 2 ∫((∇u)u)·v, so the convective residual is K u / 2.
        r = np.concatenate([self.A @ u / re + 0.5 * (K @ u) - self.B.T @ p, -(self.B @ u)])
        J = sp.bmat([[self.A / re + K, -self.B.T], [-self.B, None]], format="csr")
        return r, J

    def newton(
        self, x0: FloatArray, re: float, tol: float, max_iter: int
    ) -> tuple[FloatArray | None, int, float, float, str]:
        x = x0.copy()
        x[self.D] = self.x_bc[self.D]
        resid, du_max = math.inf, math.inf
        for it in range(1, max_iter + 1):
            r, J = self.residual_and_jacobian(x, re)
            resid = float(np.max(np.abs(r[self.interior])))
            if not math.isfinite(resid):
                return None, it, resid, du_max, "non-finite residual"
            try:
                dx = self._solve(J, -r)
            except RuntimeError:
                return None, it, resid, du_max, "singular Jacobian"
            if not np.all(np.isfinite(dx)):
                return None, it, resid, du_max, "non-finite Newton update"
            du_max = float(np.max(np.abs(dx[: self.nu])))
            dp_max = float(np.max(np.abs(dx[self.nu :])))
            u_max = float(np.max(np.abs(x[: self.nu])))
            p_max = float(np.max(np.abs(x[self.nu :])))
            damp = min(1.0, _MAX_VELOCITY_STEP / du_max) if du_max > 0.0 else 1.0
            x = x + damp * dx
            if damp == 1.0 and du_max <= tol * max(1.0, u_max) and dp_max <= tol * max(1.0, p_max):
                return x, it, resid, du_max, ""
        return None, max_iter, resid, du_max, "Newton iteration did not converge"


def _continuation(
    problem: _Problem,
    re_target: float,
    steps: list[float],
    tol: float,
    max_iter: int,
    max_halvings: int,
    start: list[tuple[float, FloatArray]] | None = None,
) -> tuple[FloatArray, list[float], list[int]]:
    """Newton with continuation in Re through ``steps`` to ``re_target``.

    ``start`` holds up to two converged ``(Re, solution)`` pairs to continue from (the
    predictor extrapolates linearly from the last two). Returns the solution at
    ``re_target``, the Reynolds numbers of the converged steps and their Newton iterations.
    """
    pending = [*steps, re_target]
    states: list[tuple[float, FloatArray]] = list(start or [])
    done_re: list[float] = []
    done_it: list[int] = []
    halvings = 0
    step = 0
    while pending:
        re = pending[0]
        if len(states) >= 2:
            (r0, x0), (r1, x1) = states[-2], states[-1]
            guess = x1 + (re - r1) / (r1 - r0) * (x1 - x0)
        elif len(states) == 1:
            guess = states[-1][1]
        else:
            guess = problem.stokes(re)
        x, its, resid, du, reason = problem.newton(guess, re, tol, max_iter)
        if x is not None:
            states = [*states[-1:], (re, x)]
            done_re.append(re)
            done_it.append(its)
            pending.pop(0)
            halvings = 0
            step += 1
            continue
        if halvings >= max_halvings:
            raise NavierStokesConvergenceError(re, step, its, resid, du, reason)
        halvings += 1
        prev = states[-1][0] if states else 0.0
        pending.insert(0, 0.5 * (prev + re))
        step += 1
    return states[-1][1], done_re, done_it


# ----------------------------------------------------------------------------------------
# Reynolds-number steps
# ----------------------------------------------------------------------------------------
def _reynolds_steps(re: float, steps: Sequence[float] | None) -> list[float]:
    if steps is None:
        return [float(r) for r in np.arange(100.0, re - 1e-9 * re, 100.0)]
    try:
        arr = np.asarray(steps, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"reynolds_steps must be a sequence of numbers, got {steps!r}") from None
    if arr.ndim != 1:
        raise ValueError(f"reynolds_steps must be a 1D sequence, got shape {arr.shape}")
    if arr.size and (
        not np.all(np.isfinite(arr))
        or np.any(arr <= 0.0)
        or np.any(np.diff(arr) <= 0.0)
        or arr[-1] >= re
    ):
        raise ValueError(
            "reynolds_steps must be strictly increasing, > 0 and below the target Reynolds "
            f"number {re:.6g} (which is appended), got {list(arr)!r}"
        )
    return [float(r) for r in arr]


@dataclass(frozen=True)
class _Setup:
    x: FloatArray
    yl: FloatArray
    yu: FloatArray
    rho: float
    mu: float
    w: float
    h0: float
    problem: _Problem
    x_in: float  # scaled
    x_out: float  # scaled


def _setup(
    x_m: ArrayLike,
    y_lower_m: ArrayLike,
    y_upper_m: ArrayLike,
    *,
    width_m: float,
    density_kg_m3: float,
    viscosity_Pa_s: float,
    inlet_length_m: float | None,
    outlet_length_m: float | None,
    reynolds_for_outlet: float,
    mesh_size: float,
    cells_across: int,
    wall_clustering: float,
    wall_interpolation: str,
) -> _Setup:
    x, yl, yu = _geometry(x_m, y_lower_m, y_upper_m)
    w = _positive_float("width_m", width_m)
    rho = _positive_float("density_kg_m3", density_kg_m3)
    mu = _positive_float("viscosity_Pa_s", viscosity_Pa_s)
    if wall_interpolation not in ("cubic", "pchip"):
        raise ValueError(
            f"wall_interpolation must be 'cubic' or 'pchip', got {wall_interpolation!r}"
        )
    ms = _positive_float("mesh_size", mesh_size)
    if ms > 1.0:
        raise ValueError(f"mesh_size must lie in (0, 1], got {mesh_size!r}")
    ny = _int_in("cells_across", cells_across, 2, 1000)
    try:
        clustering = float(wall_clustering)
    except (TypeError, ValueError):
        raise ValueError(
            f"wall_clustering must be finite and >= 0, got {wall_clustering!r}"
        ) from None
    if not (math.isfinite(clustering) and clustering >= 0.0):
        raise ValueError(f"wall_clustering must be finite and >= 0, got {wall_clustering!r}")
    h0 = float(yu[0] - yl[0])
    h_end = float(yu[-1] - yl[-1])
    l_in = (
        5.0 * h0 if inlet_length_m is None else _nonnegative_float("inlet_length_m", inlet_length_m)
    )
    l_out = (
        max(10.0, reynolds_for_outlet / 20.0) * h_end
        if outlet_length_m is None
        else _nonnegative_float("outlet_length_m", outlet_length_m)
    )
    walls = _Walls(x, yl, yu, h0, wall_interpolation)
    x_in = (x[0] - l_in) / h0
    x_out = (x[-1] + l_out) / h0
    xt = np.linspace(walls.x0, walls.x1, 4001)
    h_min = float(np.min(walls.upper(xt) - walls.lower(xt)))
    h_min = min(h_min, float(np.min(yu - yl)) / h0)
    if h_min <= 0.0:
        raise ValueError(
            "the interpolated gap y_upper_m - y_lower_m is <= 0 between stations; "
            "refine the tables or use wall_interpolation='pchip'"
        )
    xn = _x_nodes(walls, x_in, x_out, ms, h_min)
    en = _eta_nodes(ny, clustering)
    problem = _Problem(walls, xn, en)
    return _Setup(x, yl, yu, rho, mu, w, h0, problem, float(x_in), float(x_out))


def _result(
    s: _Setup,
    q_v: float,
    sol: FloatArray,
    done_re: list[float],
    done_it: list[int],
) -> NavierStokesResult:
    pb = s.problem
    ev = pb.evaluator
    h0, rho, mu = s.h0, s.rho, s.mu
    nu = mu / rho
    q = q_v / s.w
    re = q / nu
    u0 = q / h0
    xs = s.x / h0
    u, p = sol[: pb.nu], sol[pb.nu :]
    loc_l = ev.locate(xs, np.zeros_like(xs))
    loc_u = ev.locate(xs, np.ones_like(xs))
    p_l = ev.pressure(loc_l, p)
    p_u = ev.pressure(loc_u, p)
    _, g_l = ev.velocity(loc_l, u)
    _, g_u = ev.velocity(loc_u, u)
    s1, s2 = pb.walls.slopes(xs)

    def shear(g: FloatArray, slope: FloatArray, sign: float) -> FloatArray:
        nrm = np.sqrt(1.0 + slope**2)
        t = np.stack([np.ones_like(slope), slope]) / nrm
        n = sign * np.stack([-slope, np.ones_like(slope)]) / nrm
        e = g + np.transpose(g, (1, 0, 2))  # ∇u + ∇uᵀ
        return np.asarray(np.einsum("ik,ijk,jk->k", t, e, n))

    tau_l = shear(g_l, s1, 1.0)
    tau_u = shear(g_u, s2, -1.0)
    p_ref = 0.5 * (p_l[0] + p_u[0])
    p_scale = rho * u0 * u0
    tau_scale = mu * u0 / h0
    sep, rea = _zero_crossings(s.x, np.minimum(tau_l, tau_u))
    sep_l, rea_l = _zero_crossings(s.x, tau_l)
    sep_u, rea_u = _zero_crossings(s.x, tau_u)
    pl = p_scale * (p_l - p_ref)
    pu = p_scale * (p_u - p_ref)
    mesh_m = replace(pb.mesh, doflocs=np.array(pb.mesh.doflocs) * h0)
    evaluator = _Evaluator(h0, pb.x_nodes, pb.eta_nodes, pb.basis_u, pb.basis_p)
    return NavierStokesResult(
        x_m=_readonly(s.x),
        y_lower_m=_readonly(s.yl),
        y_upper_m=_readonly(s.yu),
        pressure_Pa=_readonly(p_scale * (0.5 * (p_l + p_u) - p_ref)),
        pressure_lower_Pa=_readonly(pl),
        pressure_upper_Pa=_readonly(pu),
        tau_lower_Pa=_readonly(tau_scale * tau_l),
        tau_upper_Pa=_readonly(tau_scale * tau_u),
        separation_x_m=sep,
        reattachment_x_m=rea,
        separation_lower_x_m=sep_l,
        reattachment_lower_x_m=rea_l,
        separation_upper_x_m=sep_u,
        reattachment_upper_x_m=rea_u,
        reynolds_number=float(re),
        flow_rate_m3_s=float(q_v),
        width_m=s.w,
        density_kg_m3=rho,
        viscosity_Pa_s=mu,
        x_inlet_m=float(s.x_in * h0),
        x_outlet_m=float(s.x_out * h0),
        reynolds_steps=tuple(float(r) for r in done_re),
        newton_iterations=tuple(int(i) for i in done_it),
        mesh=mesh_m,
        velocity_m_s=_readonly(u0 * u),
        pressure_field_Pa=_readonly(p_scale * (p - p_ref)),
        x_nodes_m=_readonly(pb.x_nodes * h0),
        eta_nodes=_readonly(pb.eta_nodes.copy()),
        _evaluator=evaluator,
    )


# ----------------------------------------------------------------------------------------
# Public solvers
# ----------------------------------------------------------------------------------------
def solve_navier_stokes(
    x_m: ArrayLike,
    y_lower_m: ArrayLike,
    y_upper_m: ArrayLike,
    flow_rate_m3_s: float,
    *,
    width_m: float,
    density_kg_m3: float = AIR_DENSITY_KG_M3,
    viscosity_Pa_s: float = AIR_VISCOSITY_PA_S,
    inlet_length_m: float | None = None,
    outlet_length_m: float | None = None,
    mesh_size: float = 0.1,
    cells_across: int = 16,
    wall_clustering: float = 1.5,
    wall_interpolation: WallInterpolation = "cubic",
    reynolds_steps: Sequence[float] | None = None,
    newton_tol: float = 1e-8,
    max_newton_iter: int = 15,
    max_step_halvings: int = 3,
) -> NavierStokesResult:
    r"""Solve the steady 2D Navier–Stokes equations in a rigid channel for a given flow rate.

    See the module docstring for the equations, the domain, the discretisation and the
    conventions of the outputs.

    Parameters
    ----------
    x_m : (n,) array_like
        Wall stations (m), strictly increasing, n ≥ 2. The outputs are given there.
    y_lower_m, y_upper_m : (n,) array_like or float
        Lower wall ``F1(x)`` and upper wall ``F2(x)`` (m) at the stations, ``F2 − F1 > 0``.
        Between stations they are interpolated (``wall_interpolation``); beyond the first and
        last stations the walls continue straight at the end values. The first-station gap
        ``h0`` is the reference length.
    flow_rate_m3_s : float
        Volume flow rate Q (m³/s), > 0; the flow per unit span is ``q = Q/w``.
    width_m : float
        Span width w (m), > 0 (side walls are neglected).
    density_kg_m3, viscosity_Pa_s : float
        ρ (kg/m³) and μ (Pa·s), > 0; air by default.
    inlet_length_m : float or None
        Length (m, ≥ 0) of the straight inlet duct added upstream of the first station, where
        the Poiseuille profile is imposed; default ``5·h0``.
    outlet_length_m : float or None
        Length (m, ≥ 0) of the straight duct added downstream of the last station, ending in
        the do-nothing outlet; default ``max(10, Re/20)·h_end`` (h_end: last-station gap).
    mesh_size : float
        Streamwise cell length over the curved part of the walls, in units of the smallest
        gap, in (0, 1]; cells grow away from it up to 4× (see the module docstring).
    cells_across : int
        Number of cells across the channel, in [2, 1000].
    wall_clustering : float
        tanh clustering ``s ≥ 0`` of the η grid towards both walls,
        ``η = (1 + tanh(s(2ζ − 1))/tanh s)/2``; 0 gives a uniform grid.
    wall_interpolation : {"cubic", "pchip"}
        Interpolation of the wall tables: a cubic spline with zero slope at both ends (smooth,
        joins the straight extensions with a continuous slope; for smooth tables) or PCHIP
        (monotone, no overshoot; for tables with plateaus or sharp features).
    reynolds_steps : sequence of float or None
        Intermediate Reynolds numbers of the continuation, strictly increasing, > 0 and below
        the target ``Re = q/ν``, which is appended; default ``100, 200, …`` below Re (none if
        Re ≤ 100). The first step starts from Stokes flow.
    newton_tol : float
        Newton tolerance on the scaled update, in (0, 1e-3].
    max_newton_iter : int
        Newton iterations allowed per continuation step, in [1, 200].
    max_step_halvings : int
        Consecutive halvings of a failing continuation step before giving up, in [0, 20].

    Returns
    -------
    NavierStokesResult
        Wall pressures and wall shear at the stations, separation/reattachment, and the
        fields.

    Raises
    ------
    ValueError
        On invalid input (the message names the argument).
    NavierStokesConvergenceError
        If Newton's method fails at a continuation step even after halving the step (the
        message gives the Reynolds number, the step, and the residual).
    """
    q_v = _positive_float("flow_rate_m3_s", flow_rate_m3_s)
    w = _positive_float("width_m", width_m)
    rho = _positive_float("density_kg_m3", density_kg_m3)
    mu = _positive_float("viscosity_Pa_s", viscosity_Pa_s)
    if not (isinstance(newton_tol, int | float) and 0.0 < newton_tol <= 1e-3):
        raise ValueError(f"newton_tol must lie in (0, 1e-3], got {newton_tol!r}")
    n_it = _int_in("max_newton_iter", max_newton_iter, 1, 200)
    n_half = _int_in("max_step_halvings", max_step_halvings, 0, 20)
    re = q_v / w / (mu / rho)
    steps = _reynolds_steps(re, reynolds_steps)
    s = _setup(
        x_m,
        y_lower_m,
        y_upper_m,
        width_m=w,
        density_kg_m3=rho,
        viscosity_Pa_s=mu,
        inlet_length_m=inlet_length_m,
        outlet_length_m=outlet_length_m,
        reynolds_for_outlet=re,
        mesh_size=mesh_size,
        cells_across=cells_across,
        wall_clustering=wall_clustering,
        wall_interpolation=wall_interpolation,
    )
    sol, done_re, done_it = _continuation(s.problem, re, steps, float(newton_tol), n_it, n_half)
    return _result(s, q_v, sol, done_re, done_it)


def _pressure_drop_scaled(s: _Setup, sol: FloatArray) -> float:
    """``p̄(x0) − p̄(x_end)`` of the mean wall pressure (scaled by ρU0²)."""
    pb = s.problem
    ev = pb.evaluator
    xs = np.array([s.x[0], s.x[-1]]) / s.h0
    p = sol[pb.nu :]
    pm = 0.5 * (
        ev.pressure(ev.locate(xs, np.zeros(2)), p) + ev.pressure(ev.locate(xs, np.ones(2)), p)
    )
    return float(pm[0] - pm[1])


def solve_navier_stokes_pressure_drop(
    x_m: ArrayLike,
    y_lower_m: ArrayLike,
    y_upper_m: ArrayLike,
    pressure_drop_Pa: float,
    *,
    width_m: float,
    density_kg_m3: float = AIR_DENSITY_KG_M3,
    viscosity_Pa_s: float = AIR_VISCOSITY_PA_S,
    inlet_length_m: float | None = None,
    outlet_length_m: float | None = None,
    mesh_size: float = 0.1,
    cells_across: int = 16,
    wall_clustering: float = 1.5,
    wall_interpolation: WallInterpolation = "cubic",
    max_reynolds_increment: float = 100.0,
    newton_tol: float = 1e-8,
    max_newton_iter: int = 15,
    max_step_halvings: int = 3,
    rtol: float = 1e-4,
    max_evaluations: int = 40,
) -> NavierStokesResult:
    r"""Solve the channel flow for the flow rate that gives a prescribed pressure drop.

    Finds Q with ``Δp(Q) = pressure_drop_Pa``, where ``Δp = p(x0) − p(x_end)`` is the drop
    of the mean wall pressure (``-result.pressure_Pa[-1]``), from the Bernoulli-plus-Poiseuille
    estimate by the safeguarded secant iteration on ``ln Δp`` against ``ln Q`` that the RNS/P
    solvers use (:mod:`airwayfsi.fluid._flow_rate`).

    All evaluations share one mesh (built for the Reynolds number of twice the estimate, which
    matters only through the default outlet length) and are warm-started: each continues in
    Re from the nearest flow rate already solved, in steps of at most
    ``max_reynolds_increment``. A solve costs about as much as 1–3 continuation steps of
    :func:`solve_navier_stokes`, so a root find costs ≈ 10–25 of them.

    Parameters
    ----------
    x_m, y_lower_m, y_upper_m, width_m, density_kg_m3, viscosity_Pa_s, inlet_length_m, \
mesh_size, cells_across, wall_clustering, wall_interpolation, newton_tol, max_newton_iter, \
max_step_halvings
        As in :func:`solve_navier_stokes`.
    pressure_drop_Pa : float
        Imposed ``p(x0) − p(x_end)`` (Pa), > 0.
    outlet_length_m : float or None
        As in :func:`solve_navier_stokes`; the default uses the Reynolds number of twice the
        Bernoulli–Poiseuille estimate of the flow rate.
    max_reynolds_increment : float
        Largest Reynolds-number step of the warm-started continuations, > 0.
    rtol : float
        Relative tolerance on the pressure drop, in [1e-8, 1e-2] (the Newton tolerance
        limits what is reachable):
        ``|Δp(Q) − pressure_drop_Pa| ≤ rtol·pressure_drop_Pa`` on return.
    max_evaluations : int
        Navier–Stokes solves allowed in the root find, in [2, 200].

    Returns
    -------
    NavierStokesResult
        The solution at the flow rate found (``result.flow_rate_m3_s``).

    Raises
    ------
    ValueError
        On invalid input.
    NavierStokesBracketError
        If the root find does not reach the tolerance within ``max_evaluations`` solves.
    NavierStokesConvergenceError
        If Newton's method fails at one of the flow rates tried.
    """
    dp = _positive_float("pressure_drop_Pa", pressure_drop_Pa)
    w = _positive_float("width_m", width_m)
    rho = _positive_float("density_kg_m3", density_kg_m3)
    mu = _positive_float("viscosity_Pa_s", viscosity_Pa_s)
    inc = _positive_float("max_reynolds_increment", max_reynolds_increment)
    if not (isinstance(rtol, int | float) and 1e-8 <= rtol <= 1e-2):
        raise ValueError(f"rtol must lie in [1e-8, 1e-2], got {rtol!r}")
    if not (isinstance(newton_tol, int | float) and 0.0 < newton_tol <= 1e-3):
        raise ValueError(f"newton_tol must lie in (0, 1e-3], got {newton_tol!r}")
    n_it = _int_in("max_newton_iter", max_newton_iter, 1, 200)
    n_half = _int_in("max_step_halvings", max_step_halvings, 0, 20)
    n_eval = _int_in("max_evaluations", max_evaluations, 2, 200)
    x, yl, yu = _geometry(x_m, y_lower_m, y_upper_m)
    nu = mu / rho
    q_est = bernoulli_poiseuille_flow_rate(x, yu - yl, w, rho, mu, dp)
    s = _setup(
        x,
        yl,
        yu,
        width_m=w,
        density_kg_m3=rho,
        viscosity_Pa_s=mu,
        inlet_length_m=inlet_length_m,
        outlet_length_m=outlet_length_m,
        reynolds_for_outlet=2.0 * q_est / w / nu,
        mesh_size=mesh_size,
        cells_across=cells_across,
        wall_clustering=wall_clustering,
        wall_interpolation=wall_interpolation,
    )
    solved: dict[float, tuple[FloatArray, list[float], list[int]]] = {}

    def pressure_drop_of(q: float) -> float:
        re = q / w / nu
        start: list[tuple[float, FloatArray]] = []
        if solved:
            near = sorted(solved, key=lambda r: abs(r - re))[:2]
            start = [(r, solved[r][0]) for r in sorted(near, key=lambda r: -abs(r - re))]
        r_from = start[-1][0] if start else 0.0
        n_steps = max(int(math.ceil(abs(re - r_from) / inc)), 1)
        steps = [float(v) for v in np.linspace(r_from, re, n_steps + 1)[1:-1]]
        if not start:
            steps = [v for v in steps if v > 0.0]
        sol, done_re, done_it = _continuation(s.problem, re, steps, newton_tol, n_it, n_half, start)
        solved[re] = (sol, done_re, done_it)
        u0 = q / w / s.h0
        return rho * u0 * u0 * _pressure_drop_scaled(s, sol)

    q_root, _ = flow_rate_for_pressure_drop(pressure_drop_of, dp, q_est, math.log1p(rtol), n_eval,
                                            NavierStokesBracketError, "Navier–Stokes")
    sol, done_re, done_it = solved[q_root / w / nu]
    return _result(s, q_root, sol, done_re, done_it)
