r"""A finite-element wall facing a curved rigid opposite wall (e.g. the velum and the pharynx).

The fluid grid is the wetted boundary's displacement-basis nodes ``w_i`` (vertices and P2
mid-edge nodes), chained along the boundary from its upstream end. The streamwise coordinate
``s``, the gap at rest ``h`` and the gap directions ``e_i`` come from
:func:`airwayfsi.geometry.channel.curved_channel` (closest points on the opposite wall, the
centreline through the gap midpoints). To first order the gap closes by

.. math::  d_i = u(w_i)\cdot e_i ,

the change of the distance from the moved wall point to the rigid opposite wall.

**Load.** The wall pressure ``p_i`` acts on the wetted boundary as the traction ``−p n``, ``p``
piecewise linear in the arclength σ along the boundary between the stations (each facet holds
three stations, so the interpolation never leaves a facet). The other faces listed in
``reference_boundaries`` carry the uniform reference pressure ``p_ref`` (traction
``−p_ref n``); boundaries not listed (the clamped one) carry nothing. So the solid load is
``f = G p + p_ref g`` and

.. math::  d = C p + d_\mathrm{ref}, \qquad C = S K^{-1} G, \qquad
           d_\mathrm{ref} = p_\mathrm{ref}\, S K^{-1} g,

affine in ``p`` with a dense compliance matrix ``C`` built once (one factorised solve per
station) as for :class:`~airwayfsi.coupling.walls.FEWall`. The wall shear traction is not
applied (``applies_shear`` is False; the configuration rejects it for the palate).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
import scipy.sparse as sp

from .._types import FloatArray
from ..fluid.base import FluidSolution
from ..geometry.channel import CurvedChannel, curved_channel
from ..solid import BoundaryChain, LinearSolid, SolidState
from ..solid.linear import hat_weights
from .walls import GapWall, LinearFEWall, check_operator, unit_pressure_load


def chain_pressure_operator(solid: LinearSolid, chain: BoundaryChain) -> sp.csr_matrix:
    """``G`` (ndofs × n): the load of the traction ``−p n`` with ``p`` piecewise linear in the
    arclength σ between the chain's nodes, ``G @ p_nodes``."""
    fb = solid.facet_basis(chain.facets)
    n = np.asarray(fb.normals)
    nq_total = fb.dx.size
    cols = np.arange(nq_total).reshape(fb.dx.shape)
    rows_l, cols_l, vals_l = [], [], []
    for i in range(fb.Nbfun):
        phi = np.asarray(fb.basis[i][0])
        vals_l.append((-np.einsum("ifq,ifq->fq", n, phi) * fb.dx).ravel())
        rows_l.append(np.broadcast_to(fb.element_dofs[i][:, None], fb.dx.shape).ravel())
        cols_l.append(cols.ravel())
    L = sp.csr_matrix((np.concatenate(vals_l), (np.concatenate(rows_l), np.concatenate(cols_l))),
                      shape=(solid.ndofs, nq_total))
    # arclength of each quadrature point: projection on the chords a–m and m–b of its facet
    xq = np.asarray(fb.global_coordinates())  # (2, nf, nq)
    k = np.arange(chain.facets.size)
    sig = np.empty(xq.shape[1:])
    best = np.full(xq.shape[1:], np.inf)
    for j0 in (0, 1):
        a = chain.points_m[:, 2 * k + j0][:, :, None]
        c = chain.points_m[:, 2 * k + j0 + 1][:, :, None]
        ac = c - a
        ll = np.sum(ac * ac, axis=0)
        t = np.clip(np.sum((xq - a) * ac, axis=0) / ll, 0.0, 1.0)
        dist = np.hypot(*(a + t * ac - xq))
        s = chain.sigma_m[2 * k + j0][:, None] + t * np.sqrt(ll)
        better = dist < best
        sig[better] = s[better]
        best[better] = dist[better]
    H = hat_weights(sig.ravel(), chain.sigma_m)
    return sp.csr_matrix(L @ H)


