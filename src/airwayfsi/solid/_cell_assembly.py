r"""Vectorised cell integrals of the hyperelastic solid (performance only).

:class:`~airwayfsi.solid.hyperelastic.HyperelasticSolid` states its weak forms as scikit-fem
forms; scikit-fem assembles a bilinear form one pair of local basis functions at a time (144
pairs for the vector P2 element, each a contraction of the 2×2×2×2 tangent over every
quadrature point). Here the same integrals are computed for all pairs at once, point-major,
with batched matrix products, on a fixed basis whose basis-function gradients are stored once:

* the displacement gradient :math:`H_{iJ} = \sum_a u_a\,\partial_J \phi_{a,i}` at the cell
  quadrature points, shape ``(2, 2, nel, nqp)``;
* the internal force :math:`f_a = \int P : \nabla\phi_a\,dX` (N/m), shape ``(N_u,)``;
* the tangent :math:`K_{ab} = \int \nabla\phi_a : \mathbb{A} : \nabla\phi_b\,dX` (N/m²);
* the mixed coupling :math:`B_{qb} = -\int \psi_q\,G : \nabla\phi_b\,dX` and P1 vectors
  :math:`\int \psi_q f\,dX`.

The sparse matrices are assembled from the same COO triplets as scikit-fem's (the same rows,
columns and ordering, duplicates summed, zeros eliminated) through a sparsity pattern computed
once, so the results differ from the forms' only by the
order of the floating-point sums (``tests/test_hyperelastic_assembly.py`` asserts ≤ 1e-12
relative).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp


class _Pattern:
    """A fixed sparsity pattern from COO ``(rows, cols)``: each triplet's place among the
    CSR entries, so that assembling is one weighted ``bincount`` (duplicates summed in their
    order of appearance) instead of a sort."""

    def __init__(self, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]) -> None:
        key = rows.astype(np.int64) * shape[1] + cols
        unique, self.place = np.unique(key, return_inverse=True)
        self.indices = (unique % shape[1]).astype(np.int32)
        self.indptr = np.searchsorted(unique // shape[1], np.arange(shape[0] + 1)).astype(
            np.int32)
        self.shape = shape

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """The CSR matrix of the triplets' values ``data`` (zeros eliminated, as scikit-fem's
        assembly does)."""
        values = np.bincount(self.place, data, minlength=self.indices.size)
        out = sp.csr_matrix((values, self.indices.copy(), self.indptr.copy()), shape=self.shape)
        out.eliminate_zeros()
        return out


class CellAssembly:
    """The cell integrals of a vector basis ``basis_u`` and, optionally, a scalar
    ``basis_p`` on the same mesh and quadrature (scikit-fem ``CellBasis`` objects)."""

    def __init__(self, basis_u: Any, basis_p: Any | None = None) -> None:
        nb = int(basis_u.Nbfun)
        grad = np.array([np.asarray(basis_u.basis[a][0].grad) for a in range(nb)])
        nel, nqp = grad.shape[3], grad.shape[4]
        self.nel, self.nqp, self.nb = nel, nqp, nb
        self.n_u = int(basis_u.N)
        self.dofs_u = np.asarray(basis_u.element_dofs)  # (nb, nel)
        self.dx = np.asarray(basis_u.dx)  # (nel, nqp)
        # (nel, nqp, nb, 4): the gradient of each basis function, components iJ flattened
        self.grad = np.ascontiguousarray(grad.reshape(nb, 4, nel, nqp).transpose(2, 3, 0, 1))
        # the same as (nel, nb, nqp·4): the gradient and the stress vector as batched matrix
        # products (3.9× and 8.4× faster on the palate mesh than einsum's generic loop over
        # the shared element index, benchmarks/RESULTS.md §7c)
        self._grad_a = np.ascontiguousarray(self.grad.transpose(0, 2, 1, 3)).reshape(
            nel, nb, nqp * 4)
        # rows (test) and columns (trial) of the local matrices as scikit-fem orders them:
        # entry (j, i, e) is K[dofs[i, e], dofs[j, e]]
        self._uu = _Pattern(np.broadcast_to(self.dofs_u[None, :, :], (nb, nb, nel)).ravel(),
                            np.broadcast_to(self.dofs_u[:, None, :], (nb, nb, nel)).ravel(),
                            (self.n_u, self.n_u))
        self.n_p = 0
        if basis_p is not None:
            npb = int(basis_p.Nbfun)
            self.n_p = int(basis_p.N)
            self.dofs_p = np.asarray(basis_p.element_dofs)  # (npb, nel)
            self.phi_p = np.array([np.asarray(basis_p.basis[a][0].value)
                                   for a in range(npb)])  # (npb, nel, nqp)
            self._phi_p_dx = self.phi_p * self.dx[None]
            self._pu = _Pattern(
                np.broadcast_to(self.dofs_p[None, :, :], (nb, npb, nel)).ravel(),
                np.broadcast_to(self.dofs_u[:, None, :], (nb, npb, nel)).ravel(),
                (self.n_p, self.n_u))

    def gradient(self, u: np.ndarray) -> np.ndarray:
        """``H = ∇u`` at the quadrature points, shape ``(2, 2, nel, nqp)``."""
        ue = np.asarray(u)[self.dofs_u].T  # (nel, nb)
        h = np.matmul(ue[:, None, :], self._grad_a).reshape(self.nel, self.nqp, 4)
        # C order: the constitutive law's contractions over trailing point axes are ~7× slower
        # on a strided array
        return np.ascontiguousarray(h.transpose(2, 0, 1)).reshape(2, 2, self.nel, self.nqp)

    def interpolate_p(self, p: np.ndarray) -> np.ndarray:
        """The scalar field ``p`` at the quadrature points, shape ``(nel, nqp)``."""
        return np.ascontiguousarray(np.einsum("aeq,ae->eq", self.phi_p,
                                              np.asarray(p)[self.dofs_p]))

    def stress_vector(self, P: np.ndarray) -> np.ndarray:
        """``∫ P : ∇φ_a dX`` for ``P (2, 2, nel, nqp)``, shape ``(N_u,)``."""
        Pw = (P.reshape(4, self.nel, self.nqp) * self.dx).transpose(1, 2, 0)  # (nel, nqp, 4)
        local = np.matmul(self._grad_a, Pw.reshape(self.nel, self.nqp * 4, 1))[:, :, 0]
        return np.bincount(self.dofs_u.T.ravel(), local.ravel(), minlength=self.n_u)

    def tangent_matrix(self, A: np.ndarray) -> sp.csr_matrix:
        """``∫ ∇φ_a : A : ∇φ_b dX`` for ``A (2, 2, 2, 2, nel, nqp)``, CSR ``(N_u, N_u)``."""
        nel, nqp, nb = self.nel, self.nqp, self.nb
        Ap = A.reshape(4, 4, nel, nqp).transpose(2, 3, 0, 1)  # (nel, nqp, 4, 4)
        T = np.matmul(self.grad, Ap) * self.dx[:, :, None, None]  # (nel, nqp, nb, 4): test
        Tm = T.transpose(0, 2, 1, 3).reshape(nel, nb, 4 * nqp)
        Gm = self.grad.transpose(0, 2, 1, 3).reshape(nel, nb, 4 * nqp)
        local = np.matmul(Tm, Gm.transpose(0, 2, 1))  # (nel, test, trial)
        return self._uu.matrix(local.transpose(2, 1, 0).ravel())  # (trial, test, nel)

    def coupling_matrix(self, G: np.ndarray) -> sp.csr_matrix:
        """``−∫ ψ_q G : ∇φ_b dX`` for ``G (2, 2, nel, nqp)``, CSR ``(N_p, N_u)``."""
        Gp = G.reshape(4, self.nel, self.nqp).transpose(1, 2, 0)  # (nel, nqp, 4)
        s = np.einsum("eqak,eqk->eqa", self.grad, Gp)  # (nel, nqp, nb)
        return self._pu.matrix(-np.einsum("eqb,ieq->bie", s, self._phi_p_dx).ravel())

    def p_vector(self, f: np.ndarray) -> np.ndarray:
        """``∫ ψ_q f dX`` for ``f (nel, nqp)``, shape ``(N_p,)``."""
        local = np.einsum("aeq,eq->ae", self._phi_p_dx, f)
        return np.bincount(self.dofs_p.ravel(), local.ravel(), minlength=self.n_p)


class FacetAssembly:
    """The follower-pressure integrals on the facets of a vector ``FacetBasis``, all
    basis functions at once (scikit-fem evaluates its forms one basis function, or one pair,
    at a time: 12 and 144 calls for the vector P2 element):

    * the follower load :math:`f_a = -\\int p\\,(\\mathrm{cof}\\,F\\,N)\\cdot\\phi_a\\,dA`,
      shape ``(N_u,)``, with ``F = I + ∇u`` on the facets;
    * its derivative :math:`D_{ab} = -\\int p\\,(\\mathrm{cof}\\,\\nabla\\phi_b\\,N)\\cdot
      \\phi_a\\,dA` (linear in ``p``, independent of ``u`` in 2D), CSR ``(N_u, N_u)``, from
      the same triplets as scikit-fem's (rows test, columns trial).
    """

    def __init__(self, basis: Any) -> None:
        nb = int(basis.Nbfun)
        value = np.array([np.asarray(basis.basis[a][0].value) for a in range(nb)])
        grad = np.array([np.asarray(basis.basis[a][0].grad) for a in range(nb)])
        nf, nq = value.shape[2], value.shape[3]
        self.nf, self.nq, self.nb = nf, nq, nb
        self.n_u = int(basis.N)
        self.dofs = np.asarray(basis.element_dofs)  # (nb, nf)
        dx = np.asarray(basis.dx)  # (nf, nq)
        n = np.asarray(basis.normals)  # (2, nf, nq)
        # (nf, nq, nb, 2, 2) gradients and (nf, nq, nb, 2) values of the basis functions
        self.grad = np.ascontiguousarray(grad.transpose(3, 4, 0, 1, 2))
        self._phi_dx = np.ascontiguousarray(value.transpose(2, 3, 0, 1)) * dx[:, :, None, None]
        self._n = np.ascontiguousarray(n.transpose(1, 2, 0))  # (nf, nq, 2)
        # cof(∇φ_b) N, shape (nf, nq, nb, 2)
        g = self.grad
        nx, ny = self._n[:, :, None, 0], self._n[:, :, None, 1]
        cof_n = np.stack([g[..., 1, 1] * nx - g[..., 1, 0] * ny,
                          -g[..., 0, 1] * nx + g[..., 0, 0] * ny], axis=-1)
        # (nf, nq, test a, trial b): φ_a · (cof ∇φ_b N) dA
        self._m = np.einsum("eqai,eqbi->eqab", self._phi_dx, cof_n)
        self._pattern = _Pattern(np.broadcast_to(self.dofs[None, :, :], (nb, nb, nf)).ravel(),
                                 np.broadcast_to(self.dofs[:, None, :], (nb, nb, nf)).ravel(),
                                 (self.n_u, self.n_u))

    def load(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``−∫ p (cof F N)·φ_a dA`` for ``p (nf, nq)`` (Pa), shape ``(N_u,)``."""
        ue = np.asarray(u)[self.dofs].T  # (nf, nb)
        H = np.einsum("eqaij,ea->eqij", self.grad, ue)  # (nf, nq, 2, 2)
        nx, ny = self._n[..., 0], self._n[..., 1]
        t = np.stack([(1.0 + H[..., 1, 1]) * nx - H[..., 1, 0] * ny,
                      -H[..., 0, 1] * nx + (1.0 + H[..., 0, 0]) * ny], axis=-1)  # (nf, nq, 2)
        local = -np.einsum("eqai,eqi->ae", self._phi_dx, t * p[..., None])
        return np.bincount(self.dofs.ravel(), local.ravel(), minlength=self.n_u)

    def derivative(self, p: np.ndarray) -> sp.csr_matrix:
        """``−∫ p (cof ∇φ_b N)·φ_a dA`` for ``p (nf, nq)`` (Pa), CSR ``(N_u, N_u)``."""
        local = -np.einsum("eq,eqab->bae", p, self._m)  # (trial, test, facet)
        return self._pattern.matrix(local.ravel())
