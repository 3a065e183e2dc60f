"""Unit tests of :mod:`airwayfsi.solid.linear`: materials, validation, patch tests."""

from __future__ import annotations

import numpy as np
import pytest
import skfem

from airwayfsi.solid import ElasticMaterial, LinearElasticSolid, SolidState, lame_parameters
from airwayfsi.solid.linear import hat_weights

E_PA = 1e4
SIGMA_PA = 100.0  # uniaxial tension
ELEMENTS = ["taylor-hood", "p2", "p1"]


def unit_square(quadratic: bool) -> skfem.MeshTri1:
    """[0, 1 cm]^2, boundaries left, right, bottom, top."""
    mesh = skfem.MeshTri1.init_sqsymmetric().refined(2).scaled(1e-2)
    if quadratic:
        mesh = skfem.MeshTri2.from_mesh(mesh)
    return mesh.with_defaults()


def test_lame_parameters() -> None:
    lam, mu = lame_parameters(1.0, 0.25)
    assert lam == pytest.approx(0.4) and mu == pytest.approx(0.4)
    material = ElasticMaterial(2.6e4, 0.3)
    assert material.shear_modulus_Pa == pytest.approx(1e4)
    assert material.lame_lambda_Pa == pytest.approx(2.6e4 * 0.3 / (1.3 * 0.4))


