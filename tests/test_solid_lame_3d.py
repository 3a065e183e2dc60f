r"""Verification of the 3D Taylor–Hood solid (:mod:`airwayfsi.solid.linear3d`) on Lamé's
thick-walled cylinder in plane strain.

A quarter of the ring ``a ≤ r ≤ b`` extruded over ``0 ≤ z ≤ L`` (curved quadratic tetrahedra,
:func:`~airwayfsi.geometry.extrude.extrude_mesh`), uniform external pressure ``p`` on
``r = b``, free inner surface, symmetry rollers ``u_y = 0`` on ``y = 0`` and ``u_x = 0`` on
``x = 0``, and ``w = 0`` on both end faces (rollers: plane strain). The exact solution is
radial and independent of ``z``:

.. math::

    u_r(r) = -\frac{(1+\nu)\,p\,b^2}{E\,(b^2 - a^2)}
              \left[(1 - 2\nu)\,r + \frac{a^2}{r}\right], \qquad w = 0,

and the solid pressure ``−λ ∇·u = 2ν p b²/(b² − a²)`` is constant. a = 5 mm, b = 10 mm,
L = 5 mm, E = 10 kPa, p = 100 Pa.

Measured (relative L2 displacement error, meshes nr × nθ × nz = n × 2n × n; observed order
``log2(e_{n/2}/e_n)`` between successive meshes):

    nu      n=1       n=2       n=4       n=8       orders
    0.3     5.88e-3   1.06e-3   1.47e-4   1.85e-5   2.48 2.84 2.99
    0.499   1.20e-2   2.05e-3   2.83e-4   3.52e-5   2.54 2.86 3.01

Vertex pressure, max relative error at n = 4: 1.3e-3 (ν = 0.3), 1.6e-3 (ν = 0.499). The default
tests use n = 1, 2, 4 (about 1 s); n = 8 (30k unknowns, about 8 s) is ``@pytest.mark.slow``.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import skfem
from skfem.helpers import dot

from airwayfsi.geometry.extrude import extrude_mesh
from airwayfsi.solid import ElasticMaterial
from airwayfsi.solid.linear3d import LinearElasticSolid3D

A_M, B_M, L_M = 5e-3, 10e-3, 5e-3
E_PA, P_PA = 1e4, 100.0
ROLLERS = {"bottom": 1, "left": 0, "end_lo": 2, "end_hi": 2}


def quarter_annulus(nr: int, ntheta: int) -> skfem.MeshTri2:
    """Structured curved quadratic quarter annulus (boundaries inner, outer, bottom, left)."""
    param = skfem.MeshTri1.init_tensor(
        np.linspace(A_M, B_M, nr + 1), np.linspace(0.0, 0.5 * np.pi, ntheta + 1)
    ).with_boundaries({
        "inner": lambda x: np.isclose(x[0], A_M),
        "outer": lambda x: np.isclose(x[0], B_M),
        "bottom": lambda x: np.isclose(x[1], 0.0),
        "left": lambda x: np.isclose(x[1], 0.5 * np.pi),
    })
    quad = skfem.MeshTri2.from_mesh(param)
    r, theta = quad.doflocs
    return skfem.MeshTri2(doflocs=np.vstack((r * np.cos(theta), r * np.sin(theta))),
                          t=quad.t, _boundaries=param.boundaries)


def exact(x: np.ndarray, y: np.ndarray, nu: float) -> np.ndarray:
    """Plane-strain Lamé displacement under external pressure (m), shape (3,) + x.shape."""
    r = np.sqrt(x**2 + y**2)
    ur = -(1.0 + nu) * P_PA * B_M**2 / (E_PA * (B_M**2 - A_M**2)) * ((1.0 - 2.0 * nu) * r
                                                                      + A_M**2 / r)
    return np.array([ur * x / r, ur * y / r, np.zeros_like(r)])


@cache
def lame(n: int, nu: float) -> tuple[float, float]:
    """(relative L2 error of u, max relative error of the vertex pressure) on n × 2n × n."""
    mesh = extrude_mesh(quarter_annulus(n, 2 * n), np.linspace(0.0, L_M, n + 1))
    solid = LinearElasticSolid3D(mesh, ElasticMaterial(E_PA, nu), clamped=[], roller=ROLLERS)
    state = solid.solve(solid.pressure_load_xyz("outer", lambda x, y, z: np.full_like(x, P_PA)))
    basis = skfem.CellBasis(mesh, solid.basis_u.elem, intorder=6)

    @skfem.Functional
    def err(w: skfem.assembly.form.FormExtraParams) -> np.ndarray:
        d = w.uh - exact(w.x[0], w.x[1], nu)
        return dot(d, d)

    @skfem.Functional
    def norm(w: skfem.assembly.form.FormExtraParams) -> np.ndarray:
        e = exact(w.x[0], w.x[1], nu)
        return dot(e, e)

    e2 = err.assemble(basis, uh=basis.interpolate(state.displacement))
    _, p = solid.vertex_fields(state)
    p_exact = 2.0 * nu * P_PA * B_M**2 / (B_M**2 - A_M**2)
    return float(np.sqrt(e2 / norm.assemble(basis))), float(np.max(np.abs(p / p_exact - 1.0)))


@pytest.mark.parametrize("nu", [0.3, 0.499])
def test_lame_3d_plane_strain_converges_at_third_order(nu: float) -> None:
    errors = np.array([lame(n, nu)[0] for n in (1, 2, 4)])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders > 2.4)
    assert orders[-1] > 2.75
    assert errors[-1] < 3.5e-4


@pytest.mark.slow
def test_lame_3d_fine_mesh_order_three() -> None:
    errors = np.array([lame(n, 0.499)[0] for n in (4, 8)])
    assert np.log2(errors[0] / errors[1]) > 2.9
    assert errors[1] < 4.5e-5


def test_lame_3d_pressure_and_plane_strain() -> None:
    """The solid pressure is the constant 2νpb²/(b²−a²) (ν = 0.499, no locking)."""
    assert lame(4, 0.499)[1] < 3e-3


def test_band_operator_sums_to_pressure_load() -> None:
    """Hat functions in x over bands in z sum to a unit pressure: the band operator's columns
    add up to the load of p = 1."""
    mesh = extrude_mesh(quarter_annulus(2, 4), np.linspace(0.0, L_M, 5))
    solid = LinearElasticSolid3D(mesh, ElasticMaterial(E_PA, 0.3), clamped=[], roller=ROLLERS,
                                 lazy=True)
    G = solid.band_pressure_operator("outer", np.linspace(-B_M, B_M, 7),
                                     np.linspace(0.0, L_M, 3))
    ref = solid.pressure_load_xyz("outer", lambda x, y, z: np.ones_like(x))
    assert G.shape == (solid.ndofs, 14)
    np.testing.assert_allclose(G @ np.ones(14), ref, atol=1e-12 * np.abs(ref).max())
    with pytest.raises(ValueError, match="one band"):
        solid.band_pressure_operator("outer", np.linspace(-B_M, B_M, 7),
                                     np.array([0.0, 0.3 * L_M, L_M]))


def test_bad_mesh_and_roller() -> None:
    with pytest.raises(TypeError, match="MeshTet1"):
        LinearElasticSolid3D(quarter_annulus(1, 2), ElasticMaterial(E_PA, 0.3), [])  # type: ignore[arg-type]
    mesh = extrude_mesh(quarter_annulus(1, 2), np.linspace(0.0, L_M, 2))
    with pytest.raises(ValueError, match="u_z"):
        LinearElasticSolid3D(mesh, ElasticMaterial(E_PA, 0.3), [], roller={"left": 3})
    with pytest.raises(ValueError, match="available boundaries"):
        LinearElasticSolid3D(mesh, ElasticMaterial(E_PA, 0.3), ["nowhere"])


@pytest.mark.parametrize("nu", [0.3, 0.45])
def test_water_core_3d_keeps_its_volume(nu: float) -> None:
    """A water core in the 3D ring (:class:`~airwayfsi.solid.FilledCavitySolid` on the 3D
    solid; the cavity closed by the symmetry planes and the w = 0 end faces): under the
    external pressure p the core's volume is conserved, ``u_r(a) = 0``, so Lamé's solution
    holds with the internal pressure ``p_i = 2(1−ν) b² p / ((1−2ν) a² + b²)`` (plane strain),
    which the multiplier reproduces. Measured relative error of the multiplier on n = 1, 2, 4:
    1.0e-3, 1.1e-4, 9.1e-6 (ν = 0.3), 3.5e-4, 3.8e-5, 3.1e-6 (ν = 0.45)."""
    from airwayfsi.solid import FilledCavitySolid

    mesh = extrude_mesh(quarter_annulus(2, 4), np.linspace(0.0, L_M, 3))
    base = LinearElasticSolid3D(mesh, ElasticMaterial(E_PA, nu), clamped=[], roller=ROLLERS)
    solid = FilledCavitySolid(base, "inner")
    state = solid.solve(solid.pressure_load("outer", lambda x, y: np.full_like(x, P_PA)))
    p_inner = 2.0 * (1.0 - nu) * B_M**2 * P_PA / ((1.0 - 2.0 * nu) * A_M**2 + B_M**2)
    assert state.cavity_pressure_Pa is not None
    assert state.cavity_pressure_Pa == pytest.approx(p_inner, rel=2e-4)
    u = state.displacement
    assert abs(solid.area_change(u)) < 1e-10 * abs(solid.cavity_load[: base.ndofs_u]) @ abs(u)
    free = base.solve(base.pressure_load_xyz("outer", lambda x, y, z: np.full_like(x, P_PA)))
    assert abs(solid.area_change(free.displacement)) > 1e3 * abs(solid.area_change(u))
