"""The hyperelastic solid's vectorised cell integrals against scikit-fem's forms.

:class:`airwayfsi.solid._cell_assembly.CellAssembly` computes the solid's cell integrals for all
basis-function pairs at once (performance only). Each of them must be the scikit-fem form the
module states (``_stress_form``, ``_tangent_form``, ``_coupling_form``, ``_constraint_form``)
to the order of the floating-point sums, on a straight and on a curved (isoparametric) mesh,
and a whole solve with them the solve through the forms to 1e-10. The same for the follower
pressure's facet integrals (:class:`~airwayfsi.solid._cell_assembly.FacetAssembly`:
``_pressure_form`` with ``t = cof(F) N`` and ``_follower_derivative_form``).

Mutations tried: the displacement gradient transposed (``H_Ji`` for ``H_iJ``), the tangent's
quadrature weights dropped, the coupling's sign flipped: each fails the tests below.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import scipy.sparse as sp
import skfem

from airwayfsi.solid.hyperelastic import (
    HyperelasticMaterial,
    HyperelasticSolid,
    PressureLoad,
    _constitutive,
    _constraint_form,
    _coupling_form,
    _follower_derivative_form,
    _pressure_form,
    _stress_form,
    _tangent_form,
)


def block(n: int, curved: bool) -> skfem.MeshTri1:
    """The unit square in n × n cells (P2 geometry with its edge midpoints moved when
    ``curved``), boundaries ``left`` and ``top``."""
    mesh = skfem.MeshTri.init_tensor(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    m2 = skfem.MeshTri2.from_mesh(mesh)
    if curved:
        doflocs = m2.doflocs.copy()
        mid = np.arange(mesh.nvertices, doflocs.shape[1])
        doflocs[1, mid] += 0.02 * np.sin(np.pi * doflocs[0, mid]) * doflocs[1, mid]
        m2 = skfem.MeshTri2(doflocs, m2.t)
    return m2.with_boundaries({"left": lambda x: x[0] < 1e-9, "top": lambda x: x[1] > 1 - 1e-9})


def random_state(solid: HyperelasticSolid, scale: float, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    u = scale * rng.standard_normal(solid.ndofs_u)
    p = rng.standard_normal(solid.ndofs - solid.ndofs_u)
    return u, p


def rel(a: Any, b: Any) -> float:
    if sp.issparse(a):
        return float(abs(a - b).max() / abs(a).max())
    return float(np.abs(a - b).max() / np.abs(a).max())


@pytest.mark.parametrize("curved", [False, True])
@pytest.mark.parametrize("model", ["neo-hookean", "mooney-rivlin", "svk"])
def test_cell_integrals_are_the_forms(curved: bool, model: str) -> None:
    material = HyperelasticMaterial(model, 1e4, 0.45)  # type: ignore[arg-type]
    solid = HyperelasticSolid(block(4, curved), material, ["left"])
    cells = solid._cells
    u, p = random_state(solid, 0.005, 1)
    H = np.asarray(solid.basis_u.interpolate(u).grad)
    assert solid.basis_p is not None
    pq = np.asarray(solid.basis_p.interpolate(p))
    assert np.min(1.0 + H[0, 0] + H[1, 1] + H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]) > 0.5
    assert rel(H, cells.gradient(u)) < 1e-13
    assert rel(pq, cells.interpolate_p(p)) < 1e-13
    c = _constitutive(material, H, pq, tangent=True)
    assert c.A is not None
    assert rel(_stress_form.assemble(solid.basis_u, P=c.P), cells.stress_vector(c.P)) < 1e-12
    K_forms = sp.csr_matrix(_tangent_form.assemble(solid.basis_u, A=c.A))
    K = cells.tangent_matrix(c.A)
    assert rel(K_forms, K) < 1e-12
    K_forms.sort_indices()
    K.sort_indices()
    assert np.array_equal(K_forms.indptr, K.indptr) and np.array_equal(K_forms.indices,
                                                                         K.indices)
    B_forms = sp.csr_matrix(_coupling_form.assemble(solid.basis_u, solid.basis_p, G=c.G))
    assert rel(B_forms, cells.coupling_matrix(c.G)) < 1e-12
    g_forms = _constraint_form.assemble(solid.basis_p, g=c.g)
    assert rel(g_forms, -cells.p_vector(c.g)) < 1e-12


@pytest.mark.parametrize("curved", [False, True])
@pytest.mark.parametrize("split", [False, True])
def test_follower_integrals_are_the_forms(curved: bool, split: bool) -> None:
    material = HyperelasticMaterial("neo-hookean", 1e4, 0.45)
    solid = HyperelasticSolid(block(4, curved), material, ["left"])
    fb = solid._split_facet_basis("top") if split else solid._facet_basis("top")
    cells = solid._facet_cells(fb)
    u, _ = random_state(solid, 0.005, 2)
    x = np.asarray(fb.global_coordinates())
    p = 300.0 + 200.0 * np.sin(3.0 * x[0]) * (1.0 + x[1])
    F = np.eye(2)[:, :, None, None] + np.asarray(fb.interpolate(u).grad)
    cof = np.array([[F[1, 1], -F[1, 0]], [-F[0, 1], F[0, 0]]])
    t = np.einsum("ij...,j...->i...", cof, np.asarray(fb.normals))
    assert rel(_pressure_form.assemble(fb, p=p, t=t), cells.load(p, u)) < 1e-12
    D_forms = sp.csr_matrix(_follower_derivative_form.assemble(fb, p=p))
    D = cells.derivative(p)
    assert rel(D_forms, D) < 1e-12
    D_forms.sort_indices()
    D.sort_indices()
    assert np.array_equal(D_forms.indptr, D.indptr) and np.array_equal(D_forms.indices,
                                                                         D.indices)


class _Forms:
    """The cell integrals through scikit-fem's forms (the reference path)."""

    def __init__(self, solid: HyperelasticSolid) -> None:
        self.solid = solid

    def gradient(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(self.solid.basis_u.interpolate(u).grad)

    def interpolate_p(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(self.solid.basis_p.interpolate(p))  # type: ignore[union-attr]

    def stress_vector(self, P: np.ndarray) -> np.ndarray:
        return np.asarray(_stress_form.assemble(self.solid.basis_u, P=P))

    def tangent_matrix(self, A: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix(_tangent_form.assemble(self.solid.basis_u, A=A))

    def coupling_matrix(self, G: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix(_coupling_form.assemble(self.solid.basis_u, self.solid.basis_p,
                                                     G=G))

    def p_vector(self, f: np.ndarray) -> np.ndarray:
        return -np.asarray(_constraint_form.assemble(self.solid.basis_p, g=f))


def test_a_solve_is_the_solve_through_the_forms() -> None:
    """A large deformation (follower pressure on the top, several Newton iterations) solved
    with the vectorised integrals and with the forms: the same iterations, the same state to
    1e-10."""
    material = HyperelasticMaterial("neo-hookean", 1e4, 0.499)
    out = []
    for reference in (False, True):
        solid = HyperelasticSolid(block(4, True), material, ["left"])
        if reference:
            solid._cells = _Forms(solid)  # type: ignore[assignment]
        out.append(solid.solve(pressures=(PressureLoad("top", 800.0),), n_steps=2))
    fast, ref = out
    assert fast.iterations == ref.iterations and sum(ref.iterations) >= 6
    assert rel(ref.displacement, fast.displacement) < 1e-10
    assert rel(ref.pressure, fast.pressure) < 1e-10
    assert np.max(np.abs(ref.displacement)) > 0.05  # a large deformation of the unit block
