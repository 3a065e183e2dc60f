r"""Verification of :mod:`airwayfsi.solid` on the Lamé thick-walled cylinder.

Plane strain, quarter annulus :math:`a \le r \le b`, :math:`0 \le \theta \le \pi/2`,
internal pressure :math:`p` on :math:`r = a`, free outer arc :math:`r = b`, symmetry
rollers :math:`u_y = 0` on :math:`y = 0` and :math:`u_x = 0` on :math:`x = 0`.  The
closed-form solution is radial, :math:`u = u_r(r)\,e_r`, with

.. math::

    u_r(r) = \frac{(1+\nu)\,p\,a^2}{E\,(b^2 - a^2)}
             \left[(1 - 2\nu)\,r + \frac{b^2}{r}\right],

and the solid pressure :math:`-\lambda\,\nabla\cdot u = -2\nu\,p\,a^2/(b^2-a^2)` is
constant.  Dimensional values: a = 5 mm, b = 10 mm, E = 10 kPa, p = 100 Pa.

The meshes are structured in (r, theta) and quadratic (``MeshTri2``): all P2 geometry
nodes (vertices and edge midpoints of the parameter-space mesh) are mapped exactly by
(r, theta) -> (r cos theta, r sin theta), so the arcs are exactly curved at the nodes.

Measured (relative L2 displacement error by quadrature on meshes nr x ntheta; slope =
np.polyfit of log error against log h with h = 1/nr, over the three coarse meshes and,
in brackets, over all five):

    element      nu      4x8      8x16     16x32    32x64    64x128   slope
    taylor-hood  0.3     2.505e-4 3.086e-5 3.823e-6 4.771e-7 5.966e-8 3.02 (3.01)
    taylor-hood  0.499   3.094e-4 3.778e-5 4.664e-6 5.814e-7 7.267e-8 3.03 (3.01)
    taylor-hood  0.4999  3.097e-4 3.781e-5 4.668e-6 5.819e-7 7.274e-8 3.03 (3.01)
    p2           0.3     3.831e-4 3.750e-5 4.084e-6                   3.28
    p2           0.4999  2.707e-2 3.501e-3 4.899e-4                   2.89
    p1           0.3     1.647e-2 5.316e-3 1.449e-3 3.711e-4 9.339e-5 1.75 (1.88)
    p1           0.4999  8.065e-1 5.494e-1 3.377e-1 2.068e-1 1.065e-1 0.63 (0.73)

Taylor-Hood vertex pressure on 16x32: max relative error 1.4e-4 (nu = 0.3 and 0.4999).
The default tests use the three coarse meshes (whole file about 2 s); the 5-mesh study
is ``@pytest.mark.slow`` (nu = 0.4999 only; the 64x128 solve takes about 10 s).
"""

from __future__ import annotations

from functools import cache, partial

import numpy as np
import pytest
import skfem
from skfem.helpers import dot

from airwayfsi.solid import ElasticMaterial, LinearElasticSolid, SolidState
from airwayfsi.solid import linear as linear_module

A_M, B_M = 5e-3, 10e-3  # inner and outer radius (m)
E_PA = 1e4  # Young's modulus (Pa)
P_PA = 100.0  # internal pressure (Pa)
SYMMETRY = {"bottom": 1, "left": 0}  # u_y = 0 on y = 0, u_x = 0 on x = 0
COARSE = ((4, 8), (8, 16), (16, 32))
FINE = ((4, 8), (8, 16), (16, 32), (32, 64), (64, 128))


def quarter_annulus(nr: int, ntheta: int, a: float = A_M, b: float = B_M) -> skfem.MeshTri2:
    """Structured curved quadratic mesh of a <= r <= b, 0 <= theta <= pi/2.

    Boundaries: ``inner`` (r = a), ``outer`` (r = b), ``bottom`` (y = 0), ``left`` (x = 0).
    """
    param = skfem.MeshTri1.init_tensor(
        np.linspace(a, b, nr + 1), np.linspace(0.0, 0.5 * np.pi, ntheta + 1)
    ).with_boundaries(
        {
            "inner": lambda x: np.isclose(x[0], a),
            "outer": lambda x: np.isclose(x[0], b),
            "bottom": lambda x: np.isclose(x[1], 0.0),
            "left": lambda x: np.isclose(x[1], 0.5 * np.pi),
        }
    )
    quad = skfem.MeshTri2.from_mesh(param)  # same t, hence same facet numbering
    r, theta = quad.doflocs
    return skfem.MeshTri2(
        doflocs=np.vstack((r * np.cos(theta), r * np.sin(theta))),
        t=quad.t,
        _boundaries=param.boundaries,
    )


