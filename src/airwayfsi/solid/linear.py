r"""Linear elastic solid in plane strain (small deformations, SI units).

The wall is a 2D cross-section in plane strain.  Stress and strain are

.. math::

    \varepsilon(u) = \tfrac12(\nabla u + \nabla u^T), \qquad
    \sigma(u) = 2\mu\,\varepsilon(u) + \lambda\,(\nabla\cdot u)\,I ,

with the Lamé parameters :math:`\lambda, \mu` (Pa) obtained from Young's modulus
:math:`E` (Pa) and Poisson's ratio :math:`\nu`.  Equilibrium
:math:`-\nabla\cdot\sigma = 0` is solved with :math:`u = 0` on clamped
boundaries, one displacement component fixed on roller boundaries and a
traction :math:`t = -p\,n` on loaded boundaries (``n`` the outward unit normal of
the solid, ``p`` a pressure in Pa, positive pressure pushes into the solid).

Three discretisations are available (scikit-fem, triangles):

``"taylor-hood"``
    Mixed u–p form, vector P2 displacement and continuous P1 pressure
    :math:`p = -\lambda\,\nabla\cdot u` (Pa).  Find ``(u, p)`` with

    .. math::

        \int 2\mu\,\varepsilon(u):\varepsilon(v) - \int p\,\nabla\cdot v
            &= \ell(v), \\
        -\int q\,\nabla\cdot u - \int \frac{p\,q}{\lambda} &= 0 ,

    a symmetric saddle-point system that stays accurate as
    :math:`\nu \to 0.5` (no volumetric locking).  Requires :math:`\nu \neq 0`.
``"p2"``, ``"p1"``
    Displacement-only standard form
    :math:`\int \sigma(u):\varepsilon(v) = \ell(v)`; these lock as
    :math:`\nu \to 0.5` and are kept to document that.

The geometry mapping follows the mesh: on a :class:`skfem.MeshTri2` (quadratic,
curved triangles) the P2 basis is isoparametric.

The stiffness matrix is assembled, condensed (Dirichlet dofs removed),
symmetrically equilibrated and LU-factorised (SuperLU via
:func:`scipy.sparse.linalg.splu`) once, in the constructor; every solve reuses
that factorisation.

:meth:`LinearElasticSolid.flexibility` gives the block ``(K⁻¹)_ΓΓ`` of the inverse on a set
``Γ`` of boundary dofs (what a wall's dense compliance operator is made of) without a solve per
dof: the dofs are ordered last (nested dissection of the others, METIS), so the trailing block
of the factors is the Schur complement ``S = K_ΓΓ − K_ΓI K_II⁻¹ K_IΓ = L_ΓΓ U_ΓΓ`` and
``(K⁻¹)_ΓΓ = S⁻¹``, a small dense inverse. That factorisation then serves every solve.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np
import scipy.sparse as sp
import skfem
from scipy.sparse.linalg import SuperLU, splu
from skfem.helpers import ddot, div, dot, sym_grad
from skfem.mapping import MappingIsoparametric

from ..errors import SolveError
from .base import PressureFunction, SolidState

__all__ = [
    "ElasticMaterial",
    "ElementKind",
    "LinearElasticSolid",
    "SolidState",
    "lame_parameters",
]

ElementKind = Literal["taylor-hood", "p2", "p1"]

#: Quadrature order of the facet bases used for loads (exact for degree-6 polynomials).
FACET_INTORDER = 6


def lame_parameters(youngs_modulus_Pa: float, poisson_ratio: float) -> tuple[float, float]:
    r"""Lamé parameters from Young's modulus and Poisson's ratio (plane strain / 3D).

    .. math::

        \lambda = \frac{E\nu}{(1+\nu)(1-2\nu)}, \qquad \mu = \frac{E}{2(1+\nu)} .

    Parameters
    ----------
    youngs_modulus_Pa
        Young's modulus :math:`E` (Pa).
    poisson_ratio
        Poisson's ratio :math:`\nu` (-), :math:`-1 < \nu < 0.5`.

    Returns
    -------
    tuple of float
        ``(lambda, mu)`` in Pa.
    """
    E, nu = float(youngs_modulus_Pa), float(poisson_ratio)
    return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))


@dataclass(frozen=True)
class ElasticMaterial:
    """Isotropic linear elastic material.

    Parameters
    ----------
    youngs_modulus_Pa
        Young's modulus ``E`` (Pa), ``E > 0``.
    poisson_ratio
        Poisson's ratio ``nu`` (-), ``-1 < nu < 0.5``.

    Raises
    ------
    ValueError
        If a field is outside its allowed range (the message names the field).
    """

    youngs_modulus_Pa: float
    poisson_ratio: float

    def __post_init__(self) -> None:
        E, nu = self.youngs_modulus_Pa, self.poisson_ratio
        if not (np.isfinite(E) and E > 0.0):
            raise ValueError(f"youngs_modulus_Pa must be finite and > 0 (Pa), got {E!r}")
        if not (np.isfinite(nu) and -1.0 < nu < 0.5):
            raise ValueError(f"poisson_ratio must satisfy -1 < poisson_ratio < 0.5, got {nu!r}")

    @property
    def lame_lambda_Pa(self) -> float:
        """First Lamé parameter ``lambda`` (Pa)."""
        return lame_parameters(self.youngs_modulus_Pa, self.poisson_ratio)[0]

    @property
    def shear_modulus_Pa(self) -> float:
        """Shear modulus ``mu`` (second Lamé parameter, Pa)."""
        return lame_parameters(self.youngs_modulus_Pa, self.poisson_ratio)[1]


# --------------------------------------------------------------------------- geometry mapping


class RoundoffIsoparametricMapping(MappingIsoparametric):
    """scikit-fem's isoparametric mapping, with an inverse that accepts round-off.

    Facet bases locate their quadrature points in the reference element by Newton's method on
    ``F(X) = x``. scikit-fem stops when the update's 1-norm over an element's points falls
    below an absolute 1e-12; but ``x − F(X)`` cannot be computed more accurately than
    ``ε·|x|`` (coordinates in m), which the inverse Jacobian maps to ``ε·|x|/h`` in the
    reference element. For elements of size ``h`` well below ``|x|`` (a 25 µm element 25 mm
    from the origin) that floor lies above 1e-12 and Newton never stops. Here each element's
    tolerance is ``1e-12`` plus 64 times that floor; the points found are the same to
    round-off.
    """

    def invF(self, x: np.ndarray, tind: np.ndarray | None = None,
             newton_max_iters: int = 50, newton_tol: float = 1e-12) -> np.ndarray:
        """Reference coordinates ``X`` (dim, nel, nq) of the global points ``x`` (m)."""
        X = np.zeros(x.shape) + 0.5
        scale = float(np.max(np.abs(x))) if x.size else 0.0
        for _ in range(newton_max_iters):
            F = self.F(X, tind)
            invDF = self.invDF(X, tind)
            dX = np.einsum("ijkl,jkl->ikl", invDF, x - F)
            X = np.clip(X + dX, 0.0, 1.0)
            floor = 64 * np.finfo(float).eps * scale * np.abs(invDF).sum(axis=(0, 1)).sum(-1)
            if (np.linalg.norm(dX, 1, (0, 2)) < newton_tol + floor).all():
                return X
        raise RuntimeError(f"inverse isoparametric mapping: Newton did not converge in "
                           f"{newton_max_iters} iterations (tolerance {newton_tol:g} + round-off)")


# --------------------------------------------------------------------------- weak forms


def elasticity_form(lam: float, mu: float) -> skfem.BilinearForm:
    r"""Displacement-only form :math:`\int k\,(2\mu\,\varepsilon(u):\varepsilon(v)
    + \lambda\,(\nabla\cdot u)(\nabla\cdot v))` (Pa, multiplied by area); ``k`` the
    modulus factor field (``w.k``, 1 everywhere for a homogeneous solid)."""

    @skfem.BilinearForm
    def form(u: Any, v: Any, w: Any) -> Any:
        return w.k * (2.0 * mu * ddot(sym_grad(u), sym_grad(v)) + lam * div(u) * div(v))

    return form


def deviatoric_form(mu: float) -> skfem.BilinearForm:
    r"""Form :math:`\int 2k\mu\,\varepsilon(u):\varepsilon(v)` of the mixed system."""

    @skfem.BilinearForm
    def form(u: Any, v: Any, w: Any) -> Any:
        return 2.0 * mu * w.k * ddot(sym_grad(u), sym_grad(v))

    return form


@skfem.BilinearForm
def negative_divergence_form(u: Any, q: Any, w: Any) -> Any:
    r"""Coupling form :math:`-\int q\,\nabla\cdot u` (trial ``u``, test ``q``)."""
    return -q * div(u)


def compliance_form(lam: float) -> skfem.BilinearForm:
    r"""Pressure block :math:`-\int p\,q/(k\lambda)` of the mixed system."""

    @skfem.BilinearForm
    def form(p: Any, q: Any, w: Any) -> Any:
        return -p * q / (lam * w.k)

    return form


@skfem.LinearForm
def pressure_traction_form(v: Any, w: Any) -> Any:
    r"""Work of the traction :math:`t = -p\,n`: :math:`\int_\Gamma -p\,n\cdot v\,ds`.

    Needs the extra parameter ``p`` (Pa) at facet quadrature points.
    """
    return -w.p * dot(w.n, v)


@skfem.BilinearForm
def _mass_form(u: Any, v: Any, w: Any) -> Any:
    return u * v


def _pressure_projection_form(lam: float) -> skfem.LinearForm:
    @skfem.LinearForm
    def form(q: Any, w: Any) -> Any:
        return -lam * w.k * div(w.u) * q

    return form


def hat_weights(x: np.ndarray, x_nodes: np.ndarray) -> sp.csr_matrix:
    """Matrix ``H`` with ``H @ p_nodes == np.interp(x, x_nodes, p_nodes)``.

    Piecewise-linear interpolation in ``x``, constant beyond the end nodes.

    Parameters
    ----------
    x
        Evaluation abscissae, shape ``(n,)``.
    x_nodes
        Strictly increasing node abscissae, shape ``(m,)``, ``m >= 1``.

    Returns
    -------
    scipy.sparse.csr_matrix
        Shape ``(n, m)``, at most two non-zeros per row (row sums are 1).
    """
    x = np.asarray(x, dtype=float).ravel()
    m = x_nodes.size
    rows = np.arange(x.size)
    if m == 1:
        return sp.csr_matrix((np.ones(x.size), (rows, np.zeros(x.size, int))), shape=(x.size, 1))
    k = np.clip(np.searchsorted(x_nodes, x, side="right") - 1, 0, m - 2)
    t = np.clip((x - x_nodes[k]) / (x_nodes[k + 1] - x_nodes[k]), 0.0, 1.0)
    data = np.concatenate((1.0 - t, t))
    return sp.csr_matrix(
        (data, (np.concatenate((rows, rows)), np.concatenate((k, k + 1)))), shape=(x.size, m)
    )


# --------------------------------------------------------------------------- solver


class _PermutedLU:
    """A factorisation of ``A[order][:, order]`` that solves with ``A``."""

    def __init__(self, lu: SuperLU, order: np.ndarray) -> None:
        self.lu = lu
        self.order = order

    def solve(self, b: np.ndarray) -> np.ndarray:
        x = np.empty_like(b)
        x[self.order] = self.lu.solve(np.ascontiguousarray(b[self.order]))
        return x


def accurate_solution(matrix: sp.spmatrix, x: np.ndarray, b: np.ndarray,
                      ill_conditioned: bool = True) -> bool:
    """Whether ``x`` solves ``A x = b`` well enough to trust the factors behind it: a relative
    residual ≤ 1e-10, or (``ill_conditioned``) one ≤ 1e-8 at the round-off floor ‖A‖‖x‖ε of
    an ill-conditioned system with a componentwise backward error ≤ 1e-12
    (:func:`backward_error`: stable)."""
    res = float(np.linalg.norm(matrix @ x - b))
    rhs = float(np.linalg.norm(b))
    if res <= 1e-10 * rhs:
        return True
    return ill_conditioned and res <= 1e-8 * rhs and backward_error(matrix, x, b) <= 1e-12


def backward_error(matrix: sp.spmatrix, x: np.ndarray, b: np.ndarray) -> float:
    """The componentwise (Oettli–Prager) backward error ``maxᵢ |b − A x|ᵢ / (|A| |x| + |b|)ᵢ``
    of a solution ``x`` of ``A x = b``: the smallest relative perturbation of each entry of
    ``A`` and ``b`` that makes ``x`` exact. Of the order of the machine epsilon for a stable
    solve however ill-conditioned ``A`` is, and unlike the normwise measure not hidden by a
    few large entries of ``x``."""
    r = np.abs(b - matrix @ x)
    scale = abs(matrix) @ np.abs(x) + np.abs(b)
    return float(np.max(r / np.where(scale > 0.0, scale, 1.0)))


def interface_last_ordering(matrix: sp.spmatrix, last: np.ndarray,
                            groups: np.ndarray | None = None) -> np.ndarray:
    """A fill-reducing ordering (n,) of a symmetric-pattern matrix with the indices ``last``
    at its end, in their given order: METIS nested dissection of the graph of the others.

    ``groups`` (n,) gives each index its mesh node (the dofs u_x, u_y and, at a vertex, the
    solid pressure p): the graph is that of the nodes, and each node's dofs follow in index
    order (displacements before the pressure), so that a diagonal pivot is never the pressure
    before its displacements (the saddle point's zero-ish pressure block)."""
    import pymetis

    n = matrix.shape[0]
    keep = np.ones(n, dtype=bool)
    keep[last] = False
    interior = np.flatnonzero(keep)
    if interior.size < 2:
        return np.concatenate([interior, np.asarray(last, dtype=np.int64)])
    grp = np.arange(interior.size) if groups is None else np.asarray(groups)[interior]
    labels, node = np.unique(grp, return_inverse=True)
    p = sp.csr_matrix((np.ones(interior.size), (node, np.arange(interior.size))),
                      shape=(labels.size, interior.size))
    a = abs(matrix[interior][:, interior])
    g = (p @ (a + a.T) @ p.T).tocsr()
    g.setdiag(0)
    g.eliminate_zeros()
    if labels.size < 2:
        perm = np.arange(labels.size)
    else:
        perm = np.asarray(pymetis.nested_dissection(
            pymetis.CSRAdjacency(g.indptr, g.indices))[0], dtype=np.int64)
    rank = np.empty(labels.size, dtype=np.int64)
    rank[perm] = np.arange(labels.size)
    within = np.lexsort((interior, rank[node]))  # by node rank, then by index
    return np.concatenate([interior[within], np.asarray(last, dtype=np.int64)])


class LinearElasticSolid:
    """Plane-strain linear elastic solid, assembled and factorised once.

    Parameters
    ----------
    mesh
        Triangular mesh (:class:`skfem.MeshTri1`, or :class:`skfem.MeshTri2` for
        curved isoparametric geometry), coordinates in m, with named boundaries.
    material
        Elastic material.
    clamped
        Names of boundaries (keys of ``mesh.boundaries``) on which ``u = 0``.
    element
        ``"taylor-hood"`` (default, P2/P1 mixed u–p), ``"p2"`` or ``"p1"``
        (displacement only; these lock as ``nu -> 0.5``).
    roller
        Optional mapping boundary name -> displacement component (0 for ``u_x``,
        1 for ``u_y``) fixed to zero there, e.g. symmetry planes
        ``{"bottom": 1, "left": 0}``.  The other component is free (no shear
        traction).  The constraints must remove the rigid-body modes, otherwise
        the factorisation fails.
    lazy
        Defer the LU factorisation to the first solve (assembly still happens here), for
        callers that may not need to solve at all (e.g. a cached compliance operator).
    modulus_factor
        Optional factor (-) on Young's modulus per element, shape ``(nelements,)``, each
        finite and > 0: element ``e`` has ``E·k_e`` (and ``λ``, ``μ`` scaled alike, ``ν``
        unchanged), e.g. a stiffened band (pillar implants). ``None``: homogeneous.
    point_rollers
        Optional ``(x_m, y_m, component)`` triples: the displacement component (0 for
        ``u_x``, 1 for ``u_y``) of the mesh vertex at ``(x_m, y_m)`` (m) is fixed to zero, e.g.
        three such supports of a free ring (two ``u_y`` on a diameter, one ``u_x``) remove its
        rigid-body modes without reactions under a self-equilibrated load.

    Attributes
    ----------
    mesh, material, element
        The constructor arguments.
    ndofs : int
        Total number of unknowns (displacement plus, for Taylor-Hood, pressure).
    ndofs_u : int
        Number of displacement dofs; they come first in full-length vectors.
    basis_u : skfem.CellBasis
        Vector displacement basis.
    basis_p : skfem.CellBasis or None
        P1 pressure basis (Taylor-Hood), else ``None``.
    dirichlet_dofs : numpy.ndarray
        Constrained dof indices (into the full system).
    stiffness : scipy.sparse.csr_matrix
        Full (unconstrained) system matrix, shape ``(ndofs, ndofs)``; displacement
        rows in N/m per m, i.e. Pa (2D, per unit depth).
    n_factorizations : int
        Number of LU factorisations performed (1 after construction, or after the first solve
        when built with ``lazy=True``).
    modulus_factor : numpy.ndarray or None
        The constructor argument (a copy).

    Raises
    ------
    ValueError
        Unknown boundary name (the message lists the available ones), bad
        ``element`` or roller component, or ``nu == 0`` with Taylor-Hood.
    TypeError
        If ``mesh`` is not a triangular mesh.
    """

    def __init__(
        self,
        mesh: skfem.Mesh,
        material: ElasticMaterial,
        clamped: Sequence[str],
        element: ElementKind = "taylor-hood",
        roller: Mapping[str, int] | None = None,
        lazy: bool = False,
        modulus_factor: np.ndarray | None = None,
        point_rollers: Sequence[tuple[float, float, int]] = (),
    ) -> None:
        if not isinstance(mesh, skfem.MeshTri1):
            raise TypeError(f"mesh must be a skfem.MeshTri1 or MeshTri2, got {type(mesh).__name__}")
        if element not in get_args(ElementKind):
            raise ValueError(f"element must be one of {get_args(ElementKind)}, got {element!r}")
        if isinstance(clamped, str):
            clamped = [clamped]
        roller = {} if roller is None else dict(roller)
        self.mesh = mesh
        self.material = material
        self.element: ElementKind = element
        for name in [*clamped, *roller]:
            self._facets(name)
        for name, comp in roller.items():
            if comp not in (0, 1):
                raise ValueError(f"roller[{name!r}] must be 0 (u_x) or 1 (u_y), got {comp!r}")

        self.modulus_factor: np.ndarray | None = None
        if modulus_factor is not None:
            k = np.array(modulus_factor, dtype=float)
            if k.shape != (mesh.nelements,) or not np.all(np.isfinite(k) & (k > 0)):
                raise ValueError(f"modulus_factor must be finite and > 0, one per element "
                                 f"(shape ({mesh.nelements},)), got shape {k.shape}")
            self.modulus_factor = k
        lam, mu = material.lame_lambda_Pa, material.shear_modulus_Pa
        scalar = skfem.ElementTriP1() if element == "p1" else skfem.ElementTriP2()
        self._elem_u = skfem.ElementVector(scalar)
        self.basis_u = skfem.CellBasis(mesh, self._elem_u)
        self.basis_p: skfem.CellBasis | None = None
        kq = self._factor_field()
        if element == "taylor-hood":
            if lam == 0.0:
                raise ValueError("poisson_ratio must be != 0 for element='taylor-hood' (1/lambda)")
            self.basis_p = self.basis_u.with_element(skfem.ElementTriP1())
            A = deviatoric_form(mu).assemble(self.basis_u, k=kq)
            B = negative_divergence_form.assemble(self.basis_u, self.basis_p)
            C = compliance_form(lam).assemble(self.basis_p, k=kq)
            K = sp.bmat([[A, B.T], [B, C]], format="csr")
        else:
            K = elasticity_form(lam, mu).assemble(self.basis_u, k=kq).tocsr()
        self.ndofs_u: int = int(self.basis_u.N)
        self.ndofs: int = int(K.shape[0])
        # the mesh node of every dof (vertices, then P2 mid-edge nodes), for orderings
        nodes = np.empty(self.ndofs, dtype=np.int64)
        nodes[self.basis_u.nodal_dofs] = np.arange(mesh.nvertices)[None, :]
        if self.basis_u.facet_dofs.size:
            nodes[self.basis_u.facet_dofs] = mesh.nvertices + np.arange(mesh.nfacets)[None, :]
        if self.basis_p is not None:
            nodes[self.ndofs_u + self.basis_p.nodal_dofs] = np.arange(mesh.nvertices)[None, :]
        self._dof_nodes = nodes

        fixed = [self.basis_u.get_dofs(self._facets(n)).flatten() for n in clamped]
        fixed += [
            self.basis_u.get_dofs(self._facets(n)).keep([f"u^{c + 1}"]).flatten()
            for n, c in roller.items()
        ]
        fixed += [np.array([self._vertex_dof(x, y, c)]) for x, y, c in point_rollers]
        self.dirichlet_dofs = np.unique(np.concatenate([np.zeros(0, dtype=np.int64), *fixed]))
        self._free = np.setdiff1d(np.arange(self.ndofs), self.dirichlet_dofs)
        self.stiffness = K
        self.n_factorizations = 0
        self._lu_cache: SuperLU | _PermutedLU | None = None if lazy else self._factorise(K)
        self._facet_bases: dict[str, skfem.FacetBasis] = {}
        self._p1_projection: tuple[skfem.CellBasis, SuperLU] | None = None

    # ------------------------------------------------------------------ internals

    def _factor_field(self) -> np.ndarray:
        """The modulus factor at the cell quadrature points, shape (nelements, nqp)."""
        nqp = self.basis_u.X.shape[1]
        k = np.ones(self.mesh.nelements) if self.modulus_factor is None else self.modulus_factor
        return np.repeat(k[:, None], nqp, axis=1)

    def _facets(self, name: str) -> np.ndarray:
        boundaries = self.mesh.boundaries or {}
        if name not in boundaries:
            available = ", ".join(sorted(boundaries)) or "none"
            raise ValueError(f"unknown boundary {name!r}; available boundaries: {available}")
        return np.asarray(boundaries[name])

    def _vertex_dof(self, x_m: float, y_m: float, component: int) -> int:
        """The dof of displacement ``component`` at the mesh vertex at ``(x_m, y_m)``."""
        if component not in (0, 1):
            raise ValueError(f"point_rollers: component must be 0 (u_x) or 1 (u_y), got "
                             f"{component!r}")
        p = self.mesh.p
        d = np.hypot(p[0] - x_m, p[1] - y_m)
        k = int(np.argmin(d))
        scale = float(np.max(np.ptp(p, axis=1)))
        if d[k] > 1e-9 * scale:
            raise ValueError(f"point_rollers: no mesh vertex at ({x_m:g}, {y_m:g}) m (nearest "
                             f"{d[k]:.3g} m away)")
        return int(self.basis_u.nodal_dofs[component, k])

    def _factorise(self, K: sp.csr_matrix, last: np.ndarray | None = None
                   ) -> SuperLU | _PermutedLU:
        # Symmetric diagonal equilibration D K_II D, d_i = 1/sqrt(max_j |K_ij|): in SI units
        # the displacement, coupling and compliance blocks differ by ~20 orders of magnitude
        # (mu ~ 1e3 Pa, h ~ 1e-4 m, h^2/lambda ~ 1e-16), which costs SuperLU several digits.
        free = self._free
        K_ii = K[free][:, free].tocsr()
        row_max = np.asarray(abs(K_ii).max(axis=1).todense()).ravel()
        self._scale = 1.0 / np.sqrt(np.where(row_max > 0.0, row_max, 1.0))
        D = sp.diags(self._scale)
        self.n_factorizations += 1
        scaled = (D @ K_ii @ D).tocsc()
        # The matrix is symmetric: a symmetric minimum-degree ordering with diagonal pivots
        # fills 3x less than COLAMD with partial pivoting (1.4e6 vs 4.2e6 entries at 1e4 dofs)
        # and factorises 4x faster. Diagonal pivoting is not guaranteed stable for a saddle
        # point, so the factors are checked on a random right-hand side and rebuilt with
        # partial pivoting if the relative residual exceeds 1e-10.
        b = np.random.default_rng(0).standard_normal(scaled.shape[0])
        if last is not None:  # the given dofs last, so that the factors hold their Schur block
            order = interface_last_ordering(scaled, last, self._dof_nodes[free])
            try:
                ordered = _PermutedLU(splu(scaled[order][:, order].tocsc(),
                                           permc_spec="NATURAL", diag_pivot_thresh=0.0,
                                           options={"SymmetricMode": True}), order)
                # without interface dofs last (the 3D solid) an ill-conditioned system (the
                # thin 3D shell: relative residual 1.4e-10 at the round-off floor, which
                # refinement does not lower) solved stably (componentwise backward error
                # 1.6e-14) keeps the nested dissection: 5 s where minimum degree takes 76 s
                if accurate_solution(scaled, ordered.solve(b), b, last.size == 0):
                    return ordered
            except RuntimeError:
                pass
        try:
            lu = splu(scaled, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                      options={"SymmetricMode": True})
            if np.linalg.norm(scaled @ lu.solve(b) - b) <= 1e-10 * np.linalg.norm(b):
                return lu
        except RuntimeError:  # exactly singular pivot
            pass
        try:
            return splu(scaled)
        except RuntimeError as err:  # the constraints leave a rigid-body mode free
            raise SolveError(
                f"the solid's stiffness matrix is singular ({err}): the clamped and roller "
                "boundaries must remove every rigid-body motion") from None

    def _facet_basis(self, boundary: str) -> skfem.FacetBasis:
        if boundary not in self._facet_bases:
            self._facet_bases[boundary] = self.facet_basis(self._facets(boundary))
        return self._facet_bases[boundary]

    def facet_basis(self, facets: np.ndarray) -> skfem.FacetBasis:
        """Displacement basis on the given boundary facets (quadrature order
        :data:`FACET_INTORDER`), with an inverse geometry mapping that stops at round-off
        (:class:`RoundoffIsoparametricMapping`), so that small curved elements far from the
        origin work."""
        mapping = (RoundoffIsoparametricMapping(self.mesh, self.mesh.elem(), self.mesh.bndelem)
                   if not self.mesh.affine else None)
        return skfem.FacetBasis(self.mesh, self._elem_u, facets=facets, intorder=FACET_INTORDER,
                                mapping=mapping)

    def _full(self, load_u: np.ndarray) -> np.ndarray:
        out = np.zeros((self.ndofs,) + load_u.shape[1:])
        out[: self.ndofs_u] = load_u
        return out

    def _check_load(self, load: np.ndarray, ndim: int) -> np.ndarray:
        load = np.asarray(load, dtype=float)
        if load.ndim != ndim or load.shape[0] != self.ndofs:
            want = "(ndofs,)" if ndim == 1 else "(ndofs, k)"
            raise ValueError(
                f"load must have shape {want} with ndofs={self.ndofs}, got {load.shape}"
            )
        return load

    def _solve_full(self, load: np.ndarray) -> np.ndarray:
        x = np.zeros(load.shape)
        lu = self._lu  # factorises on first use (lazy=True); sets the equilibration _scale
        d = self._scale if load.ndim == 1 else self._scale[:, None]
        x[self._free] = d * lu.solve(np.ascontiguousarray(d * load[self._free]))
        return x

    @property
    def _lu(self) -> SuperLU | _PermutedLU:
        """The factorisation, computed on first use when the solid was built with lazy=True."""
        if self._lu_cache is None:
            self._lu_cache = self._factorise(self.stiffness)
        return self._lu_cache

    def flexibility(self, dofs: np.ndarray) -> np.ndarray:
        """The block ``(K⁻¹)_ΓΓ`` (m per N/m) of the inverse stiffness on displacement dofs
        ``Γ`` (m,), dense (m, m): the displacements at ``Γ`` of unit loads at ``Γ``. Rows and
        columns of constrained dofs are zero.

        Refactorises once with ``Γ`` ordered last (module docstring; the new factorisation
        replaces the old one for every later solve) and inverts the Schur complement; if that
        factorisation is not accurate, falls back to one solve per dof.
        """
        dofs = np.asarray(dofs, dtype=np.int64)
        if dofs.ndim != 1 or np.any((dofs < 0) | (dofs >= self.ndofs_u)):
            raise ValueError("dofs must be displacement dof indices, shape (m,)")
        pos = -np.ones(self.ndofs, dtype=np.int64)
        pos[self._free] = np.arange(self._free.size)
        where = pos[dofs]
        live = np.flatnonzero(where >= 0)
        last = where[live]
        out = np.zeros((dofs.size, dofs.size))
        if last.size == 0:
            return out
        if np.unique(last).size != last.size:
            raise ValueError("dofs must not repeat")
        lu = self._factorise(self.stiffness, last)
        self._lu_cache = lu
        m = last.size
        n = self._free.size
        d = self._scale[last]
        if isinstance(lu, _PermutedLU) and np.array_equal(lu.lu.perm_c[-m:], np.arange(n - m, n)) \
                and np.array_equal(lu.lu.perm_r[-m:], np.arange(n - m, n)):
            schur = lu.lu.L[-m:, -m:].toarray() @ lu.lu.U[-m:, -m:].toarray()
            block = np.linalg.inv(schur)
        else:  # one solve per dof
            e = np.zeros((n, m))
            e[last, np.arange(m)] = 1.0
            block = lu.solve(e)[last]
        out[np.ix_(live, live)] = d[:, None] * block * d[None, :]
        return out

    # ------------------------------------------------------------------ solving

    def solve(self, load: np.ndarray) -> SolidState:
        """Solve ``K x = load`` with the stored factorisation.

        Parameters
        ----------
        load
            Consistent nodal load (N per m of out-of-plane depth, i.e. N/m),
            shape ``(ndofs,)``, e.g. from :meth:`pressure_load`.  Pressure rows
            (Taylor-Hood) are the right-hand side of the constraint equation and
            should be zero.  Entries at constrained dofs are ignored.  For
            several right-hand sides use :meth:`solve_many`.

        Returns
        -------
        SolidState
            Displacement (m) and, for Taylor-Hood, solid pressure (Pa).
        """
        x = self._solve_full(self._check_load(load, 1))
        pressure = x[self.ndofs_u :] if self.basis_p is not None else None
        return SolidState(displacement=x[: self.ndofs_u], pressure=pressure)

    def solve_many(self, loads: np.ndarray) -> np.ndarray:
        """Solve for ``k`` right-hand sides at once (one factorisation).

        Parameters
        ----------
        loads
            Load vectors as columns, shape ``(ndofs, k)`` (see :meth:`solve`).

        Returns
        -------
        numpy.ndarray
            Displacement dofs (m), shape ``(ndofs_u, k)``; column ``j`` equals
            ``solve(loads[:, j]).displacement``.
        """
        return self._solve_full(self._check_load(loads, 2))[: self.ndofs_u]

    # ------------------------------------------------------------------ loads

    def pressure_load(self, boundary: str, pressure: PressureFunction) -> np.ndarray:
        r"""Consistent load vector of the traction :math:`t = -p(x, y)\,n`.

        .. math:: f_i = \int_\Gamma -p\,n\cdot\phi_i\,ds

        with ``n`` the outward unit normal of the solid; the integral uses a
        :class:`skfem.FacetBasis` on ``boundary`` (same element and geometry
        mapping, quadrature order :data:`FACET_INTORDER`).

        Parameters
        ----------
        boundary
            Name of the loaded boundary.
        pressure
            ``p(x, y)`` (Pa) evaluated at facet quadrature points; receives two
            arrays of coordinates (m) of equal shape and returns that shape.

        Returns
        -------
        numpy.ndarray
            Load vector (N/m per unit depth), shape ``(ndofs,)``; pressure rows are 0.
        """
        fb = self._facet_basis(boundary)
        x = np.asarray(fb.global_coordinates())
        p = np.broadcast_to(np.asarray(pressure(x[0], x[1]), dtype=float), x.shape[1:])
        return self._full(pressure_traction_form.assemble(fb, p=p))

    def boundary_pressure_operator(self, boundary: str, x_nodes: np.ndarray) -> sp.csr_matrix:
        """Linear map from nodal pressures on a 1D ``x`` grid to the FE load.

        ``G @ p_nodes == pressure_load(boundary, p)`` with
        ``p(x, y) = np.interp(x, x_nodes, p_nodes)`` (piecewise linear in ``x``,
        constant beyond the end nodes), up to round-off.

        Parameters
        ----------
        boundary
            Name of the loaded boundary.
        x_nodes
            Strictly increasing node abscissae (m), shape ``(m,)``.

        Returns
        -------
        scipy.sparse.csr_matrix
            ``G``, shape ``(ndofs, m)`` (N/m per Pa); pressure rows are 0.
        """
        fb = self._facet_basis(boundary)
        return self._traction_operator(fb, x_nodes, -np.asarray(fb.normals))

    def boundary_shear_operator(self, boundary: str, x_nodes: np.ndarray) -> sp.csr_matrix:
        r"""Linear map from nodal wall shear stress on a 1D ``x`` grid to the FE load.

        The traction is :math:`t = \tau(x)\,\hat t`, with :math:`\hat t` the unit tangent of
        the boundary oriented downstream (:math:`\hat t_x \ge 0`) and :math:`\tau` the
        piecewise-linear interpolant of the nodal values (Pa), so a positive shear drags the
        wall downstream, as the flow does.

        Returns
        -------
        scipy.sparse.csr_matrix
            Shape ``(ndofs, m)`` (N/m per Pa); pressure rows are 0.
        """
        fb = self._facet_basis(boundary)
        n = np.asarray(fb.normals)
        tangent = np.stack([n[1], -n[0]])
        tangent = tangent * np.where(tangent[0] < 0.0, -1.0, 1.0)
        return self._traction_operator(fb, x_nodes, tangent)

    def _traction_operator(self, fb: skfem.FacetBasis, x_nodes: np.ndarray,
                           direction: np.ndarray) -> sp.csr_matrix:
        """``∫ f(x) (direction · v) ds`` for hat-interpolated ``f`` on ``x_nodes``."""
        x_nodes = np.asarray(x_nodes, dtype=float)
        if x_nodes.ndim != 1 or x_nodes.size == 0 or np.any(np.diff(x_nodes) <= 0.0):
            raise ValueError("x_nodes must be a non-empty, strictly increasing 1D array")
        n = direction  # (2, nfacets, nqp)
        nq_total = fb.dx.size
        cols = np.arange(nq_total).reshape(fb.dx.shape)
        rows_l, cols_l, vals_l = [], [], []
        for i in range(fb.Nbfun):
            phi = np.asarray(fb.basis[i][0])  # (2, nfacets, nqp)
            vals_l.append((np.einsum("ifq,ifq->fq", n, phi) * fb.dx).ravel())
            rows_l.append(np.broadcast_to(fb.element_dofs[i][:, None], fb.dx.shape).ravel())
            cols_l.append(cols.ravel())
        L = sp.csr_matrix(
            (np.concatenate(vals_l), (np.concatenate(rows_l), np.concatenate(cols_l))),
            shape=(self.ndofs, nq_total),
        )
        H = hat_weights(np.asarray(fb.global_coordinates())[0].ravel(), x_nodes)
        return sp.csr_matrix(L @ H)

    # ------------------------------------------------------------------ output

    def boundary_nodes(self, boundary: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Displacement-basis nodes on a boundary and their dof indices.

        Nodes are the mesh vertices on the boundary and, for P2, the facet
        midpoints (on the curved facets of a :class:`skfem.MeshTri2`), sorted by
        increasing ``x`` (ties by ``y``).

        Parameters
        ----------
        boundary
            Boundary name.

        Returns
        -------
        points : numpy.ndarray
            Node coordinates (m), shape ``(2, m)``.
        dofs_x, dofs_y : numpy.ndarray
            Indices of ``u_x`` and ``u_y`` at those nodes into the displacement
            vector, shape ``(m,)`` each.
        """
        facets = self._facets(boundary)
        verts = np.unique(self.mesh.facets[:, facets])
        b = self.basis_u
        dofs = b.nodal_dofs[:, verts]
        if b.facet_dofs.size:  # P2: one node per facet, the (possibly curved) midpoint
            dofs = np.hstack((dofs, b.facet_dofs[:, facets]))
        points = b.doflocs[:, dofs[0]]
        order = np.lexsort((points[1], points[0]))
        return points[:, order], dofs[0, order], dofs[1, order]

    def vertex_fields(self, state: SolidState) -> tuple[np.ndarray, np.ndarray]:
        """Displacement and solid pressure at the mesh vertices (for VTU output).

        For Taylor-Hood the pressure is the P1 solution itself.  For ``"p1"`` and
        ``"p2"`` it is the L2 projection of ``-lambda div u`` onto continuous P1
        (which inherits the locking of those elements as ``nu -> 0.5``).

        Parameters
        ----------
        state
            Result of :meth:`solve`.

        Returns
        -------
        displacement : numpy.ndarray
            ``(u_x, u_y)`` at the vertices (m), shape ``(2, nverts)``.
        pressure : numpy.ndarray
            ``p = -lambda div u`` at the vertices (Pa), shape ``(nverts,)``.
        """
        u = np.asarray(state.displacement)
        disp = u[self.basis_u.nodal_dofs]
        if self.basis_p is not None and state.pressure is not None:
            return disp, np.asarray(state.pressure)[self.basis_p.nodal_dofs[0]]
        if self._p1_projection is None:
            bq = self.basis_u.with_element(skfem.ElementTriP1())
            self._p1_projection = (bq, splu(_mass_form.assemble(bq).tocsc()))
        bq, lu = self._p1_projection
        rhs = _pressure_projection_form(self.material.lame_lambda_Pa).assemble(
            bq, u=self.basis_u.interpolate(u), k=self._factor_field()
        )
        return disp, lu.solve(rhs)[bq.nodal_dofs[0]]
