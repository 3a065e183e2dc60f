r"""Frictionless unilateral contact of a linear solid with a rigid straight wall.

The rigid wall is the line ``n·x = c`` with unit normal ``n`` pointing from the wall into the
body. A candidate node ``i`` (a node of the boundary that may touch) has the signed gap

.. math::  g_i = n·(x_i + u_i) − c \ge 0 ,

carries a normal contact force ``λ_i n`` (N/m, per unit depth, pushing the body away from the
wall) and the Signorini conditions hold node by node:

.. math::  g_i \ge 0, \quad λ_i \ge 0, \quad λ_i g_i = 0 .

The solid is linear, so ``u = u_free + K⁻¹ N λ`` and the gaps are affine in the forces,
``g = g_free + M λ`` with ``M = Nᵀ (K⁻¹)_ΓΓ N`` the normal flexibility of the candidates
(symmetric positive definite once the clamped nodes are left out), taken from one
interface-last factorisation (:meth:`LinearElasticSolid.flexibility`). The linear
complementarity problem is solved by the primal–dual active set method (Hintermüller, Ito &
Kunisch 2002, a semi-smooth Newton method): the active set ``A = {i : λ_i − c_s g_i > 0}``,
``g_A = 0`` and ``λ_I = 0`` solved exactly, repeated until the set no longer changes; finite
for a P-matrix ``M``. Nothing is penalised: the answer satisfies the conditions to round-off,
which :func:`solve_lcp` checks before returning.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import skfem

from ..errors import ContactError
from .base import SolidState
from .linear import LinearElasticSolid


@dataclass(frozen=True)
class LCPSolution:
    """``λ ≥ 0`` with ``g = q + M λ ≥ 0`` and ``λ·g = 0``.

    Attributes
    ----------
    force : (m,) array
        ``λ`` (units of ``q`` divided by those of ``M``).
    gap : (m,) array
        ``g = q + M λ`` (units of ``q``).
    active : (m,) bool array
        The contact set ``{λ_i > 0}`` (as solved: ``g_i = 0`` there).
    iterations : int
        Active-set iterations.
    """

    force: np.ndarray
    gap: np.ndarray
    active: np.ndarray
    iterations: int


def solve_lcp(matrix: np.ndarray, q: np.ndarray, tolerance: float = 1e-10,
              max_iterations: int = 100) -> LCPSolution:
    """The linear complementarity problem ``g = q + M λ ≥ 0, λ ≥ 0, λ·g = 0`` by the
    primal–dual active set method (module docstring).

    ``M`` (m, m) should be a P-matrix (e.g. symmetric positive definite). The result is
    checked: ``min λ``, ``min g`` and ``max |λ_i g_i|`` no worse than ``−tolerance·scale``
    (scales: ``max |q|`` for gaps, ``max |q| / max diag M`` for forces).

    Raises
    ------
    ContactError
        The active set cycled for ``max_iterations`` iterations, or the check fails.
    ValueError
        Shapes that do not match.
    """
    m_ = np.asarray(matrix, dtype=float)
    q = np.asarray(q, dtype=float)
    n = q.size
    if m_.shape != (n, n) or q.ndim != 1:
        raise ValueError(f"matrix must be (m, m) and q (m,), got {m_.shape} and {q.shape}")
    if n == 0:
        return LCPSolution(np.zeros(0), np.zeros(0), np.zeros(0, bool), 0)
    diag = np.diag(m_)
    if np.any(diag <= 0):
        raise ContactError("the contact flexibility has a non-positive diagonal entry (a "
                           "candidate node that cannot move: leave clamped nodes out)")
    c_s = 1.0 / float(np.max(diag))  # gap → force scale of the active-set test
    lam = np.zeros(n)
    gap = q.copy()
    active = gap < 0
    it = 0
    for _ in range(max_iterations):
        it += 1
        lam = np.zeros(n)
        if np.any(active):
            a = np.flatnonzero(active)
            lam[a] = np.linalg.solve(m_[np.ix_(a, a)], -q[a])
        gap = q + m_ @ lam
        new = lam - c_s * gap > 0
        if np.array_equal(new, active):
            break
        active = new
    else:
        raise ContactError(f"contact: the active set still changed after {max_iterations} "
                           f"iterations ({int(np.sum(active))} of {n} nodes active)")
    g_scale = max(float(np.max(np.abs(q))), 1e-300)
    f_scale = g_scale * c_s
    worst = (float(-np.min(lam)) / f_scale, float(-np.min(gap)) / g_scale,
             float(np.max(np.abs(lam * gap))) / (f_scale * g_scale))
    if max(worst) > tolerance:
        raise ContactError(
            f"contact: the Signorini conditions fail after {it} active-set iterations: "
            f"negative force {worst[0]:.3g}, penetration {worst[1]:.3g}, complementarity "
            f"{worst[2]:.3g} (relative; tolerance {tolerance:g})")
    return LCPSolution(lam, gap, lam > 0, it)


@dataclass(frozen=True)
class ContactSolution:
    """A linear solid pressed on a rigid wall.

    Attributes
    ----------
    state : SolidState
        The displacement (m) and solid pressure (Pa) with the contact forces applied.
    nodes_m : (2, m) array
        The candidate nodes at rest (m).
    force_N_m : (m,) array
        Normal contact force per node (N/m: per unit depth), ≥ 0.
    gap_m : (m,) array
        Signed gap to the wall after deformation (m), ≥ 0; 0 where in contact.
    pressure_Pa : (m,) array
        Contact pressure at the candidate nodes (Pa): the nodal forces divided out by the
        boundary mass matrix (the traction whose consistent nodal forces they are).
    active : (m,) bool array
        Nodes in contact.
    iterations : int
        Active-set iterations.
    """

    state: SolidState
    nodes_m: np.ndarray
    force_N_m: np.ndarray
    gap_m: np.ndarray
    pressure_Pa: np.ndarray
    active: np.ndarray
    iterations: int

    @property
    def total_force_N_m(self) -> float:
        """``Σ λ_i`` (N/m)."""
        return float(np.sum(self.force_N_m))


def _boundary_nodes(solid: LinearElasticSolid, boundary: str,
                    exclude: str | None) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  skfem.FacetBasis]:
    """Scalar P2 dofs of ``boundary`` (without those on ``exclude``), their (x, y)
    displacement dofs (2, m), locations (2, m), and the scalar facet basis."""
    mesh = solid.mesh
    facets = mesh.boundaries[boundary]
    fb = skfem.FacetBasis(mesh, skfem.ElementTriP2(), facets=facets)
    scalar = np.unique(fb.get_dofs(facets).flatten())
    if exclude is not None:
        scalar = np.setdiff1d(scalar, fb.get_dofs(mesh.boundaries[exclude]).flatten())
    nv = mesh.nvertices
    bu = solid.basis_u
    vec = np.empty((2, scalar.size), dtype=np.int64)
    at_vertex = scalar < nv
    vec[:, at_vertex] = bu.nodal_dofs[:, scalar[at_vertex]]
    vec[:, ~at_vertex] = bu.facet_dofs[:, scalar[~at_vertex] - nv]
    return scalar, vec, fb.doflocs[:, scalar], fb


def contact_with_line(solid: LinearElasticSolid, load: np.ndarray, boundary: str,
                      normal: tuple[float, float], offset_m: float,
                      exclude: str | None = None, tolerance: float = 1e-10) -> ContactSolution:
    """Solve the solid under ``load`` with frictionless contact of ``boundary``'s nodes
    against the rigid line ``n·x = offset_m`` (module docstring).

    Parameters
    ----------
    solid : LinearElasticSolid
        The factorised solid (its flexibility on the candidates is computed here).
    load : (ndofs,) array
        Load vector without contact (N/m per dof, as for :meth:`LinearElasticSolid.solve`).
    boundary : str
        The boundary whose nodes may touch.
    normal : (2,) tuple
        Unit normal of the wall, pointing from the wall into the body.
    offset_m : float
        ``c`` in ``n·x = c`` (m).
    exclude : str, optional
        A boundary whose nodes are left out (e.g. the clamped one, which cannot move).

    Raises
    ------
    ContactError
        The active-set method failed (:func:`solve_lcp`).
    ValueError
        A normal that is not a unit vector.
    """
    n = np.asarray(normal, dtype=float)
    if n.shape != (2,) or abs(float(np.hypot(*n)) - 1.0) > 1e-12:
        raise ValueError(f"normal must be a unit 2-vector, got {normal!r}")
    scalar, vec, xy, fb = _boundary_nodes(solid, boundary, exclude)
    free = solid.solve(load)
    u = free.displacement
    g_free = n @ (xy + u[vec]) - offset_m
    flex = solid.flexibility(vec.ravel())  # (2m, 2m), x dofs first then y dofs
    m = scalar.size
    nn = (n[0] ** 2 * flex[:m, :m] + n[0] * n[1] * (flex[:m, m:] + flex[m:, :m])
          + n[1] ** 2 * flex[m:, m:])
    nn = 0.5 * (nn + nn.T)
    lcp = solve_lcp(nn, g_free, tolerance)
    total = np.array(load, dtype=float, copy=True)
    np.add.at(total, vec[0], n[0] * lcp.force)
    np.add.at(total, vec[1], n[1] * lcp.force)
    state = solid.solve(total)
    gap = n @ (xy + state.displacement[vec]) - offset_m
    mass = skfem.BilinearForm(lambda u_, v_, w_: u_ * v_).assemble(fb).tocsr()
    block = mass[scalar][:, scalar].toarray()
    pressure = np.linalg.solve(block, lcp.force)
    return ContactSolution(state, xy, lcp.force, gap, pressure, lcp.active, lcp.iterations)
