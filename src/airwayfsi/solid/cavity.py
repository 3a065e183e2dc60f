r"""A linear solid enclosing an incompressible fluid: the area of its cavity is conserved.

A 2D solid (plane strain) with a cavity filled with an incompressible fluid (the in-vitro
tongue: a latex ring around its water core). The fluid's pressure :math:`\lambda` (Pa) acts on
the cavity boundary :math:`\Gamma_c` as the traction :math:`-\lambda\,n` (``n`` the solid's
outward normal, pointing into the cavity), and it is the Lagrange multiplier of the
constraint that the cavity's area does not change. To first order (small deformations) the
area change is

.. math::  \Delta A(u) = \oint_{\Gamma_c} u\cdot n_c\,ds = -\int_{\Gamma_c} u\cdot n\,ds
           = g^T u , \qquad g_i = \int_{\Gamma_c} -n\cdot\phi_i\,ds ,

(m² per unit depth) where ``g`` is also the load of a unit pressure on the cavity (N/m per Pa),
so the bordered system is symmetric:

.. math::

    \begin{pmatrix} K & -g \\ -g^T & 0 \end{pmatrix}
    \begin{pmatrix} x \\ \lambda \end{pmatrix}
    = \begin{pmatrix} f \\ -\Delta A_0 \end{pmatrix} .

Its ``ndofs`` is the base solid's plus one: the last entry of a load vector is ``−ΔA₀`` (m²),
the imposed area change. It is solved with the base solid's factorisation and one extra solve,
``w = K⁻¹ g``, ``s = gᵀw`` (the cavity's area compliance, m² per Pa):
``x = K⁻¹f + λ w`` with ``λ = (ΔA₀ − gᵀK⁻¹f)/s``; and the flexibility on interface dofs Γ (the
compliance operator of a wall) is the base's with a rank-one correction,

.. math::  (\mathcal{K}^{-1})_{\Gamma\Gamma} = (K^{-1})_{\Gamma\Gamma} - w_\Gamma w_\Gamma^T / s .

**Pre-pressure.** A load on the cavity boundary (:meth:`FilledCavitySolid.pressure_load` or
:meth:`~FilledCavitySolid.boundary_pressure_operator` on it) is the pressure the fluid had
when it was sealed: its last entry is ``−wᵀf``, the area change that load causes freely, so the
sealed area includes it. A pre-pressure ``p₀`` thus inflates the cavity by ``p₀ s`` and further
loads keep that area; the fluid's pressure is then ``p₀ + λ``, with ``λ`` the multiplier the
solve returns (:attr:`~airwayfsi.solid.SolidState.cavity_pressure_Pa`).

What is conserved exactly (to round-off) is the linearised area ``A₀ + gᵀu``; the area of the
deformed cavity (:meth:`FilledCavitySolid.cavity_area`) differs from it at second order in
``|u|/R``, the linear model's own error.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp
import skfem

from ..errors import SolveError
from .base import PressureFunction, SolidState
from .linear import LinearElasticSolid
from .linear3d import LinearElasticSolid3D

__all__ = ["FilledCavitySolid", "cavity_loop_dofs", "enclosed_volume_p2", "polygon_area_p2",
           "polygon_area_p2_gradient"]


def polygon_area_p2(nodes_m: np.ndarray) -> float:
    r"""Area (m²) enclosed by a closed chain of quadratic edges, counter-clockwise positive.

    ``A = ½ ∮ (x y' − y x') dt`` on each edge ``P(t) = Σ_a P_a φ_a(t)`` (nodes at t = 0, ½, 1),
    by 3-point Gauss–Legendre (exact: the integrand is a quadratic in t).

    Parameters
    ----------
    nodes_m : numpy.ndarray
        Shape (2, 2k): vertex, mid-node, vertex, mid-node, … around the loop (m); the chain
        closes from the last mid-node back to the first vertex.
    """
    p = np.asarray(nodes_m, dtype=float)
    k = p.shape[1] // 2
    i = 2 * np.arange(k)
    p0, pm, p1 = p[:, i], p[:, i + 1], p[:, (i + 2) % p.shape[1]]
    t = 0.5 + 0.5 * np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])
    w = np.array([5.0, 8.0, 5.0]) / 18.0
    phi = np.vstack([(1 - t) * (1 - 2 * t), 4 * t * (1 - t), t * (2 * t - 1)])
    dphi = np.vstack([4 * t - 3, 4 - 8 * t, 4 * t - 1])
    pts = np.stack([p0, pm, p1])  # (3, 2, k)
    x = np.einsum("aq,adk->dkq", phi, pts)
    dx = np.einsum("aq,adk->dkq", dphi, pts)
    return float(0.5 * np.sum(w * (x[0] * dx[1] - x[1] * dx[0])))


def polygon_area_p2_gradient(nodes_m: np.ndarray) -> np.ndarray:
    r"""The derivative of :func:`polygon_area_p2` with respect to the nodes, shape (2, 2k)
    (m² per m): ``∂A/∂x_a = ½ ∮ (φ_a y' − φ_a' y) dt``, ``∂A/∂y_a = ½ ∮ (φ_a' x − φ_a x') dt``
    on each edge, by the same exact 3-point rule."""
    p = np.asarray(nodes_m, dtype=float)
    n = p.shape[1]
    k = n // 2
    i = 2 * np.arange(k)
    idx = np.stack([i, i + 1, (i + 2) % n])  # (3, k) node of each edge's local node a
    t = 0.5 + 0.5 * np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])
    w = np.array([5.0, 8.0, 5.0]) / 18.0
    phi = np.vstack([(1 - t) * (1 - 2 * t), 4 * t * (1 - t), t * (2 * t - 1)])
    dphi = np.vstack([4 * t - 3, 4 - 8 * t, 4 * t - 1])
    pts = p[:, idx]  # (2, 3, k)
    x = np.einsum("aq,dak->dkq", phi, pts)
    dx = np.einsum("aq,dak->dkq", dphi, pts)
    gx = 0.5 * (np.einsum("q,aq,kq->ak", w, phi, dx[1])
                - np.einsum("q,aq,kq->ak", w, dphi, x[1]))
    gy = 0.5 * (np.einsum("q,aq,kq->ak", w, dphi, x[0])
                - np.einsum("q,aq,kq->ak", w, phi, dx[0]))
    out = np.zeros((2, n))
    np.add.at(out[0], idx, gx)
    np.add.at(out[1], idx, gy)
    return out


def cavity_loop_dofs(mesh: skfem.Mesh, basis_u: skfem.CellBasis, facets: np.ndarray,
                     name: str) -> tuple[np.ndarray, np.ndarray]:
    """The u_x and u_y dofs of a P2 vector basis at the nodes of a closed chain of facets, in
    order (vertex, mid-node, vertex, …); ``name`` names the chain in the error.

    Raises ``ValueError`` unless the facets form one closed curve."""
    b = basis_u
    adj: dict[int, list[tuple[int, int]]] = {}
    for f in facets.tolist():
        v0, v1 = int(mesh.facets[0, f]), int(mesh.facets[1, f])
        adj.setdefault(v0, []).append((f, v1))
        adj.setdefault(v1, []).append((f, v0))
    if not adj or any(len(lst) != 2 for lst in adj.values()):
        raise ValueError(f"the cavity {name} must be one closed curve")
    start = min(adj)
    v, prev = start, -1
    dx: list[int] = []
    dy: list[int] = []
    for _ in range(facets.size):
        f, w = next((f, w) for f, w in adj[v] if f != prev)
        dx += [int(b.nodal_dofs[0, v]), int(b.facet_dofs[0, f])]
        dy += [int(b.nodal_dofs[1, v]), int(b.facet_dofs[1, f])]
        prev, v = f, w
    if v != start:
        raise ValueError(f"the cavity {name} must be one closed curve")
    return np.array(dx), np.array(dy)


#: Six-point quadrature on the unit triangle, exact for degree 4 (Strang–Fix): points (ξ, η)
#: and weights summing to the triangle's area 1/2.
_TRI_A, _TRI_B = 0.445948490915965, 0.091576213509771
_TRI_XI = np.array([[_TRI_A, 1 - 2 * _TRI_A, _TRI_A, _TRI_B, 1 - 2 * _TRI_B, _TRI_B],
                    [_TRI_A, _TRI_A, 1 - 2 * _TRI_A, _TRI_B, _TRI_B, 1 - 2 * _TRI_B]])
_TRI_W = 0.5 * np.array([0.223381589678011] * 3 + [0.109951743655322] * 3)


def _p2_triangle_shape(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quadratic triangle shape functions (6, q) and their ξ, η derivatives at points (2, q):
    vertices 0, 1, 2 (λ₀ = 1 − ξ − η, λ₁ = ξ, λ₂ = η), then the edges 01, 12, 02."""
    l1, l2 = xi
    l0 = 1.0 - l1 - l2
    n = np.array([l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1),
                  4 * l0 * l1, 4 * l1 * l2, 4 * l0 * l2])
    z = np.zeros_like(l1)
    dxi = np.array([1 - 4 * l0, 4 * l1 - 1, z, 4 * (l0 - l1), 4 * l2, -4 * l2])
    deta = np.array([1 - 4 * l0, z, 4 * l2 - 1, -4 * l1, 4 * l1, 4 * (l0 - l2)])
    return n, dxi, deta