@pytest.mark.parametrize(
    ("E", "nu", "field"),
    [
        (1e4, 0.5, "poisson_ratio"),
        (1e4, 0.6, "poisson_ratio"),
        (1e4, -1.0, "poisson_ratio"),
        (1e4, float("nan"), "poisson_ratio"),
        (0.0, 0.3, "youngs_modulus_Pa"),
        (-1.0, 0.3, "youngs_modulus_Pa"),
        (float("inf"), 0.3, "youngs_modulus_Pa"),
    ],
)
def test_material_validation(E: float, nu: float, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        ElasticMaterial(E, nu)


def test_bad_solid_arguments() -> None:
    mesh = unit_square(quadratic=False)
    material = ElasticMaterial(E_PA, 0.45)
    with pytest.raises(ValueError, match=r"'wall'.*bottom, left, right, top"):
        LinearElasticSolid(mesh, material, clamped=["wall"])
    with pytest.raises(ValueError, match="'sym'"):
        LinearElasticSolid(mesh, material, clamped=["left"], roller={"sym": 1})
    with pytest.raises(ValueError, match="roller"):
        LinearElasticSolid(mesh, material, clamped=["left"], roller={"bottom": 2})
    with pytest.raises(ValueError, match="element"):
        LinearElasticSolid(mesh, material, clamped=["left"], element="q2")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="poisson_ratio"):
        LinearElasticSolid(mesh, ElasticMaterial(E_PA, 0.0), clamped=["left"])
    with pytest.raises(TypeError, match="MeshTri"):
        LinearElasticSolid(skfem.MeshQuad().with_defaults(), material, clamped=["left"])
    with pytest.raises(ValueError, match="none"):
        LinearElasticSolid(skfem.MeshTri1(), material, clamped=["left"])

    solid = LinearElasticSolid(mesh, material, clamped=["left"])
    for method in (solid.boundary_nodes, lambda b: solid.pressure_load(b, np.hypot)):
        with pytest.raises(ValueError, match="available boundaries"):
            method("wall")
    with pytest.raises(ValueError, match="available boundaries"):
        solid.boundary_pressure_operator("wall", np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="strictly increasing"):
        solid.boundary_pressure_operator("right", np.array([0.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="ndofs"):
        solid.solve(np.zeros(solid.ndofs_u))
    with pytest.raises(ValueError, match="ndofs"):
        solid.solve(np.zeros((solid.ndofs, 2)))
    with pytest.raises(ValueError, match="ndofs"):
        solid.solve_many(np.zeros(solid.ndofs))


def test_hat_weights_match_np_interp() -> None:
    x_nodes = np.array([-1.0, 0.0, 0.5, 2.0])
    values = np.array([3.0, -1.0, 2.0, 5.0])
    x = np.linspace(-3.0, 4.0, 57)
    np.testing.assert_allclose(hat_weights(x, x_nodes) @ values, np.interp(x, x_nodes, values))
    np.testing.assert_allclose(hat_weights(x, np.array([1.0])) @ np.array([7.0]), 7.0)


@pytest.mark.parametrize("quadratic", [False, True])
@pytest.mark.parametrize("element", ELEMENTS)
@pytest.mark.parametrize("nu", [0.3, 0.4999])
def test_uniaxial_tension_patch_test(quadratic: bool, element: str, nu: float) -> None:
    r"""Linear field reproduced exactly by all elements, straight and isoparametric meshes.

    Rollers u_x = 0 on x = 0 and u_y = 0 on y = 0, traction sigma e_x on x = L (a pressure
    p = -sigma), top free: plane-strain uniaxial stress,
    eps_xx = (1 - nu^2) sigma / E, eps_yy = -nu (1 + nu) sigma / E, p = -lambda div u = -nu sigma.
    """
    solid = LinearElasticSolid(
        unit_square(quadratic),
        ElasticMaterial(E_PA, nu),
        clamped=[],
        element=element,  # type: ignore[arg-type]
        roller={"left": 0, "bottom": 1},
    )
    state = solid.solve(solid.pressure_load("right", lambda x, y: np.full_like(x, -SIGMA_PA)))
    assert isinstance(state, SolidState)
    assert (state.pressure is None) == (element != "taylor-hood")
    eps_xx = (1.0 - nu**2) * SIGMA_PA / E_PA
    eps_yy = -nu * (1.0 + nu) * SIGMA_PA / E_PA
    x, y = solid.basis_u.doflocs[:, solid.basis_u.nodal_dofs[0]]
    disp, pressure = solid.vertex_fields(state)
    scale = eps_xx * 1e-2
    np.testing.assert_allclose(disp[0], eps_xx * x, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(disp[1], eps_yy * y, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(pressure, -nu * SIGMA_PA, rtol=1e-6)

    points, dofs_x, dofs_y = solid.boundary_nodes("right")
    n_nodes = 9 if element == "p1" else 17  # refined(2) of init_sqsymmetric: 8 edges per side
    assert points.shape == (2, n_nodes) and dofs_x.shape == dofs_y.shape == (n_nodes,)
    np.testing.assert_allclose(points[0], 1e-2)
    np.testing.assert_allclose(state.displacement[dofs_x], eps_xx * 1e-2, rtol=1e-9)


def test_clamped_dofs_are_zero() -> None:
    solid = LinearElasticSolid(unit_square(True), ElasticMaterial(E_PA, 0.49), clamped=["left"])
    state = solid.solve(solid.pressure_load("top", lambda x, y: 10.0 * x / 1e-2))
    _, dofs_x, dofs_y = solid.boundary_nodes("left")
    assert np.all(state.displacement[dofs_x] == 0.0) and np.all(state.displacement[dofs_y] == 0.0)
    assert np.abs(state.displacement).max() > 0.0
    assert solid.n_factorizations == 1


def test_backward_error_tells_a_stable_solve_from_a_perturbed_one() -> None:
    """The componentwise backward error of the factorisation checks
    (:func:`airwayfsi.solid.linear.backward_error`): on an ill-conditioned but stably solved
    system (a graded diagonal spanning 1e-12 … 1 plus a small random symmetric perturbation)
    it is at round-off, ≤ 1e-14; a solution perturbed by 1e-7 relative gives about 1e-7."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    from airwayfsi.solid.linear import backward_error

    rng = np.random.default_rng(3)
    n = 400
    r = sp.random(n, n, density=0.01, random_state=4)
    a = sp.csc_matrix(sp.diags(np.logspace(-12, 0, n)) + 1e-13 * (r + r.T))
    b = rng.standard_normal(n)
    x = splu(a).solve(b)
    assert backward_error(a, x, b) < 1e-14
    bad = x * (1.0 + 1e-7 * rng.standard_normal(n))
    assert 1e-8 < backward_error(a, bad, b) < 1e-6
