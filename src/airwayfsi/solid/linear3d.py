r"""Linear elastic solid in 3D: Taylor–Hood tetrahedra (P2 displacement, P1 pressure), SI units.

The same mixed u–p form as the plane-strain solid (:mod:`.linear`), on tetrahedra: find
``(u, p)``, ``u`` vector P2 (m) and ``p = −λ ∇·u`` continuous P1 (Pa), with

.. math::

    \int 2\mu\,\varepsilon(u):\varepsilon(v) - \int p\,\nabla\cdot v &= \ell(v), \\
    -\int q\,\nabla\cdot u - \int \frac{p\,q}{\lambda} &= 0 ,

``u = 0`` on clamped faces, one component fixed on roller faces and the traction ``t = −p n``
(``n`` the outward normal, ``p`` in Pa) on loaded faces. It stays accurate as ``ν → 0.5`` (no
volumetric locking); on a :class:`skfem.MeshTet2` (curved quadratic tetrahedra, e.g.
:func:`~airwayfsi.geometry.extrude.extrude_mesh`) the P2 basis is isoparametric.

:class:`LinearElasticSolid3D` reuses the plane-strain solid's equilibrated factorisation,
solves, and Schur-complement flexibility (:meth:`~.linear.LinearElasticSolid.flexibility`); in
3D the factorisation always uses a METIS nested-dissection ordering (a minimum-degree ordering
fills several times more on tetrahedra). Loads here are functions of ``(x, y, z)``, and a
pressure given at stations ``x_i`` on spanwise bands ``z_j ≤ z < z_{j+1}`` (the fluid's strips)
has its own load operator (:meth:`LinearElasticSolid3D.band_pressure_operator`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
import scipy.sparse as sp
import skfem
from scipy.sparse.linalg import SuperLU

from .base import SolidState
from .linear import (
    FACET_INTORDER,
    ElasticMaterial,
    LinearElasticSolid,
    _PermutedLU,
    hat_weights,
    pressure_traction_form,
)

__all__ = ["LinearElasticSolid3D", "PressureFunction3D"]

#: A pressure field ``p(x, y, z)`` (Pa) evaluated at arrays of coordinates (m).
PressureFunction3D = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def taylor_hood_blocks(basis_u: skfem.CellBasis, basis_p: skfem.CellBasis, lam: float,
                       mu: float) -> tuple[tuple[sp.csr_matrix, sp.csr_matrix],
                                           tuple[sp.csr_matrix, sp.csr_matrix]]:
    r"""The blocks ``((A, Bᵀ), (B, C))`` of the mixed system, assembled from the scalar P2
    gradients in one contraction per block (scikit-fem's form assembly loops over the 30 × 30
    pairs of vector basis functions in Python: 11.5 s against 1.9 s for the whole solid at 30k
    unknowns, benchmarks/RESULTS.md §15):

    .. math::

        A_{ia,jb} = \int \mu\,(\delta_{ab}\,\nabla\phi_i\cdot\nabla\phi_j
                    + \partial_b\phi_i\,\partial_a\phi_j), \quad
        B_{k,jb} = -\int \psi_k\,\partial_b\phi_j, \quad
        C_{kl} = -\int \psi_k\psi_l/\lambda ,

    ``φ`` the scalar P2 and ``ψ`` the P1 functions, ``a, b`` displacement components; the
    same matrices as :func:`~.linear.deviatoric_form`, :data:`~.linear.negative_divergence_form`
    and :func:`~.linear.compliance_form` (to round-off)."""
    mesh = basis_u.mesh
    bs = basis_u.with_element(type(basis_u.elem.elem)())  # scalar P2, same quadrature
    dim = mesh.dim()
    grads = np.stack([np.asarray(bs.basis[i][0].grad) for i in range(bs.Nbfun)])  # (n,d,e,q)
    psi = np.stack([np.asarray(basis_p.basis[k][0]) for k in range(basis_p.Nbfun)])
    dx = np.asarray(bs.dx)  # (e, q)
    # the vector dof of (scalar dof s, component a)
    vec = np.empty((dim, bs.N), dtype=np.int64)
    vec[:, bs.nodal_dofs[0]] = basis_u.nodal_dofs
    if bs.edge_dofs.size:
        vec[:, bs.edge_dofs[0]] = basis_u.edge_dofs
    if bs.facet_dofs.size:
        vec[:, bs.facet_dofs[0]] = basis_u.facet_dofs
    dofs = vec[:, bs.element_dofs]  # (d, n, e)
    lap = np.einsum("icep,jcep,ep->eij", grads, grads, dx)
    cross = np.einsum("ibep,jaep,ep->eiajb", grads, grads, dx)
    local = mu * cross
    for a in range(dim):
        local[:, :, a, :, a] += mu * lap
    n = bs.Nbfun
    rows = np.broadcast_to(dofs.transpose(2, 1, 0)[:, :, :, None, None], (dofs.shape[2], n, dim,
                                                                          n, dim))
    cols = np.broadcast_to(dofs.transpose(2, 1, 0)[:, None, None, :, :], rows.shape)
    N = basis_u.N
    A = sp.coo_matrix((local.ravel(), (rows.ravel(), cols.ravel())), shape=(N, N)).tocsr()
    pd = basis_p.element_dofs  # (m, e)
    bl = -np.einsum("kep,jbep,ep->ekjb", psi, grads, dx)
    m = basis_p.Nbfun
    brow = np.broadcast_to(pd.T[:, :, None, None], (pd.shape[1], m, n, dim))
    bcol = np.broadcast_to(dofs.transpose(2, 1, 0)[:, None, :, :], brow.shape)
    B = sp.coo_matrix((bl.ravel(), (brow.ravel(), bcol.ravel())), shape=(basis_p.N, N)).tocsr()
    cl = -np.einsum("kep,lep,ep->ekl", psi, psi, dx) / lam
    crow = np.broadcast_to(pd.T[:, :, None], (pd.shape[1], m, m))
    ccol = np.broadcast_to(pd.T[:, None, :], crow.shape)
    C = sp.coo_matrix((cl.ravel(), (crow.ravel(), ccol.ravel())),
                      shape=(basis_p.N, basis_p.N)).tocsr()
    return (A, sp.csr_matrix(B.T)), (B, C)


class LinearElasticSolid3D(LinearElasticSolid):
    """3D linear elastic solid (Taylor–Hood tetrahedra), assembled and factorised once.

    Parameters
    ----------
    mesh : skfem.MeshTet1 or skfem.MeshTet2
        Tetrahedral mesh (m) with named boundary facets.
    material : ElasticMaterial
        ``E`` (Pa) and ``ν`` (``ν ≠ 0``).
    clamped : sequence of str
        Boundaries with ``u = 0``.
    roller : mapping, optional
        Boundary name → displacement component (0, 1, 2 for ``u_x, u_y, u_z``) fixed to zero
        there (e.g. ``w = 0`` on the end faces: plane strain).
    lazy : bool
        Defer the factorisation to the first solve.

    Attributes
    ----------
    ndofs, ndofs_u : int
        Unknowns in all and displacement unknowns (first in full vectors).
    basis_u, basis_p : skfem.CellBasis
        Vector P2 and scalar P1 bases.
    stiffness : scipy.sparse.csr_matrix
        Full system matrix (displacement rows in N/m).

    Raises
    ------
    TypeError
        If ``mesh`` is not tetrahedral.
    ValueError
        Unknown boundary (the message lists the available ones), bad roller component, or
        ``ν = 0``.
    """

    def __init__(self, mesh: skfem.Mesh, material: ElasticMaterial, clamped: Sequence[str],
                 roller: Mapping[str, int] | None = None, lazy: bool = False) -> None:
        if not isinstance(mesh, skfem.MeshTet1):
            raise TypeError(f"mesh must be a skfem.MeshTet1 or MeshTet2, got "
                            f"{type(mesh).__name__}")
        if isinstance(clamped, str):
            clamped = [clamped]
        roller = {} if roller is None else dict(roller)
        self.mesh = mesh
        self.material = material
        self.element = "taylor-hood"
        self.modulus_factor = None
        for name in [*clamped, *roller]:
            self._facets(name)
        for name, comp in roller.items():
            if comp not in (0, 1, 2):
                raise ValueError(f"roller[{name!r}] must be 0 (u_x), 1 (u_y) or 2 (u_z), got "
                                 f"{comp!r}")
        lam, mu = material.lame_lambda_Pa, material.shear_modulus_Pa
        if lam == 0.0:
            raise ValueError("poisson_ratio must be != 0 for the Taylor-Hood solid (1/lambda)")
        self._elem_u = skfem.ElementVector(skfem.ElementTetP2())
        self.basis_u = skfem.CellBasis(mesh, self._elem_u)
        self.basis_p = self.basis_u.with_element(skfem.ElementTetP1())
        K = sp.bmat(list(map(list, taylor_hood_blocks(self.basis_u, self.basis_p, lam, mu))),
                    format="csr")
        self.ndofs_u = int(self.basis_u.N)
        self.ndofs = int(K.shape[0])
        nodes = np.empty(self.ndofs, dtype=np.int64)  # mesh node of every dof: vertices, edges
        nodes[self.basis_u.nodal_dofs] = np.arange(mesh.nvertices)[None, :]
        nodes[self.basis_u.edge_dofs] = mesh.nvertices + np.arange(mesh.nedges)[None, :]
        nodes[self.ndofs_u + self.basis_p.nodal_dofs] = np.arange(mesh.nvertices)[None, :]
        self._dof_nodes = nodes
        fixed = [self.basis_u.get_dofs(self._facets(n)).flatten() for n in clamped]
        fixed += [self.basis_u.get_dofs(self._facets(n)).keep([f"u^{c + 1}"]).flatten()
                  for n, c in roller.items()]
        self.dirichlet_dofs = np.unique(np.concatenate([np.zeros(0, dtype=np.int64), *fixed]))
        self._free = np.setdiff1d(np.arange(self.ndofs), self.dirichlet_dofs)
        self.stiffness = K
        self.n_factorizations = 0
        self._facet_bases: dict[str, skfem.FacetBasis] = {}
        self._p1_projection = None
        self._lu_cache: SuperLU | _PermutedLU | None = None if lazy else self._factorise(K)

    def _factorise(self, K: sp.csr_matrix, last: np.ndarray | None = None
                   ) -> SuperLU | _PermutedLU:
        """The plane-strain solid's factorisation, always with a nested-dissection ordering
        (``last`` empty when no dofs are asked last)."""
        return super()._factorise(K, np.zeros(0, dtype=np.int64) if last is None else last)

    def facet_basis(self, facets: np.ndarray) -> skfem.FacetBasis:
        """Displacement basis on boundary facets (quadrature order ``FACET_INTORDER``)."""
        return skfem.FacetBasis(self.mesh, self._elem_u, facets=facets, intorder=FACET_INTORDER)

    def pressure_load_xyz(self, boundary: str, pressure: PressureFunction3D) -> np.ndarray:
        r"""Consistent load (N) of the traction ``t = −p(x, y, z) n`` on ``boundary``:
        :math:`f_i = \int_\Gamma -p\,n\cdot\phi_i\,dA`, shape ``(ndofs,)``. (The inherited
        :meth:`pressure_load` takes a ``p(x, y)`` constant along ``z``.)"""
        fb = self._facet_basis(boundary)
        x = np.asarray(fb.global_coordinates())
        p = np.broadcast_to(np.asarray(pressure(x[0], x[1], x[2]), dtype=float), x.shape[1:])
        return self._full(pressure_traction_form.assemble(fb, p=p))

    def band_pressure_operator(self, boundary: str, x_nodes: np.ndarray,
                               z_edges: np.ndarray) -> sp.csr_matrix:
        """``G`` (ndofs, n_bands·m) (N per Pa): column ``j·m + i`` is the load of the traction
        ``−p n`` with ``p = hat_i(x)`` (piecewise linear on the stations ``x_nodes`` (m,),
        constant beyond the ends) on the band ``z_edges[j] ≤ z < z_edges[j+1]`` and 0 elsewhere.

        Raises ``ValueError`` if a facet of ``boundary`` straddles a band edge (the bands must
        follow the mesh) or lies outside the bands.
        """
        x_nodes = np.asarray(x_nodes, dtype=float)
        z_edges = np.asarray(z_edges, dtype=float)
        if x_nodes.ndim != 1 or x_nodes.size == 0 or np.any(np.diff(x_nodes) <= 0.0):
            raise ValueError("x_nodes must be a non-empty, strictly increasing 1D array")
        if z_edges.ndim != 1 or z_edges.size < 2 or np.any(np.diff(z_edges) <= 0.0):
            raise ValueError("z_edges must be at least two strictly increasing values")
        fb = self._facet_basis(boundary)
        n = -np.asarray(fb.normals)
        nq_total = fb.dx.size
        cols = np.arange(nq_total).reshape(fb.dx.shape)
        rows_l, cols_l, vals_l = [], [], []
        for i in range(fb.Nbfun):
            phi = np.asarray(fb.basis[i][0])
            vals_l.append((np.einsum("ifq,ifq->fq", n, phi) * fb.dx).ravel())
            rows_l.append(np.broadcast_to(fb.element_dofs[i][:, None], fb.dx.shape).ravel())
            cols_l.append(cols.ravel())
        L = sp.csr_matrix((np.concatenate(vals_l), (np.concatenate(rows_l),
                                                    np.concatenate(cols_l))),
                          shape=(self.ndofs, nq_total))
        xq = np.asarray(fb.global_coordinates())
        band = np.searchsorted(z_edges, xq[2], side="right") - 1  # (nfacets, nqp)
        if np.any(band != band[:, :1]) or np.any((band < 0) | (band >= z_edges.size - 1)):
            raise ValueError(f"band_pressure_operator: the facets of {boundary!r} must each lie "
                             f"in one band of z_edges (m) {z_edges}")
        m = x_nodes.size
        H = hat_weights(xq[0].ravel(), x_nodes).tocoo()
        shift = m * band.ravel()[H.row]
        Hb = sp.csr_matrix((H.data, (H.row, H.col + shift)),
                           shape=(nq_total, m * (z_edges.size - 1)))
        return sp.csr_matrix(L @ Hb)

    def boundary_nodes(self, boundary: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """P2 nodes on a boundary (vertices and edge midpoints of its facets): points (3, m)
        (m) sorted by ``z``, then ``x``, then ``y``, and the dofs of ``u_x`` and ``u_y`` (m,)
        (``u_z``'s are ``dofs_x + 2`` in scikit-fem's interleaved numbering, see
        :meth:`node_dofs`)."""
        dofs = self.node_dofs(boundary)
        return self.basis_u.doflocs[:, dofs[0]], dofs[0], dofs[1]

    def node_dofs(self, boundary: str) -> np.ndarray:
        """Dofs (3, m) of ``(u_x, u_y, u_z)`` at the P2 nodes of a boundary, ordered as
        :meth:`boundary_nodes`."""
        facets = self._facets(boundary)
        b = self.basis_u
        verts = np.unique(self.mesh.facets[:, facets])
        edges = np.unique(self.mesh.f2e[:, facets])
        dofs = np.hstack((b.nodal_dofs[:, verts], b.edge_dofs[:, edges]))
        pts = b.doflocs[:, dofs[0]]
        order = np.lexsort((pts[1], pts[0], pts[2]))
        return np.asarray(dofs[:, order])

    def vertex_fields(self, state: SolidState) -> tuple[np.ndarray, np.ndarray]:
        """Displacement (3, nverts) (m) and solid pressure (nverts,) (Pa) at the vertices."""
        u = np.asarray(state.displacement)
        bp = self.basis_p
        assert state.pressure is not None and bp is not None
        return u[self.basis_u.nodal_dofs], np.asarray(state.pressure)[bp.nodal_dofs[0]]

    def node_displacement(self, state: SolidState) -> tuple[np.ndarray, np.ndarray]:
        """Geometry nodes (3, nv + nedges) (m) and the P2 displacement there (3, ·) (m):
        vertices first, then one node per edge (for quadratic VTU cells)."""
        u = np.asarray(state.displacement)
        b = self.basis_u
        dofs = np.hstack((b.nodal_dofs, b.edge_dofs))
        return b.doflocs[:, dofs[0]], u[dofs]