def enclosed_volume_p2(mesh: skfem.Mesh, basis_u: skfem.CellBasis, facets: np.ndarray,
                       displacement: np.ndarray | None = None) -> float:
    r"""The volume (m³) enclosed by quadratic boundary triangles of a tetrahedral mesh, moved
    by a P2 displacement (``basis_u``'s dofs, (ndofs_u,); at rest if None), on the side away
    from the solid.

    By the divergence theorem with the field ``(x, 0, 0)``,
    :math:`V = \oint x\,n_x\,dA` over the closed surface bounding the volume; the facets given
    are that surface except for planes ``z = const`` (where ``n_x = 0``: the end caps of a
    tube's core, closed by the pipe's side walls). Each facet is oriented so that its normal
    points into the solid (away from the enclosed fluid), and the integrand, of degree 4 on
    the quadratic triangle, is integrated exactly (six points), so the result is the exact
    volume of the deformed P2 surface.
    """
    facets = np.asarray(facets, dtype=np.int64)
    verts = mesh.facets[:, facets]  # (3, nf)
    e01 = _edge_of(mesh, verts[0], verts[1])
    e12 = _edge_of(mesh, verts[1], verts[2])
    e02 = _edge_of(mesh, verts[0], verts[2])
    b = basis_u
    dofs = np.concatenate([b.nodal_dofs[:, verts], b.edge_dofs[:, np.stack([e01, e12, e02])]],
                          axis=1)  # (3 comps, 6 nodes, nf)
    x = b.doflocs[:, dofs[0]]  # (3, 6, nf)
    if displacement is not None:
        x = x + np.asarray(displacement)[dofs]
    n, dxi, deta = _p2_triangle_shape(_TRI_XI)
    xq = np.einsum("cnf,nq->cfq", x, n)
    txi = np.einsum("cnf,nq->cfq", x, dxi)
    teta = np.einsum("cnf,nq->cfq", x, deta)
    normal_x = txi[1] * teta[2] - txi[2] * teta[1]  # (x_ξ × x_η)_x, (nf, q)
    # orientation at rest: the tetrahedron's fourth vertex lies on the solid's side
    p = mesh.p
    tet = mesh.t[:, mesh.f2t[0, facets]]  # (4, nf)
    inside = (tet[:, None, :] == verts[None, :, :]).any(axis=1)  # (4, nf)
    other = tet[np.argmin(inside, axis=0), np.arange(facets.size)]
    a, b1, c = (p[:, verts[i]] for i in range(3))
    nrm = np.cross(b1 - a, c - a, axis=0)
    sign = np.sign(np.einsum("cf,cf->f", nrm, p[:, other] - a))
    return float(np.einsum("f,q,fq,fq->", sign, _TRI_W, xq[0], normal_x))