def exact_displacement(
    x: np.ndarray, y: np.ndarray, nu: float, a: float = A_M, b: float = B_M
) -> np.ndarray:
    """Plane-strain Lamé displacement (m), shape ``(2,) + x.shape``."""
    r = np.sqrt(x**2 + y**2)
    u_r = (1.0 + nu) * P_PA * a**2 / (E_PA * (b**2 - a**2)) * ((1.0 - 2.0 * nu) * r + b**2 / r)
    return np.array([u_r * x / r, u_r * y / r])


def relative_l2_error(solid: LinearElasticSolid, u: np.ndarray, nu: float) -> float:
    """||u_h - u|| / ||u|| in L2, by quadrature (order 8) on the curved cells."""
    basis = skfem.CellBasis(solid.mesh, solid.basis_u.elem, intorder=8)

    @skfem.Functional
    def error_sq(w: skfem.assembly.form.FormExtraParams) -> np.ndarray:
        d = w.uh - exact_displacement(w.x[0], w.x[1], nu)
        return dot(d, d)

    @skfem.Functional
    def norm_sq(w: skfem.assembly.form.FormExtraParams) -> np.ndarray:
        ue = exact_displacement(w.x[0], w.x[1], nu)
        return dot(ue, ue)

    e2 = error_sq.assemble(basis, uh=basis.interpolate(u))
    return float(np.sqrt(e2 / norm_sq.assemble(basis)))


def uniform(x: np.ndarray, y: np.ndarray, value: float) -> np.ndarray:
    return np.full_like(x, value)