class CurvedWall(LinearFEWall, GapWall):
    """A linear elastic solid whose wetted boundary faces a rigid curved wall.

    Parameters
    ----------
    solid : LinearSolid
        Assembled and factorised solid (P2 displacement).
    boundary : str
        The wetted boundary (one open curve).
    opposite_wall_m : (2, m) array
        The rigid opposite wall, an open polyline (m).
    upstream_point_m : (float, float)
        The wetted boundary's end nearer to this point is the inlet.
    width_m : float
        Span width (m).
    inlet_height_m : float, optional
        Upstream channel height H0 (m), ``A0 = w·H0``; default the gap at the first station.
    reference_pressure_Pa : float
        ``p_ref`` on ``reference_boundaries`` (Pa).
    reference_boundaries : sequence of str
        Faces loaded by ``p_ref``.
    polygon_m : (2, k) array, optional
        The solid's contour, for the checks of :func:`curved_channel`.
    operator : "auto", "compliance" or "direct"
        As for :class:`~airwayfsi.coupling.walls.FEWall`.
    """

    _key_tag = b"airwayfsi-curved-compliance-v1"

    def __init__(
        self,
        solid: LinearSolid,
        boundary: str,
        opposite_wall_m: FloatArray,
        upstream_point_m: Sequence[float] | FloatArray,
        width_m: float,
        inlet_height_m: float | None = None,
        reference_pressure_Pa: float = 0.0,
        reference_boundaries: Sequence[str] = (),
        polygon_m: FloatArray | None = None,
        operator: Literal["auto", "compliance", "direct"] = "auto",
    ) -> None:
        check_operator(operator)
        self.solid = solid
        self.boundary = boundary
        self.chain = BoundaryChain(solid, boundary, upstream_point_m)
        self.opposite_wall_m = np.asarray(opposite_wall_m, dtype=float)
        self.curved: CurvedChannel = curved_channel(self.chain.points_m, self.opposite_wall_m,
                                                     polygon_m, source="channel")
        self.x_m: FloatArray = self.curved.s_m
        self.h_rest_m: FloatArray = self.curved.gap_m
        self.width_m = width_m
        self.inlet_height_m = float(self.h_rest_m[0] if inlet_height_m is None
                                    else inlet_height_m)
        n = self.x_m.size
        e = self.curved.direction
        rows = np.concatenate([np.arange(n), np.arange(n)])
        cols = np.concatenate([self.chain.dofs_x, self.chain.dofs_y])
        self.sampling = sp.csr_matrix((np.concatenate([e[0], e[1]]), (rows, cols)),
                                      shape=(n, solid.ndofs_u))
        self.load_operator = chain_pressure_operator(solid, self.chain).tocsc()
        self.reference_pressure_Pa = float(reference_pressure_Pa)
        self.reference_load = unit_pressure_load(solid, reference_boundaries)
        self.operator = operator
        self.solves = 0
        self._compliance: FloatArray | None = None
        self._d_ref: FloatArray | None = None
        if operator == "compliance":
            self._compliance = self.compliance_matrix()

    def _ref(self) -> FloatArray:
        return self.reference_pressure_Pa * self.reference_load

    def scale_reference(self, factor: float) -> None:
        """The gap change under ``p_ref`` (:meth:`_offset`, computed with this wall's solid if
        not yet) times ``factor``, as a new array (a shallow copy shares the old one)."""
        self._d_ref = np.asarray(self._offset() * factor)

    def _offset(self) -> FloatArray:
        """``d_ref`` (m): the gap change under ``p_ref`` on the reference faces alone."""
        if self._d_ref is None:
            if self.reference_pressure_Pa != 0.0 and np.any(self.reference_load):
                self._d_ref = np.asarray(
                    self.sampling @ self.solid.solve(self._ref()).displacement)
                self.solves += 1
            else:
                self._d_ref = np.zeros(self.x_m.size)
        return self._d_ref

    def displacement(self, pressure_Pa: FloatArray,
                     shear_Pa: FloatArray | None = None) -> FloatArray:
        """Gap reduction ``d`` (m) for the wall pressure (Pa) on the grid."""
        if self._compliance is not None:
            return np.asarray(self._compliance @ pressure_Pa + self._offset())
        return np.asarray(self.sampling @ self.state(pressure_Pa).displacement)

    def state(self, pressure_Pa: FloatArray, shear_Pa: FloatArray | None = None) -> SolidState:
        """The full solid state for a wall pressure on the grid (and ``p_ref`` elsewhere)."""
        self.solves += 1
        return self.solid.solve(self.load_operator @ pressure_Pa + self._ref())

    def station_points_m(self) -> FloatArray:
        """The stations' points on the wetted surface at rest (2, n) (m): the chain's nodes."""
        return np.asarray(self.chain.points_m)

    def solid_state(self, fluid: FluidSolution, state: FloatArray) -> SolidState:
        """The solid state under the fluid's pressure (and ``p_ref`` elsewhere)."""
        return self.state(fluid.pressure_Pa - self.tissue_pressure_Pa)

    def gap_change(self, displacement: FloatArray) -> FloatArray:
        """``d = S u`` (m) for a displacement-dof vector."""
        return np.asarray(self.sampling @ displacement)