def _edge_of(mesh: skfem.Mesh, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Indices of the mesh edges joining the vertices ``a`` and ``b`` (arrays)."""
    nv = int(mesh.nvertices)
    edges = np.sort(mesh.edges, axis=0)
    keys = edges[0].astype(np.int64) * nv + edges[1]
    order = np.argsort(keys)
    want = np.minimum(a, b).astype(np.int64) * nv + np.maximum(a, b)
    pos = np.searchsorted(keys[order], want)
    return order[pos]


class FilledCavitySolid:
    """A :class:`~airwayfsi.solid.linear.LinearElasticSolid` whose cavity holds an
    incompressible fluid (module docstring). A :class:`~airwayfsi.solid.LinearSolid`.

    Parameters
    ----------
    base : LinearElasticSolid
        The solid (its constraints must remove every rigid-body motion).
    cavity : str or sequence of str
        The boundaries enclosing the fluid (one closed curve).

    Attributes
    ----------
    base : LinearElasticSolid
        The solid without the fluid.
    cavity : tuple of str
        The cavity boundaries.
    ndofs : int
        ``base.ndofs + 1``: the multiplier (the fluid's pressure, Pa) is the last unknown.
    stiffness : scipy.sparse.csr_matrix
        The bordered matrix (ndofs, ndofs) of the module docstring.
    cavity_load : numpy.ndarray
        ``g`` (base.ndofs,): the load of a unit pressure on the cavity (N/m per Pa); ``gᵀu`` is
        the linearised area change (m²).

    On a 3D base (:class:`~airwayfsi.solid.linear3d.LinearElasticSolid3D`, a tube whose core
    is closed at its ends by planes ``z = const``) the same holds with volumes: ``g`` in N per
    Pa, ``gᵀu`` the linearised volume change (m³), :meth:`cavity_volume` the deformed one.

    Raises
    ------
    ValueError
        Unknown cavity boundary.
    SolveError
        If the cavity's area compliance ``s = gᵀK⁻¹g`` is not positive (a cavity the solid's
        constraints hold rigid, or a singular solid).
    """

    def __init__(self, base: LinearElasticSolid, cavity: str | Sequence[str]) -> None:
        self.base = base
        self.cavity = (cavity,) if isinstance(cavity, str) else tuple(cavity)
        g = np.zeros(base.ndofs)
        for name in self.cavity:
            g += base.pressure_load(name, lambda x, y: np.ones_like(x))
        self.cavity_load = g
        self.mesh = base.mesh
        self.basis_u: skfem.CellBasis = base.basis_u
        self.basis_p = base.basis_p
        self.material = base.material
        self.ndofs_u = base.ndofs_u
        self.ndofs = base.ndofs + 1
        col = sp.csr_matrix(-g[:, None])
        self.stiffness = sp.bmat([[base.stiffness, col], [col.T, None]], format="csr")
        self.dirichlet_dofs = base.dirichlet_dofs
        self._w: np.ndarray | None = None
        self._s = 0.0

    @property
    def element(self) -> str:
        """The base solid's finite element."""
        return self.base.element

    # ------------------------------------------------------------------ the rank-one part

    def _unit_response(self) -> tuple[np.ndarray, float]:
        """``w = K⁻¹ g`` (base.ndofs,) and ``s = gᵀw`` (m² per Pa), computed once."""
        if self._w is None:
            st = self.base.solve(self.cavity_load)
            p = np.zeros(0) if st.pressure is None else st.pressure
            w = np.concatenate([st.displacement, p])
            s = float(self.cavity_load @ w)
            if not (np.isfinite(s) and s > 0.0):
                raise SolveError(f"the cavity {', '.join(self.cavity)} has area compliance "
                                 f"gᵀK⁻¹g = {s:.3g} m²/Pa (must be > 0): the solid's "
                                 "constraints hold it rigid, or the solid is singular")
            self._w, self._s = w, s
        assert self._w is not None
        return self._w, self._s

    @property
    def area_compliance_m2_Pa(self) -> float:
        """``s = gᵀK⁻¹g``: the cavity's area change per unit pressure in it, unsealed
        (m² per Pa, per unit depth)."""
        return self._unit_response()[1]

    def _check(self, load: np.ndarray, ndim: int) -> np.ndarray:
        load = np.asarray(load, dtype=float)
        if load.ndim != ndim or load.shape[0] != self.ndofs:
            want = "(ndofs,)" if ndim == 1 else "(ndofs, k)"
            raise ValueError(
                f"load must have shape {want} with ndofs={self.ndofs}, got {load.shape}")
        return load

    # ------------------------------------------------------------------ solving

    def solve(self, load: np.ndarray) -> SolidState:
        """Solve the bordered system for a load (ndofs,): nodal forces (N/m) and, last,
        ``−ΔA₀`` (m²). Returns the displacement (m), the base's solid pressure (Pa) and the
        multiplier ``λ`` (Pa) as ``cavity_pressure_Pa``."""
        load = self._check(load, 1)
        w, s = self._unit_response()
        st = self.base.solve(load[:-1])
        lam = float((-load[-1] - self.cavity_load[: self.ndofs_u] @ st.displacement) / s)
        nu = self.ndofs_u
        p = None if st.pressure is None else st.pressure + lam * w[nu:]
        return SolidState(st.displacement + lam * w[:nu], p, cavity_pressure_Pa=lam)

    def solve_many(self, loads: np.ndarray) -> np.ndarray:
        """Displacements (ndofs_u, k) (m) for k load columns (ndofs, k)."""
        loads = self._check(loads, 2)
        w, s = self._unit_response()
        u = self.base.solve_many(np.ascontiguousarray(loads[:-1]))
        lam = (-loads[-1] - self.cavity_load[: self.ndofs_u] @ u) / s
        return np.asarray(u + np.outer(w[: self.ndofs_u], lam))

    def flexibility(self, dofs: np.ndarray) -> np.ndarray:
        """``(𝒦⁻¹)_ΓΓ = (K⁻¹)_ΓΓ − w_Γ w_Γᵀ/s`` (m per N/m), dense (m, m), on displacement
        dofs Γ (m,): the base's flexibility with the rank-one correction of the area
        constraint (zero rows and columns at constrained dofs, where ``w`` is zero)."""
        dofs = np.asarray(dofs, dtype=np.int64)
        flex = self.base.flexibility(dofs)
        w, s = self._unit_response()
        wg = w[dofs]
        return np.asarray(flex - np.outer(wg, wg) / s)

    # ------------------------------------------------------------------ loads

    def _bordered(self, f: np.ndarray | sp.spmatrix, boundary: str) -> np.ndarray | sp.csr_matrix:
        """Append the area row: ``−wᵀf`` on a cavity boundary (a pre-pressure), else 0."""
        if boundary not in self.cavity:
            if sp.issparse(f):
                return sp.csr_matrix(sp.vstack([f, sp.csr_matrix((1, f.shape[1]))]))
            return np.concatenate([f, np.zeros((1,) + f.shape[1:])])
        w, _ = self._unit_response()
        if sp.issparse(f):
            return sp.csr_matrix(sp.vstack([f, sp.csr_matrix(-(f.T @ w)[None, :])]))
        return np.concatenate([f, [-(w @ f)]])

    def pressure_load(self, boundary: str, pressure: PressureFunction) -> np.ndarray:
        """Load (ndofs,) of the traction ``−p n`` on a boundary (the base's, bordered: on the
        cavity it is a pre-pressure, module docstring)."""
        return np.asarray(self._bordered(self.base.pressure_load(boundary, pressure), boundary))

    def boundary_pressure_operator(self, boundary: str, x_nodes: np.ndarray) -> sp.csr_matrix:
        """``G`` (ndofs, m): the base's operator with the area row (module docstring)."""
        out = self._bordered(self.base.boundary_pressure_operator(boundary, x_nodes), boundary)
        return sp.csr_matrix(out)

    def boundary_shear_operator(self, boundary: str, x_nodes: np.ndarray) -> sp.csr_matrix:
        """Load (ndofs, m) of a tangential traction: the base's with the area row."""
        out = self._bordered(self.base.boundary_shear_operator(boundary, x_nodes), boundary)
        return sp.csr_matrix(out)

    # ------------------------------------------------------------------ geometry and output

    def area_change(self, displacement: np.ndarray) -> float:
        """The linearised change of the cavity's area ``gᵀu = ∮ u·n_c ds`` (m²)."""
        return float(self.cavity_load[: self.ndofs_u] @ np.asarray(displacement))

    def cavity_volume(self, displacement: np.ndarray | None = None) -> float:
        """3D: the volume (m³) enclosed by the cavity's P2 surface moved by ``displacement``
        (ndofs_u,) (at rest if None) and the planes ``z = const`` closing its ends
        (:func:`enclosed_volume_p2`)."""
        if self.mesh.dim() != 3:
            raise ValueError("cavity_volume is for a 3D solid; use cavity_area in 2D")
        facets = np.concatenate([self.base._facets(n) for n in self.cavity])
        return enclosed_volume_p2(self.mesh, self.basis_u, facets, displacement)

    def cavity_area(self, displacement: np.ndarray | None = None) -> float:
        """The area (m²) enclosed by the cavity's P2 boundary moved by ``displacement``
        (ndofs_u,) (at rest if None): the exact area of the deformed quadratic curve."""
        facets = np.concatenate([self.base._facets(n) for n in self.cavity])
        dx, dy = self._loop_dofs(facets)
        pts = self.basis_u.doflocs[:, dx].copy()
        if displacement is not None:
            u = np.asarray(displacement)
            pts += np.vstack([u[dx], u[dy]])
        return abs(polygon_area_p2(pts))

    def _loop_dofs(self, facets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The u_x and u_y dofs of the nodes of a closed chain of facets, in order (vertex,
        mid-node, vertex, …): :func:`cavity_loop_dofs`."""
        return cavity_loop_dofs(self.mesh, self.basis_u, facets, ", ".join(self.cavity))

    def boundary_nodes(self, boundary: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The base solid's boundary nodes (points (2, m), dofs of u_x and u_y)."""
        return self.base.boundary_nodes(boundary)

    def facet_basis(self, facets: np.ndarray) -> skfem.FacetBasis:
        """The base solid's displacement basis on boundary facets."""
        return self.base.facet_basis(facets)

    def vertex_fields(self, state: SolidState) -> tuple[np.ndarray, np.ndarray]:
        """Displacement (dim, nverts) and solid pressure (nverts,) at the vertices (the
        base's)."""
        return self.base.vertex_fields(state)

    # ------------------------------------------------------------------ 3D (a tube's core)

    def _base3d(self) -> LinearElasticSolid3D:
        if not isinstance(self.base, LinearElasticSolid3D):
            raise ValueError("this method needs a 3D base solid (LinearElasticSolid3D)")
        return self.base

    def node_dofs(self, boundary: str) -> np.ndarray:
        """3D: the base's dofs (3, m) of the P2 nodes of a boundary."""
        return self._base3d().node_dofs(boundary)

    def band_pressure_operator(self, boundary: str, x_nodes: np.ndarray,
                               z_edges: np.ndarray) -> sp.csr_matrix:
        """3D: the base's band loads (ndofs, n_bands·m) with the area (volume) row."""
        out = self._bordered(self._base3d().band_pressure_operator(boundary, x_nodes, z_edges),
                             boundary)
        return sp.csr_matrix(out)

    def node_displacement(self, state: SolidState) -> tuple[np.ndarray, np.ndarray]:
        """3D: geometry nodes and their P2 displacement (the base's, for quadratic VTU)."""
        return self._base3d().node_displacement(state)
