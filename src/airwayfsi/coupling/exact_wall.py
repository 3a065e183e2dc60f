r"""A linear finite-element wall whose fluid sees the deformed surface, loaded where it is.

The first-order walls measure the gap at fixed stations with ``d = u_y − y′u_x`` and load the
surface where it was. This wall does neither:

* **state**: the displacement ``z = (u_x, u_y)`` of the wetted boundary's nodes (a
  :class:`~airwayfsi.solid.BoundaryChain`: vertices and P2 mid-edge nodes, from upstream);
* **geometry**: the deformed surface is the P2 curve through the moved nodes, ``P(t) =
  Σ_a (X_a + u_a) φ_a(t)`` on each boundary edge (``φ`` the quadratic shape functions on
  ``t ∈ [0, 1]``, nodes at 0, ½, 1). The fluid's stations are the moved nodes inside the
  fluid range; the gap is the distance from each to the rigid opposite wall (:class:`FlatWall`:
  ``h = H − y``; :class:`PolylineWall`: the closest point) and the streamwise coordinate ``s``
  their ``x`` (flat) or the arclength of the centreline through the gap midpoints (curved);
* **constriction**: the minimum of the gap over the continuous deformed surface (the vertex of
  the quadratic ``y(t)`` of each edge for a flat wall; a bounded search on each edge otherwise),
  so the constriction height does not jump as the surface moves across nodes;
* **follower load**: the wall pressure, given at the chain's nodes (the station values,
  constant beyond them) and piecewise linear along each edge between its three nodes (hats
  ``ψ_d`` at the edge parameter 0, ½, 1; monotone across the kink at separation; the
  hyperelastic wall's load is the same), acts on the deformed surface: the traction ``−p n``
  with ``n ds`` the rotated tangent ``R P′(t) dt`` gives the nodal forces

  .. math::  F_c = -\int_0^1 p(t)\, φ_c(t)\, R\,P'(t)\, dt = G(z)\, p ,

  (3-point Gauss on each half edge, exact: the integrand is a quartic there);
* **response**: ``z̃ = C F + z_ref`` with the dense compliance ``C = S K⁻¹ Sᵀ`` from the chain's
  nodal forces to its nodal displacements (the inverse of the stiffness's Schur complement on
  the chain's dofs, cached), and
  ``z_ref`` the response to ``p_ref`` on the other faces (at rest);
* **Jacobian** (Newton, continuation): ``∂z̃/∂z = C (G E (P_h H_z + P_s S_z) + K_g)``, with
  ``E`` the extension of the station pressures to the chain, ``P_h = ∂p/∂h`` the fluid's,
  ``H_z = ∂h/∂z`` (``−e_i`` at each station, ``e`` the unit gap direction), ``P_s = ∂p/∂s``
  and ``S_z = ∂s/∂z`` (the stations' streamwise positions move with the wall) and
  ``K_g = ∂(G p)/∂z`` at fixed ``p`` (the load's geometric stiffness). ``P_s`` costs a pair
  of fluid solves per station (central differences), so only the exact Jacobian (the
  continuation's) has it; Newton's omits it (zero for inviscid Bernoulli, whose pressure
  depends on the local area only; with RNS/P, Newton's Broyden updates correct it).

Checked in ``tests/test_exact_wall.py``: a rigid translation moves the gap by exactly the
vertical displacement and leaves it unchanged horizontally; the Jacobian against central
differences; the force against the closed-form resultant of a uniform pressure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import scipy.sparse as sp

from .._types import FloatArray
from ..errors import GeometryError
from ..fluid.base import (
    Channel,
    FluidModel,
    FluidSolution,
    exact_pressure_jacobian,
    finite_difference_streamwise_jacobian,
)
from ..geometry.polygon import signed_distances
from ..solid import BoundaryChain, LinearSolid, Solid, SolidState
from .walls import LinearFEWall, check_operator, unit_pressure_load

#: 3-point Gauss–Legendre on [0, 1].
_GAUSS_T = 0.5 + 0.5 * np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])
_GAUSS_W = np.array([5.0, 8.0, 5.0]) / 18.0


def _shape(t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """P2 shape functions on [0, 1] (nodes 0, ½, 1) and their derivatives, shape (3, k)."""
    phi = np.vstack([(1 - t) * (1 - 2 * t), 4 * t * (1 - t), t * (2 * t - 1)])
    dphi = np.vstack([4 * t - 3, 4 - 8 * t, 4 * t - 1])
    return phi, dphi


# quadrature on the two halves of an edge: points (6,), weights (6,)
_Q_T = np.concatenate([0.5 * _GAUSS_T, 0.5 + 0.5 * _GAUSS_T])
_Q_W = np.concatenate([0.5 * _GAUSS_W, 0.5 * _GAUSS_W])
_PHI, _DPHI = _shape(_Q_T)


def _hats(t: FloatArray) -> FloatArray:
    """Piecewise-linear hats on [0, 1] with nodes 0, ½, 1, shape (3, k)."""
    return np.vstack([np.clip(1 - 2 * t, 0, 1), 1 - np.abs(2 * t - 1), np.clip(2 * t - 1, 0, 1)])


_HAT = _hats(_Q_T)

#: The constriction's search on a curved opposite wall: samples per edge and zoom rounds
#: (each round shrinks the interval to 2/16 of itself: 8 rounds reach 6e-8 in ``t``, a few
#: nm along an edge; the gap, quadratic about its minimum, is then within 1e-15 m).
_ZOOM_POINTS = 17
_ZOOM_ROUNDS = 8


@dataclass(frozen=True)
class FlatWall:
    """A rigid flat opposite wall ``y = height_m`` above the wetted surface."""

    height_m: float

    def gap(self, points: FloatArray
            ) -> tuple[FloatArray, FloatArray, FloatArray, np.ndarray]:
        """``(h (k,), closest points (2, k), unit directions from the points (2, k), slides
        (k,))``: ``slides`` is True where the closest point slides along the wall as the
        point moves (always, for a flat wall)."""
        h = self.height_m - points[1]
        q = np.vstack([points[0], np.full(points.shape[1], self.height_m)])
        e = np.vstack([np.zeros(points.shape[1]), np.ones(points.shape[1])])
        return h, q, e, np.ones(points.shape[1], dtype=bool)


@dataclass(frozen=True)
class PolylineWall:
    """A rigid opposite wall given as an open polyline (2, m) in m.

    The gap is the *signed* distance to the closest point: positive on the airway's side
    (``side`` = +1: left of the polyline's direction; −1: right), negative for a point that
    has crossed the wall, so that a crossing is seen as closure.
    """

    points_m: FloatArray
    side: float = 1.0

    def gap(self, points: FloatArray
            ) -> tuple[FloatArray, FloatArray, FloatArray, np.ndarray]:
        """``(h (k,), closest points (2, k), unit directions from the points (2, k), slides
        (k,))``: ``h`` signed (class docstring), the directions ``(q − P)/h`` (towards the
        wall on the airway's side); ``slides`` is False where the closest point is a vertex of
        the polyline (it stays there as the point moves)."""
        h, q, t = signed_distances(points, self.points_m, self.side)
        e = (q - points) / np.where(h != 0, h, 1.0)
        return h, q, e, (t > 0.0) & (t < 1.0)


OppositeWall = FlatWall | PolylineWall


@dataclass(frozen=True)
class _Geometry:
    """The deformed interface of one state (cached per state)."""

    points: FloatArray  # (2, n_c) moved chain nodes
    s: FloatArray  # (n_s,) streamwise coordinate of the stations
    h: FloatArray  # (n_s,) gaps
    e: FloatArray  # (2, n_s) unit gap directions
    q: FloatArray  # (2, n_s) closest points on the opposite wall
    slides: np.ndarray  # (n_s,) whether each closest point slides along the wall


class DeformedInterface:
    """The wetted boundary of a solid as the fluid sees it when it deforms (module docstring:
    state, geometry, constriction): what every exact-geometry wall shares, whatever its solid.

    Parameters
    ----------
    solid : Solid
        A solid with a P2 displacement basis (only its mesh and boundary nodes are used here).
    boundary, upstream_point_m, opposite, width_m, inlet_height_m, station_range_m
        As for :class:`ExactFEWall`.
    """

    #: Pressure of the tissue behind the wetted surface (Pa, gauge): the wetted surface is
    #: loaded by ``p − tissue_pressure_Pa`` (the transmural pressure), a follower load.
    tissue_pressure_Pa: float = 0.0

    def __init__(self, solid: Solid, boundary: str, upstream_point_m: Sequence[float] | FloatArray,
                 opposite: OppositeWall, width_m: float, inlet_height_m: float | None = None,
                 station_range_m: tuple[float, float] | None = None) -> None:
        self.boundary = boundary
        self.chain = BoundaryChain(solid, boundary, upstream_point_m)
        self.opposite = opposite
        self.width_m = float(width_m)
        x = self.chain.points_m
        keep = (np.ones(x.shape[1], dtype=bool) if station_range_m is None else
                (x[0] >= station_range_m[0]) & (x[0] <= station_range_m[1]))
        self.stations = np.flatnonzero(keep)
        if self.stations.size < 3 or np.any(np.diff(self.stations) != 1):
            raise GeometryError(f"the fluid stations on {boundary!r} must be ≥ 3 consecutive "
                                "nodes of the wetted boundary")
        n_c = x.shape[1]
        self.n_nodes = n_c
        # pressure at every chain node: the station values, constant beyond the first/last
        idx = np.clip(np.arange(n_c), self.stations[0], self.stations[-1]) - self.stations[0]
        self.extension = sp.csr_matrix((np.ones(n_c), (np.arange(n_c), idx)),
                                       shape=(n_c, self.stations.size))
        self._cache: tuple[bytes, _Geometry] | None = None
        rest = self._geometry(np.zeros(2 * n_c))
        if isinstance(opposite, PolylineWall) and np.median(rest.h) < 0:
            # the airway lies on the other side of the polyline's direction
            self.opposite = replace(opposite, side=-opposite.side)
            self._cache = None
            rest = self._geometry(np.zeros(2 * n_c))
        if np.any(rest.h <= 0):
            raise GeometryError(f"the opposite wall touches or crosses {boundary!r} at rest")
        if np.any(np.diff(rest.s) <= 0):
            raise GeometryError("the fluid stations must advance downstream at rest")
        self.h_rest_stations = rest.h
        self.inlet_height_m = float(rest.h[0] if inlet_height_m is None else inlet_height_m)
        self.x_m = rest.s
        self.h_rest_m = rest.h

    @property
    def applies_shear(self) -> bool:
        """The wall shear is not applied to an exact-geometry wall."""
        return False

    @property
    def state_size(self) -> int:
        """``2 n_c``: ``u_x`` then ``u_y`` of the chain's nodes."""
        return 2 * self.n_nodes

    # ------------------------------------------------------------------ geometry

    def _points(self, state: FloatArray) -> FloatArray:
        n = self.n_nodes
        return np.asarray(self.chain.points_m + np.vstack([state[:n], state[n:]]))

    def _geometry(self, state: FloatArray) -> _Geometry:
        key = np.asarray(state, dtype=float).tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        pts = self._points(state)
        ps = pts[:, self.stations]
        h, q, e, slides = self.opposite.gap(ps)
        if isinstance(self.opposite, FlatWall):
            s = ps[0].copy()
        else:
            m = 0.5 * (ps + q)
            s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(m, axis=1)))])
        geo = _Geometry(pts, s, h, e, q, slides)
        self._cache = (key, geo)
        return geo

    def station_points_m(self) -> FloatArray:
        """The stations' nodes at rest (2, n_s) (m): where a station field (the contact
        pressure) lives on the solid's mesh."""
        return np.asarray(self.chain.points_m[:, self.stations])

    def interface(self, state: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The moved stations (2, n_s) and their closest points on the opposite wall (m)."""
        g = self._geometry(state)
        return g.points[:, self.stations], g.q

    def channel(self, state: FloatArray) -> Channel:
        """The gap from the moved stations to the opposite wall (may be ≤ 0: closure)."""
        g = self._geometry(state)
        return Channel.unchecked(g.s, g.h, self.width_m, self.inlet_height_m)

    def gap_reduction(self, state: FloatArray) -> FloatArray:
        """``h_rest − h`` (m) at the stations (material points)."""
        return np.asarray(self.h_rest_stations - self._geometry(state).h)

    def rest_gap(self, state: FloatArray) -> FloatArray:
        """The gap at rest (m) of the stations' material points."""
        return self.h_rest_stations

    def constriction(self, state: FloatArray) -> tuple[float, float]:
        """The narrowest gap of the continuous deformed P2 surface over the fluid range and its
        streamwise position (m)."""
        pts = self._points(state)
        geo = self._geometry(state)
        first, last = int(self.stations[0]), int(self.stations[-1])
        i_min = int(self.stations[int(np.argmin(geo.h))])
        # the continuous minimum lies on an edge next to the narrowest station
        k_lo = max(first // 2, i_min // 2 - 2)
        k_hi = min((last - 1) // 2, i_min // 2 + 2)
        best = (float(geo.s[int(np.argmin(geo.h))]), float(np.min(geo.h)))
        best_t = None
        edges = np.arange(k_lo, k_hi + 1)
        if isinstance(self.opposite, FlatWall):
            for k in edges.tolist():
                y0, ym, y1 = pts[1, 2 * k:2 * k + 3]
                a = 2 * y0 - 4 * ym + 2 * y1  # y(t) = y0 + b t + a t²
                b = -3 * y0 + 4 * ym - y1
                if a >= 0:
                    continue
                t = -b / (2 * a)
                if not 0.0 < t < 1.0:
                    continue
                h = self.opposite.height_m - (y0 + b * t + a * t * t)
                if h < best[1]:
                    best = (0.0, float(h))
                    best_t = (int(k), float(t))
        else:
            t_min, h_min = self._edge_minima(pts, edges)
            for kk, tt, h in zip(edges.tolist(), t_min, h_min, strict=True):
                if h < best[1]:
                    best = (0.0, float(h))
                    best_t = (kk, float(tt))
        if best_t is None:
            return best
        k, t = best_t
        pt = (pts[:, 2 * k:2 * k + 3] @ _shape(np.array([t]))[0])[:, 0]
        # streamwise position: interpolated between the stations around the point
        j = int(np.clip(np.searchsorted(self.stations, 2 * k + 2 * t), 1,
                        self.stations.size - 1))
        a_pt, b_pt = pts[:, self.stations[j - 1]], pts[:, self.stations[j]]
        seg = b_pt - a_pt
        frac = float(np.clip(np.dot(pt - a_pt, seg) / max(float(seg @ seg), 1e-300), 0, 1))
        return float(geo.s[j - 1] + frac * (geo.s[j] - geo.s[j - 1])), best[1]

    def _edge_minima(self, pts: FloatArray, edges: np.ndarray) -> tuple[FloatArray, FloatArray]:
        """The smallest gap to a curved opposite wall on each of ``edges`` of the deformed P2
        surface ``pts`` (2, n_c) and its edge parameter ``t``: a zoom on every edge at once
        (:data:`_ZOOM_POINTS` samples of ``t``, then the interval of two samples around the
        smallest, :data:`_ZOOM_ROUNDS` times, to ``t`` within 6e-8), one gap evaluation of
        all the edges' samples per round."""
        p3 = np.stack([pts[:, 2 * k:2 * k + 3] for k in edges])  # (E, 2, 3)
        lo = np.zeros(edges.size)
        width = np.ones(edges.size)
        frac = np.linspace(0.0, 1.0, _ZOOM_POINTS)
        for _ in range(_ZOOM_ROUNDS):
            t = lo[:, None] + width[:, None] * frac  # (E, m)
            phi = _shape(t.ravel())[0].reshape(3, edges.size, _ZOOM_POINTS)
            xy = np.einsum("ean,nem->aem", p3, phi).reshape(2, -1)
            h = self.opposite.gap(xy)[0].reshape(edges.size, _ZOOM_POINTS)
            i = np.argmin(h, axis=1)
            step = width / (_ZOOM_POINTS - 1)
            t_best = t[np.arange(edges.size), i]
            lo = np.clip(t_best - step, 0.0, 1.0)
            width = np.clip(t_best + step, 0.0, 1.0) - lo
        return t_best, h[np.arange(edges.size), i]

    def _streamwise_jacobian(self, geo: _Geometry) -> FloatArray:
        """``S_z = ∂s/∂z`` (n_s, 2 n_c): how the stations' streamwise coordinates move.

        Flat wall: ``s_i = x_i``. Closest-point wall: ``s_i = Σ_{k<i} |m_{k+1} − m_k|`` with the
        gap midpoints ``m = (P + q)/2``; the closest point slides along the wall by the
        tangential part of ``δP``, so ``δm = (I − ½ e eᵀ) δP``, or stays at a vertex of the
        wall, ``δm = ½ δP``."""
        n, ns = self.n_nodes, self.stations.size
        out = np.zeros((ns, 2 * n))
        if isinstance(self.opposite, FlatWall):
            out[np.arange(ns), self.stations] = 1.0
            return out
        m = 0.5 * (geo.points[:, self.stations] + geo.q)
        chord = np.diff(m, axis=1)
        c_hat = chord / np.hypot(*chord)  # (2, ns−1)
        # dm_i/dP_i = I − ½ e_i e_iᵀ, (ns, 2, 2)
        mz = np.eye(2)[None] - 0.5 * np.einsum("ai,bi->iab", geo.e, geo.e)
        mz[~geo.slides] = 0.5 * np.eye(2)
        # row k of D: ĉ_kᵀ (M_{k+1} δP_{k+1} − M_k δP_k)
        d = np.zeros((ns - 1, 2 * n))
        k = np.arange(ns - 1)
        for beta in range(2):
            w_next = np.einsum("ak,ka->k", c_hat, mz[1:, :, beta])
            w_this = np.einsum("ak,ka->k", c_hat, mz[:-1, :, beta])
            d[k, beta * n + self.stations[1:]] += w_next
            d[k, beta * n + self.stations[:-1]] -= w_this
        out[1:] = np.cumsum(d, axis=0)
        return out


class ExactFEWall(LinearFEWall, DeformedInterface):
    """A linear elastic solid whose deformed wetted surface the fluid sees (module docstring).

    Parameters
    ----------
    solid : LinearSolid
        Assembled solid with a P2 displacement basis.
    boundary : str
        The wetted boundary (one open curve).
    upstream_point_m : (float, float)
        The wetted boundary's end nearer to it is the inlet.
    opposite : FlatWall or PolylineWall
        The rigid opposite wall.
    width_m : float
        Span width (m).
    inlet_height_m : float, optional
        Upstream channel height H0 (m), ``A0 = w·H0``; default the gap at rest at the first
        station.
    station_range_m : (float, float), optional
        Only chain nodes whose rest ``x`` lies in this range are fluid stations (the in-vitro
        fluid extent); default every node.
    reference_pressure_Pa : float
        ``p_ref`` on ``reference_boundaries`` (Pa), applied at rest.
    reference_boundaries : sequence of str
        Faces loaded by ``p_ref``.
    operator : "auto", "compliance" or "direct"
        As for :class:`~airwayfsi.coupling.walls.FEWall` (``direct``: a sparse solve per call).
    """

    _key_tag = b"airwayfsi-exact-compliance-v1"

    def __init__(
        self,
        solid: LinearSolid,
        boundary: str,
        upstream_point_m: Sequence[float] | FloatArray,
        opposite: OppositeWall,
        width_m: float,
        inlet_height_m: float | None = None,
        station_range_m: tuple[float, float] | None = None,
        reference_pressure_Pa: float = 0.0,
        reference_boundaries: Sequence[str] = (),
        operator: Literal["auto", "compliance", "direct"] = "auto",
    ) -> None:
        check_operator(operator)
        self.solid = solid
        DeformedInterface.__init__(self, solid, boundary, upstream_point_m, opposite, width_m,
                                   inlet_height_m, station_range_m)
        n_c = self.n_nodes
        x = self.chain.points_m
        dofs = np.concatenate([self.chain.dofs_x, self.chain.dofs_y])
        self.sampling = sp.csr_matrix((np.ones(2 * n_c), (np.arange(2 * n_c), dofs)),
                                      shape=(2 * n_c, solid.ndofs_u))
        self.load_operator = sp.csc_matrix(
            (np.ones(2 * n_c), (dofs, np.arange(2 * n_c))), shape=(solid.ndofs, 2 * n_c))
        self.reference_pressure_Pa = float(reference_pressure_Pa)
        self.reference_load = unit_pressure_load(solid, reference_boundaries)
        # orientation: the outward normal R P' points across the gap
        mid = self.stations[self.stations.size // 2] // 2 * 2
        k = min(mid // 2, self.chain.facets.size - 1)
        p3 = x[:, 2 * k:2 * k + 3]
        tangent = p3 @ _shape(np.array([0.5]))[1][:, 0]
        e = self.opposite.gap(p3[:, 1:2])[2]
        self._sign = 1.0 if tangent[1] * e[0, 0] - tangent[0] * e[1, 0] > 0 else -1.0
        self.operator = operator
        self.solves = 0
        self._compliance: FloatArray | None = None
        self._z_ref: FloatArray | None = None
        if operator == "compliance":
            self._compliance = self.compliance_matrix()

    # ------------------------------------------------------------------ operators

    @property
    def compliance_shape(self) -> tuple[int, int]:
        """``(2 n_c, 2 n_c)``: chain nodal forces → chain nodal displacements."""
        return (2 * self.n_nodes, 2 * self.n_nodes)

    def scale_reference(self, factor: float) -> None:
        """The chain displacement under ``p_ref`` (:meth:`_offset`, computed with this wall's
        solid if not yet) times ``factor``, as a new array (a shallow copy shares the old
        one)."""
        self._z_ref = np.asarray(self._offset() * factor)

    def _offset(self) -> FloatArray:
        """``z_ref`` (m): the chain's displacement under ``p_ref`` on the reference faces."""
        if self._z_ref is None:
            if self.reference_pressure_Pa != 0.0 and np.any(self.reference_load):
                self._z_ref = np.asarray(self.sampling @ self.solid.solve(
                    self.reference_pressure_Pa * self.reference_load).displacement)
                self.solves += 1
            else:
                self._z_ref = np.zeros(2 * self.n_nodes)
        return self._z_ref

    # ------------------------------------------------------------------ load and response

    def _load_matrix(self, state: FloatArray) -> sp.csr_matrix:
        """``G(z)`` (2 n_c, n_c): nodal forces of a pressure given at every chain node."""
        pts = self._points(state)
        nf = self.chain.facets.size
        k = np.arange(nf)
        nodes = np.vstack([2 * k, 2 * k + 1, 2 * k + 2])  # (3, nf)
        # tangent at the quadrature points: (2, nf, 6)
        p3 = pts[:, nodes]  # (2, 3, nf)
        tan = np.einsum("anf,nq->afq", p3, _DPHI)
        rot = self._sign * np.stack([tan[1], -tan[0]])  # R P'
        # G[(c, α), d] = −Σ_q w φ_c ψ_d (R P')_α, ψ the hats
        vals = -np.einsum("q,cq,dq,afq->afcd", _Q_W, _PHI, _HAT, rot)  # (2, nf, 3, 3)
        n = self.n_nodes
        rows = np.empty((2, nf, 3, 3), dtype=np.int64)
        cols = np.empty((2, nf, 3, 3), dtype=np.int64)
        for a in range(2):
            rows[a] = a * n + nodes.T[:, :, None]
            cols[a] = nodes.T[:, None, :]
        return sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * n, n))

    def forces(self, pressure_Pa: FloatArray, state: FloatArray) -> FloatArray:
        """Nodal forces (N/m per unit depth) on the chain, ``(F_x, F_y)``, shape (2 n_c,), of
        the station pressures (Pa) acting on the surface of ``state``: ``G(z) E p``, summed
        edge by edge without forming ``G`` (the same quadrature as :meth:`_load_matrix`)."""
        pts = self._points(state)
        nf = self.chain.facets.size
        k = np.arange(nf)
        nodes = np.vstack([2 * k, 2 * k + 1, 2 * k + 2])  # (3, nf)
        tan = np.einsum("anf,nq->afq", pts[:, nodes], _DPHI)  # P' at the quadrature points
        p_q = np.asarray(self.extension @ pressure_Pa)[nodes].T @ _HAT  # (nf, 6)
        # F_(c,α) on edge f: −Σ_q w φ_c p (R P')_α, R P' = sign (P'_y, −P'_x)
        wp = -self._sign * _Q_W * p_q  # (nf, 6)
        fx = np.einsum("cq,fq->cf", _PHI, wp * tan[1])
        fy = np.einsum("cq,fq->cf", _PHI, wp * -tan[0])
        n = self.n_nodes
        out = np.bincount(nodes.ravel(), fx.ravel(), minlength=n)
        return np.concatenate([out, np.bincount(nodes.ravel(), fy.ravel(), minlength=n)])

    def response(self, fluid: FluidSolution, state: FloatArray) -> FloatArray:
        """``z̃ = C F + z_ref`` (or a sparse solve with ``operator = "direct"``)."""
        f = self.forces(fluid.pressure_Pa - self.tissue_pressure_Pa, state)
        if self._compliance is not None:
            return np.asarray(self._compliance @ f + self._offset())
        return np.asarray(self.sampling @ self._solve(f).displacement)

    def _solve(self, forces: FloatArray) -> SolidState:
        self.solves += 1
        return self.solid.solve(self.load_operator @ forces
                                + self.reference_pressure_Pa * self.reference_load)

    def solid_state(self, fluid: FluidSolution, state: FloatArray) -> SolidState:
        """The solid state under the follower load of a coupled state."""
        return self._solve(self.forces(fluid.pressure_Pa - self.tissue_pressure_Pa, state))

    def compliance_matrix(self) -> FloatArray:
        """Dense ``C`` (m per N/m), (2 n_c, 2 n_c): the solid's flexibility on the chain's
        dofs (:meth:`~airwayfsi.solid.LinearSolid.flexibility`: one factorisation with them
        ordered last, no solve per dof)."""
        return np.asarray(self.solid.flexibility(
            np.concatenate([self.chain.dofs_x, self.chain.dofs_y])))

    # ------------------------------------------------------------------ Jacobian

    def _geometric_stiffness(self, p_nodes: FloatArray, state: FloatArray) -> sp.csr_matrix:
        """``K_g = ∂(G(z) p)/∂z`` at fixed nodal pressures (2 n_c, 2 n_c)."""
        nf = self.chain.facets.size
        k = np.arange(nf)
        nodes = np.vstack([2 * k, 2 * k + 1, 2 * k + 2])
        pq = np.einsum("dq,df->fq", _HAT, p_nodes[nodes])  # p at the quadrature points
        # F_(c,α) = −Σ w p φ_c (R P')_α, P' = Σ_b P_b φ_b' → ∂/∂P_(b,β) = −Σ w p φ_c φ_b' R_αβ
        base = -self._sign * np.einsum("q,fq,cq,bq->fcb", _Q_W, pq, _PHI, _DPHI)  # (nf, 3, 3)
        n = self.n_nodes
        rows, cols, vals = [], [], []
        # R = [[0, 1], [−1, 0]]: F_x gets +∂P_y, F_y gets −∂P_x
        for alpha, beta, sgn in ((0, 1, 1.0), (1, 0, -1.0)):
            rows.append((alpha * n + nodes.T[:, :, None] + 0 * nodes.T[:, None, :]).ravel())
            cols.append((beta * n + nodes.T[:, None, :] + 0 * nodes.T[:, :, None]).ravel())
            vals.append(sgn * base.ravel())
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(2 * n, 2 * n))

    def response_jacobian(self, fluid: FluidModel, state: FloatArray, pressure_drop_Pa: float,
                          outlet_pressure_Pa: float, exact: bool = False) -> FloatArray | None:
        """``∂z̃/∂z = C (G E P_h H_z + K_g)`` (module docstring), or None without ``C``."""
        if self._compliance is None:
            return None
        ch = self.channel(state)
        geo = self._geometry(state)
        p_h = (exact_pressure_jacobian(fluid, ch, pressure_drop_Pa, outlet_pressure_Pa) if exact
               else fluid.pressure_jacobian(ch, pressure_drop_Pa, outlet_pressure_Pa))
        p = (fluid.solve(ch, pressure_drop_Pa, outlet_pressure_Pa).pressure_Pa
             - self.tissue_pressure_Pa)
        n, ns = self.n_nodes, self.stations.size
        # H_z: ∂h_i/∂P_(station i) = −e_i
        rows = np.concatenate([np.arange(ns), np.arange(ns)])
        cols = np.concatenate([self.stations, n + self.stations])
        h_z = sp.csr_matrix((np.concatenate([-geo.e[0], -geo.e[1]]), (rows, cols)),
                            shape=(ns, 2 * n))
        # C (G E P_h H_z + K_g) with the dense C applied to the sparse factors first: C G E is
        # (2 n_c, n_s) and H_z, K_g sparse, so no (2 n_c)^3 dense product is formed
        c_t = np.asarray(self._compliance).T
        cg = np.asarray((self._load_matrix(state) @ self.extension).T @ c_t).T  # C G E
        if exact:
            dp_dz = (sp.csr_matrix(p_h) @ h_z).toarray() if sp.issparse(p_h) \
                else np.asarray(p_h) @ h_z.toarray()
            p_s = finite_difference_streamwise_jacobian(fluid, ch, pressure_drop_Pa,
                                                        outlet_pressure_Pa)
            fluid_part = cg @ (dp_dz + p_s @ self._streamwise_jacobian(geo))
        else:
            cgp = (np.asarray(sp.csr_matrix(p_h).T @ cg.T).T if sp.issparse(p_h)
                   else cg @ np.asarray(p_h))
            fluid_part = np.asarray(h_z.T @ cgp.T).T
        k_g = self._geometric_stiffness(np.asarray(self.extension @ p), state)
        return np.asarray(fluid_part + np.asarray(k_g.T @ c_t).T)