def internal_pressure(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return uniform(x, y, P_PA)


def lame_solid(nr: int, ntheta: int, nu: float, element: str) -> LinearElasticSolid:
    return LinearElasticSolid(
        quarter_annulus(nr, ntheta),
        ElasticMaterial(E_PA, nu),
        clamped=[],
        element=element,  # type: ignore[arg-type]
        roller=SYMMETRY,
    )


@cache
def lame_case(nr: int, ntheta: int, nu: float, element: str) -> tuple[float, float]:
    """(relative L2 error, mesh size 1/nr) of one solve, cached across tests."""
    solid = lame_solid(nr, ntheta, nu, element)
    state = solid.solve(solid.pressure_load("inner", internal_pressure))
    return relative_l2_error(solid, state.displacement, nu), 1.0 / nr


def errors_and_slope(
    meshes: tuple[tuple[int, int], ...], nu: float, element: str
) -> tuple[np.ndarray, float]:
    errs, hs = zip(*(lame_case(nr, nt, nu, element) for nr, nt in meshes), strict=True)
    slope = float(np.polyfit(np.log(hs), np.log(errs), 1)[0])
    return np.array(errs), slope


# ------------------------------------------------------------------ Taylor-Hood convergence


@pytest.mark.parametrize("nu", [0.3, 0.499, 0.4999])
def test_taylor_hood_converges_at_third_order_for_any_nu(nu: float) -> None:
    errs, slope = errors_and_slope(COARSE, nu, "taylor-hood")
    assert slope >= 2.8, (errs, slope)  # measured 3.02-3.03
    assert np.all(np.diff(errs) < 0.0)
    assert errs[-1] < 1.0e-5, errs  # measured 3.8e-6 (0.3), 4.7e-6 (0.499, 0.4999) on 16x32


def test_taylor_hood_error_independent_of_nu() -> None:
    """Same error at nu = 0.499 and 0.4999 (no locking); within 30 % of nu = 0.3."""
    e3 = errors_and_slope(COARSE, 0.3, "taylor-hood")[0]
    e499 = errors_and_slope(COARSE, 0.499, "taylor-hood")[0]
    e4999 = errors_and_slope(COARSE, 0.4999, "taylor-hood")[0]
    np.testing.assert_allclose(e4999, e499, rtol=0.01)  # measured 0.1 %
    np.testing.assert_allclose(e4999, e3, rtol=0.3)  # measured 22 %


@pytest.mark.slow
def test_taylor_hood_fine_study() -> None:
    """Five meshes down to 64x128 (74,691 dofs, about 10 s): still third order at nu = 0.4999."""
    errs, slope = errors_and_slope(FINE, 0.4999, "taylor-hood")
    assert slope >= 2.9, (errs, slope)  # measured 3.01
    assert np.all(np.diff(np.log(errs)) < -2.8 * np.log(2.0)), errs  # each halving: >= 7x
    assert errs[-1] < 2.0e-7, errs  # measured 7.3e-8 on 64x128


# ------------------------------------------------------------------ locking (why Taylor-Hood)


def test_p1_locks_as_nu_tends_to_half() -> None:
    """P1 is unusable for nearly incompressible tissue; this is why Taylor-Hood is the default."""
    th, _ = errors_and_slope(COARSE, 0.4999, "taylor-hood")
    p1_locked, slope_locked = errors_and_slope(COARSE, 0.4999, "p1")
    p1_comp, slope_comp = errors_and_slope(COARSE, 0.3, "p1")
    # measured ratio P1/TH at nu = 0.4999: 2.6e3, 1.5e4, 7.2e4
    assert np.all(p1_locked > 1.0e3 * th)
    # measured ratio P1(0.4999)/P1(0.3): 49, 103, 233 -- grows under refinement
    assert p1_locked[-1] > 100.0 * p1_comp[-1]
    assert np.all(np.diff(p1_locked / p1_comp) > 0.0)
    # measured slopes 0.63 (locked) vs 1.75 (nu = 0.3)
    assert slope_locked < 1.0 < 1.5 < slope_comp


def test_p2_degrades_as_nu_tends_to_half() -> None:
    p2_locked, _ = errors_and_slope(COARSE, 0.4999, "p2")
    th, _ = errors_and_slope(COARSE, 0.4999, "taylor-hood")
    assert np.all(p2_locked > 50.0 * th)  # measured ratio 87, 93, 105


# ------------------------------------------------------------------ solution fields


@pytest.mark.parametrize("nu", [0.3, 0.4999])
def test_taylor_hood_vertex_fields_and_boundary_nodes(nu: float) -> None:
    solid = lame_solid(16, 32, nu, "taylor-hood")
    state = solid.solve(solid.pressure_load("inner", internal_pressure))
    assert isinstance(state, SolidState) and state.pressure is not None
    assert state.displacement.shape == (solid.ndofs_u,)
    assert state.pressure.shape == (solid.ndofs - solid.ndofs_u,)

    disp, pressure = solid.vertex_fields(state)
    nverts = solid.mesh.t.max() + 1
    assert disp.shape == (2, nverts) and pressure.shape == (nverts,)
    vertices = solid.mesh.doflocs[:, :nverts]  # MeshTri2 lists the vertices first
    exact = exact_displacement(vertices[0], vertices[1], nu)
    assert np.abs(disp - exact).max() < 5e-5 * np.abs(exact).max()  # measured 1.4e-5
    p_exact = -2.0 * nu * P_PA * A_M**2 / (B_M**2 - A_M**2)
    assert np.abs(pressure - p_exact).max() < 5e-4 * abs(p_exact)  # measured 1.4e-4

    points, dofs_x, dofs_y = solid.boundary_nodes("inner")
    assert points.shape == (2, 2 * 32 + 1)  # 33 vertices + 32 curved-edge midpoints
    np.testing.assert_allclose(np.hypot(*points), A_M, rtol=1e-14)
    assert np.all(np.diff(points[0]) > 0.0)
    u_nodes = np.array([state.displacement[dofs_x], state.displacement[dofs_y]])
    exact_nodes = exact_displacement(points[0], points[1], nu)
    assert np.abs(u_nodes - exact_nodes).max() < 5e-5 * np.abs(exact_nodes).max()


def test_si_units_match_dimensionless_problem() -> None:
    """Regression for the diagonal equilibration before SuperLU.

    Without it, on 16x32 the SI-unit solution differed from the scaled dimensionless one
    by 5.4e-8 (5e-7 on 32x64, and the 64x128 error stalled at 4e-7); with it, 2.5e-11.
    """
    solutions = []
    for a, b, E, p in [(1.0, 2.0, 1.0, 1.0), (A_M, B_M, E_PA, P_PA)]:
        solid = LinearElasticSolid(
            quarter_annulus(16, 32, a, b), ElasticMaterial(E, 0.4999), [], roller=SYMMETRY
        )
        load = solid.pressure_load("inner", partial(uniform, value=p))
        state = solid.solve(load)
        solutions.append(state.displacement / (p * a / E))
    ref = np.abs(solutions[0]).max()
    assert np.abs(solutions[0] - solutions[1]).max() < 1e-9 * ref


# ------------------------------------------------------------------ loads and solver reuse


@pytest.mark.parametrize("element", ["taylor-hood", "p2", "p1"])
def test_boundary_pressure_operator_equals_pressure_load(element: str) -> None:
    solid = lame_solid(8, 16, 0.45, element)
    rng = np.random.default_rng(1)
    # grid extends beyond the inner arc's x range [0, a] on the left and stops inside it on the
    # right, so both the interpolation and the constant extension are exercised
    x_nodes = np.linspace(-1e-3, 4e-3, 9)
    p_nodes = 50.0 + 100.0 * rng.random(x_nodes.size)
    G = solid.boundary_pressure_operator("inner", x_nodes)
    assert G.shape == (solid.ndofs, x_nodes.size)
    f = solid.pressure_load("inner", lambda x, y: np.interp(x, x_nodes, p_nodes))
    assert np.linalg.norm(G @ p_nodes - f) <= 1e-12 * np.linalg.norm(f)
    assert np.all(f[solid.ndofs_u :] == 0.0)
    # uniform nodal values reproduce the uniform-pressure load
    f1 = solid.pressure_load("inner", internal_pressure)
    np.testing.assert_allclose(
        G @ np.full(x_nodes.size, P_PA), f1, rtol=0, atol=1e-13 * abs(f1).max()
    )


def test_pressure_load_resultant_is_pressure_times_chord() -> None:
    """Net force of p on the quarter arc r = a is p * a in each of x and y (per unit depth)."""
    solid = lame_solid(4, 8, 0.3, "taylor-hood")
    f = solid.pressure_load("inner", internal_pressure)[: solid.ndofs_u]
    fx, fy = f[solid.basis_u.nodal_dofs[0]].sum(), f[solid.basis_u.nodal_dofs[1]].sum()
    fx += f[solid.basis_u.facet_dofs[0]].sum()
    fy += f[solid.basis_u.facet_dofs[1]].sum()
    # traction p e_r on the inner arc: integral of p cos(theta) a dtheta = p a (negative n = -e_r)
    np.testing.assert_allclose([fx, fy], [P_PA * A_M, P_PA * A_M], rtol=1e-12)


def test_factorisation_is_reused(monkeypatch: pytest.MonkeyPatch) -> None:
    solid = lame_solid(8, 16, 0.4999, "taylor-hood")
    assert solid.n_factorizations == 1

    def no_refactorisation(*args: object, **kwargs: object) -> None:
        raise AssertionError("solve() must not factorise again")

    monkeypatch.setattr(linear_module, "splu", no_refactorisation)
    monkeypatch.setattr(skfem.BilinearForm, "assemble", no_refactorisation)
    f1 = solid.pressure_load("inner", internal_pressure)
    f2 = solid.pressure_load("inner", lambda x, y: 40.0 * (1.0 + x / A_M))
    s1, s2, s1_again = solid.solve(f1), solid.solve(f2), solid.solve(f1)
    many = solid.solve_many(np.column_stack((f1, f2, f1 - 2.0 * f2)))
    assert solid.n_factorizations == 1
    assert many.shape == (solid.ndofs_u, 3)
    np.testing.assert_array_equal(s1.displacement, s1_again.displacement)
    # SuperLU's multi-column triangular solves round differently: measured 5.6e-11 relative
    atol = 1e-9 * np.abs(s1.displacement).max()
    np.testing.assert_allclose(many[:, 0], s1.displacement, rtol=0, atol=atol)
    np.testing.assert_allclose(many[:, 1], s2.displacement, rtol=0, atol=atol)
    np.testing.assert_allclose(
        many[:, 2], s1.displacement - 2.0 * s2.displacement, rtol=0, atol=atol
    )
