r"""Verification of the large-deformation solid :mod:`airwayfsi.solid.hyperelastic`.

Each claim is an assertion; the numbers in the comments were measured with the default Newton
settings (``residual_rtol = 1e-10``, ``increment_rtol = 1e-9``) on structured meshes.

1. **Material laws**: the stress is the derivative of the energy and the tangent that of the
   stress (central differences, all three laws, mixed and displacement-only); SVK is
   ``P = F S`` with ``S = λ tr(E) I + 2 μ E``; the laws are frame indifferent.
2. **Discrete consistency**: the assembled tangent (with the load stiffness of follower
   pressures) is the derivative of the assembled residual.
3. **Turek–Hron CSM1 and CSM2** (SVK, ν = 0.4, ρ = 1000 kg/m³, g = 2 m/s², P2, clamped along
   the cylinder's arc), tip A = (0.6, 0.2) against the published values (Featflow, finest
   level). Relative errors (u_x, u_y):

   ======= ========  ======  =================== =================== ======= =======
   size    elements  dofs    CSM1                CSM2                CSM1    CSM2
   ======= ========  ======  =================== =================== ======= =======
   10 mm      140       710  −7.80e−3, −4.46e−3  −8.05e−3, −4.62e−3  0.24 s  0.14 s
   5 mm       560     2,538  −2.73e−3, −1.55e−3  −2.82e−3, −1.61e−3  0.67 s  0.37 s
   2.5 mm   2,240     9,554  −8.71e−4, −4.96e−4  −9.00e−4, −5.17e−4  2.8 s   1.2 s
   1.25 mm  8,992    37,158  −3.01e−4, −1.72e−4  −3.12e−4, −1.80e−4  25 s    8 s
   ======= ========  ======  =================== =================== ======= =======

   Fitted order in h: 1.57 for both components and both cases (1.58 on the three coarser
   meshes); the clamped corners are singular. With the straight clamped end x = 0.24899 m
   instead of the arc the values converge to about +0.25 % (u_y) and +0.5 % (u_x) off the
   published ones (+2.6e−3, +4.7e−3 for CSM2 at 1.25 mm: the flag is up to 1 mm longer),
   so the arc is the benchmark's geometry. CSM2 is solved in one load step (9 Newton
   iterations), CSM1 in four (9, 4, 5, 5 iterations).
4. **Incompressibility**: neo-Hookean at ν = 0.4999 in the tube below (hoop stretch 1.4 at the
   bore): |∫(J − 1) dX| / V = 4.4e−5, ten times that (4.4e−4) at ν = 0.499 (∝ 1/κ).
5. **Linear limit**: ‖u − u_lin‖ against the load on the tube: slope 2.00 for every law and
   element (and for the pressure field), because the split of the volumetric energy makes the
   linearised discrete equations those of :class:`LinearElasticSolid`.
6. **Follower pressure**: the inflated thick-walled tube against its closed form (3.2e−4 and
   5.7e−5 max relative error of the bore radius on 2×4 and 4×8 cells, neo-Hookean; 2.9e−4 and
   6.4e−5 Mooney–Rivlin; 3.7e−5 on 16×32, the compressibility of ν = 0.4999, 4.0e−6 at
   ν = 0.49999); the dead pressure of the same value inflates 8.9 % less, as its own closed
   form says. The vertex pressure matches the closed-form mean stress (1.7 %, 0.5 %).
7. **Robustness**: failures raise named errors with the load fraction, step and residual;
   inverted elements are found and located; bad input names the field.
8. **Newton**: the last iterations converge quadratically (``r_{k+1} <= 10 r_k²``), also with
   follower loads (the load stiffness is in the tangent).

Mutations tried (each made the named tests fail): dropping the load stiffness
(``test_tangent_is_the_derivative_of_the_residual``, ``test_newton_converges_quadratically``),
dropping the geometric part of the material tangent (the same two and
``test_material_tangent_is_the_derivative_of_the_stress``), applying the follower pressure on
the reference surface (``test_tube_under_follower_pressure_matches_closed_form``), dropping the
``μ/3 (J − 1)²`` term (``test_linear_limit_is_second_order_in_the_load``), and flipping the sign
of the pressure coupling (the linear-limit, tube and incompressibility tests).
"""

from __future__ import annotations

import math
import time
from functools import cache

import numpy as np
import pytest
import skfem
from scipy.optimize import brentq

from airwayfsi.errors import InputError, InvertedElementError, LoadStepError, SolidSolveError
from airwayfsi.geometry.turek_hron import POINT_A_M, mesh_turek_hron_flag
from airwayfsi.solid import (
    HyperelasticLoads,
    HyperelasticMaterial,
    HyperelasticResult,
    HyperelasticSolid,
    LinearElasticSolid,
    NewtonSettings,
    PressureLoad,
    SolidState,
)
from airwayfsi.solid.hyperelastic import (
    cauchy_stress,
    first_piola_stress,
    material_tangent,
    strain_energy,
)

MODELS = ("neo-hookean", "mooney-rivlin", "svk")

# ------------------------------------------------------------------ meshes and closed forms

A_M, B_M = 0.01, 0.02  # inner and outer radius of the tube (m)
E_TUBE_PA = 30e3  # Young's modulus of the tube (Pa)
SYMMETRY = {"bottom": 1, "left": 0}  # u_y = 0 on y = 0, u_x = 0 on x = 0


def quarter_annulus(nr: int, ntheta: int, a: float = A_M, b: float = B_M) -> skfem.MeshTri2:
    """Structured curved mesh of a <= r <= b, 0 <= θ <= π/2 (every P2 node exactly on its
    circle); boundaries ``inner``, ``outer``, ``bottom`` (y = 0), ``left`` (x = 0)."""
    param = skfem.MeshTri1.init_tensor(
        np.linspace(a, b, nr + 1), np.linspace(0.0, 0.5 * np.pi, ntheta + 1)
    ).with_boundaries({
        "inner": lambda x: np.isclose(x[0], a),
        "outer": lambda x: np.isclose(x[0], b),
        "bottom": lambda x: np.isclose(x[1], 0.0),
        "left": lambda x: np.isclose(x[1], 0.5 * np.pi),
    })
    quad = skfem.MeshTri2.from_mesh(param)
    r, theta = quad.doflocs
    return skfem.MeshTri2(doflocs=np.vstack((r * np.cos(theta), r * np.sin(theta))), t=quad.t,
                          _boundaries=param.boundaries)


def unit_block(n: int) -> skfem.MeshTri2:
    """The unit square (m) in n × n cells, boundaries ``left``, ``right``, ``bottom``, ``top``."""
    mesh = skfem.MeshTri.init_tensor(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    return skfem.MeshTri2.from_mesh(mesh).with_boundaries({
        "left": lambda x: x[0] < 1e-9, "right": lambda x: x[0] > 1 - 1e-9,
        "bottom": lambda x: x[1] < 1e-9, "top": lambda x: x[1] > 1 - 1e-9})


def tube_pressure(a: float, mu: float) -> float:
    r"""Internal pressure (Pa) that inflates the incompressible neo-Hookean tube to bore ``a``.

    Plane strain, the tube :math:`A \le R \le B` maps radially to :math:`a \le r \le b`.
    Incompressibility :math:`r\,dr = R\,dR` gives :math:`r^2 = R^2 + c`, :math:`c = a^2 - A^2`,
    :math:`b^2 = B^2 + c`, and the stretches :math:`\lambda_\theta = r/R`,
    :math:`\lambda_r = dr/dR = R/r`, :math:`\lambda_z = 1`. The Cauchy stress is
    :math:`\sigma = -\pi I + \mu B`, so :math:`\sigma_{\theta\theta} - \sigma_{rr} =
    \mu(\lambda_\theta^2 - \lambda_r^2)`. Radial equilibrium
    :math:`d\sigma_{rr}/dr = (\sigma_{\theta\theta} - \sigma_{rr})/r`, integrated from
    :math:`\sigma_{rr}(a) = -p` to :math:`\sigma_{rr}(b) = 0`:

    .. math::

        p = \mu\int_a^b \Bigl(\frac{r^2}{R^2} - \frac{R^2}{r^2}\Bigr)\frac{dr}{r}
          = \mu\int_a^b \frac{r\,dr}{r^2 - c} - \mu\int_a^b \frac{r^2 - c}{r^3}\,dr
          = \mu\Bigl[\ln\frac{B}{A} - \ln\frac{b}{a}
            + \frac{c}{2}\Bigl(\frac{1}{a^2} - \frac{1}{b^2}\Bigr)\Bigr].

    For small :math:`\delta = a - A` this is :math:`p = 2\mu\,(\delta/A)(1 - A^2/B^2)`, Lamé's
    solution at ν = 1/2. In plane strain with :math:`J = \lambda_z = 1`, :math:`I_2 = I_1`,
    so Mooney–Rivlin with :math:`C_{10} + C_{01} = \mu/2` has the same solution.
    """
    c = a * a - A_M * A_M
    b = math.sqrt(B_M * B_M + c)
    return mu * (math.log(B_M / A_M) - math.log(b / a) + 0.5 * c * (1 / a**2 - 1 / b**2))


def tube_solid(nr: int, ntheta: int, model: str = "neo-hookean", nu: float = 0.4999
               ) -> HyperelasticSolid:
    material = HyperelasticMaterial(model, E_TUBE_PA, nu)  # type: ignore[arg-type]
    return HyperelasticSolid(quarter_annulus(nr, ntheta), material, [], roller=SYMMETRY)


def bore_radii(solid: HyperelasticSolid, state: SolidState) -> np.ndarray:
    """Deformed radius (m) of every displacement node of the inner boundary."""
    pts, dx, dy = solid.boundary_nodes("inner")
    u = state.displacement
    return np.hypot(pts[0] + u[dx], pts[1] + u[dy])


@cache
def inflated_tube(nr: int, ntheta: int, model: str = "neo-hookean", nu: float = 0.4999,
                  follower: bool = True, stretch: float = 1.4
                  ) -> tuple[HyperelasticSolid, HyperelasticResult]:
    """The tube under the pressure of bore stretch ``a/A`` (closed form), 4 load steps."""
    solid = tube_solid(nr, ntheta, model, nu)
    p = tube_pressure(stretch * A_M, solid.material.shear_modulus_Pa)
    return solid, solid.solve_pressure("inner", p, follower=follower, n_steps=4)


# ------------------------------------------------------------------ 1. material laws

RNG = np.random.default_rng(7)
F_SAMPLES = np.eye(2)[:, :, None] + 0.3 * RNG.standard_normal((2, 2, 6))  # det F > 0 (checked)
P_SAMPLES = 0.2 * RNG.standard_normal(6)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("mixed", [False, True])
def test_stress_is_the_derivative_of_the_energy(model: str, mixed: bool) -> None:
    material = HyperelasticMaterial(model, 1.0, 0.3)  # type: ignore[arg-type]
    p = P_SAMPLES if mixed else None
    P = first_piola_stress(material, F_SAMPLES, p)
    h = 1e-6
    fd = np.zeros_like(P)
    for k in range(2):
        for m in range(2):
            dF = np.zeros((2, 2, 1))
            dF[k, m] = h
            fd[k, m] = (strain_energy(material, F_SAMPLES + dF, p)
                        - strain_energy(material, F_SAMPLES - dF, p)) / (2 * h)
    assert np.abs(P - fd).max() < 1e-8 * np.abs(P).max()  # measured 5e-11 to 1.3e-10


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("mixed", [False, True])
def test_material_tangent_is_the_derivative_of_the_stress(model: str, mixed: bool) -> None:
    material = HyperelasticMaterial(model, 1.0, 0.3)  # type: ignore[arg-type]
    p = P_SAMPLES if mixed else None
    A = material_tangent(material, F_SAMPLES, p)
    h = 1e-6
    fd = np.zeros_like(A)
    for k in range(2):
        for m in range(2):
            dF = np.zeros((2, 2, 1))
            dF[k, m] = h
            fd[:, :, k, m] = (first_piola_stress(material, F_SAMPLES + dF, p)
                              - first_piola_stress(material, F_SAMPLES - dF, p)) / (2 * h)
    assert np.abs(A - fd).max() < 1e-8 * np.abs(A).max()  # measured 4e-11 to 9e-11


def test_svk_is_f_times_the_linear_second_piola_stress() -> None:
    material = HyperelasticMaterial("svk", 5.6e6, 0.4)
    lam, mu = material.lame_lambda_Pa, material.shear_modulus_Pa
    F = F_SAMPLES
    E = 0.5 * (np.einsum("ki...,kj...->ij...", F, F) - np.eye(2)[:, :, None])
    S = lam * (E[0, 0] + E[1, 1]) * np.eye(2)[:, :, None] + 2 * mu * E
    np.testing.assert_allclose(first_piola_stress(material, F),
                               np.einsum("ik...,kj...->ij...", F, S), rtol=1e-12, atol=1e-6)


@pytest.mark.parametrize("model", MODELS)
def test_laws_are_frame_indifferent(model: str) -> None:
    """W(QF) = W(F) and σ(QF) = Q σ(F) Qᵀ for a rotation Q."""
    material = HyperelasticMaterial(model, 1.0, 0.45)  # type: ignore[arg-type]
    c, s = math.cos(0.7), math.sin(0.7)
    Q = np.array([[c, -s], [s, c]])
    QF = np.einsum("ik,kj...->ij...", Q, F_SAMPLES)
    np.testing.assert_allclose(strain_energy(material, QF), strain_energy(material, F_SAMPLES),
                               rtol=1e-12, atol=1e-14)
    sigma = cauchy_stress(material, F_SAMPLES)
    np.testing.assert_allclose(cauchy_stress(material, QF),
                               np.einsum("ik,kl...,jl->ij...", Q, sigma, Q), atol=1e-12)


def test_neo_hookean_shear_and_bulk_moduli_at_small_strain() -> None:
    """σ ≈ 2μ ε + λ tr(ε) I (plane strain) at a strain of 1e-7, to round-off."""
    material = HyperelasticMaterial("neo-hookean", 3e3, 0.49)
    lam, mu = material.lame_lambda_Pa, material.shear_modulus_Pa
    grad_u = 1e-7 * RNG.standard_normal((2, 2, 4))
    eps = 0.5 * (grad_u + np.swapaxes(grad_u, 0, 1))
    linear = 2 * mu * eps + lam * (eps[0, 0] + eps[1, 1]) * np.eye(2)[:, :, None]
    sigma = cauchy_stress(material, np.eye(2)[:, :, None] + grad_u)
    # second-order terms are 1e-7 relative; round-off (the point of the H-based stress) 1e-9
    assert np.abs(sigma - linear).max() < 1e-6 * np.abs(linear).max()


# ------------------------------------------------------------------ 2. discrete consistency


@pytest.mark.parametrize(("model", "element"), [("neo-hookean", "taylor-hood"),
                                                ("mooney-rivlin", "taylor-hood"),
                                                ("svk", "p2"), ("svk", "taylor-hood")])
def test_tangent_is_the_derivative_of_the_residual(model: str, element: str) -> None:
    """Central differences of the assembled residual along a random direction, at a random
    state, under follower pressures (one a function of position), a dead pressure and gravity
    (the load stiffness is part of the tangent)."""
    material = HyperelasticMaterial(model, 1.0, 0.3)  # type: ignore[arg-type]
    solid = HyperelasticSolid(unit_block(3), material, ["left"], element=element)  # type: ignore[arg-type]
    rng = np.random.default_rng(1)
    x = 0.02 * rng.standard_normal(solid.ndofs)
    x[solid.dirichlet_dofs] = 0.0
    loads = HyperelasticLoads(
        pressures=(PressureLoad("top", lambda x, y: 0.1 + 0.2 * x),
                   PressureLoad("right", 0.3), PressureLoad("bottom", 0.2, follower=False)),
        body_force_N_m3=(0.0, -0.5))

    def state(x: np.ndarray) -> SolidState:
        return SolidState(x[: solid.ndofs_u], x[solid.ndofs_u:] if element != "p2" else None)

    K = solid.tangent(state(x), loads, load_fraction=0.7)
    dx = rng.standard_normal(solid.ndofs)
    dx[solid.dirichlet_dofs] = 0.0
    h = 1e-6
    fd = (solid.residual(state(x + h * dx), loads, 0.7)
          - solid.residual(state(x - h * dx), loads, 0.7)) / (2 * h)
    free = np.setdiff1d(np.arange(solid.ndofs), solid.dirichlet_dofs)
    err = np.abs(fd[free] - (K @ dx)[free]).max() / np.abs(fd[free]).max()
    assert err < 1e-7, err  # measured 3e-10 to 6e-9


# ------------------------------------------------------------------ 3. Turek–Hron CSM

#: Featflow reference values of the tip displacement (m), finest level.
CSM_REFERENCE = {"CSM1": (-7.18767e-3, -66.1023e-3), "CSM2": (-0.469000e-3, -16.9739e-3)}
CSM_SHEAR_MODULUS_PA = {"CSM1": 0.5e6, "CSM2": 2.0e6}
CSM_STEPS = {"CSM1": 4, "CSM2": 1}
RHO_KG_M3, GRAVITY_M_S2 = 1000.0, 2.0


@cache
def csm(case: str, size_m: float, curved_clamp: bool = True
        ) -> tuple[np.ndarray, int, HyperelasticResult, float]:
    """Tip displacement (u_x, u_y) in m, element count, result and run time (s)."""
    t0 = time.perf_counter()
    material = HyperelasticMaterial.from_shear_modulus("svk", CSM_SHEAR_MODULUS_PA[case], 0.4)
    mesh = mesh_turek_hron_flag(size_m, curved_clamp=curved_clamp)
    solid = HyperelasticSolid(mesh, material, ["clamped"], element="p2")
    result = solid.solve(body_force_N_m3=(0.0, -RHO_KG_M3 * GRAVITY_M_S2),
                         n_steps=CSM_STEPS[case])
    nodes = solid.basis_u.doflocs
    at_a = np.flatnonzero(np.isclose(nodes[0], POINT_A_M[0]) & np.isclose(nodes[1], POINT_A_M[1]))
    assert at_a.size == 2  # u_x and u_y of the vertex at A
    return result.displacement[at_a], mesh.t.shape[1], result, time.perf_counter() - t0


def csm_error(case: str, size_m: float, curved_clamp: bool = True) -> np.ndarray:
    tip = csm(case, size_m, curved_clamp)[0]
    return tip / np.array(CSM_REFERENCE[case]) - 1.0


@pytest.mark.parametrize("case", ["CSM1", "CSM2"])
def test_turek_hron_tip_within_one_percent(case: str) -> None:
    """Moderate mesh (5 mm, 560 elements; 0.25 s for CSM2, 0.7 s for CSM1)."""
    err = csm_error(case, 5e-3)
    # measured CSM1 (−2.73e−3, −1.55e−3), CSM2 (−2.82e−3, −1.61e−3)
    assert np.all(np.abs(err) < 4e-3), err
    result = csm(case, 5e-3)[2]
    assert len(result.iterations) == CSM_STEPS[case]  # one entry per load step
    assert result.load_fractions[-1] == 1.0


def test_turek_hron_geometric_nonlinearity_matters() -> None:
    """CSM1 is far from linear: the first Newton iterate (the linear solution) is off."""
    material = HyperelasticMaterial.from_shear_modulus("svk", 0.5e6, 0.4)
    mesh = mesh_turek_hron_flag(5e-3, curved_clamp=True)
    linear = LinearElasticSolid(mesh, material.elastic, ["clamped"], element="p2")
    f = np.zeros(linear.ndofs)
    hyper = HyperelasticSolid(mesh, material, ["clamped"], element="p2")
    f[: linear.ndofs_u] = hyper.residual(SolidState(np.zeros(hyper.ndofs_u), None),
                                         HyperelasticLoads(body_force_N_m3=(0.0, -2000.0)))
    u_lin = linear.solve(-f).displacement
    nodes = linear.basis_u.doflocs
    k = np.flatnonzero(np.isclose(nodes[0], 0.6) & np.isclose(nodes[1], 0.2))
    tip_nonlinear = csm("CSM1", 5e-3)[0]
    # measured: linear u_y(A) = −67.9 mm, nonlinear −66.0 mm; linear u_x(A) = 7e-15 m
    assert abs(u_lin[k[1]] / tip_nonlinear[1] - 1.0) > 0.02
    assert abs(u_lin[k[0]]) < 1e-3 * abs(tip_nonlinear[0])


def test_turek_hron_csm2_converges_under_refinement() -> None:
    """10, 5 and 2.5 mm (140, 560, 2240 elements; 1.2 s): error falls, order about 1.5."""
    sizes = (1e-2, 5e-3, 2.5e-3)
    errs = np.array([np.abs(csm_error("CSM2", h)) for h in sizes])  # (3, 2)
    assert np.all(np.diff(errs, axis=0) < 0.0), errs
    for component in range(2):
        order = np.polyfit(np.log(sizes), np.log(errs[:, component]), 1)[0]
        assert 1.3 < order < 1.8, order  # measured 1.58 (u_x and u_y)
    assert np.all(errs[-1] < 1.2e-3), errs  # measured 9.0e-4, 5.2e-4


@pytest.mark.slow
def test_turek_hron_mesh_study() -> None:
    """Four meshes down to 1.25 mm (8,992 elements, 37,158 dofs; CSM1 25 s there), CSM1 and
    CSM2; and the straight clamped end, which converges to slightly different values."""
    sizes = (1e-2, 5e-3, 2.5e-3, 1.25e-3)
    for case in ("CSM1", "CSM2"):
        errs = np.array([np.abs(csm_error(case, h)) for h in sizes])
        assert np.all(np.diff(errs, axis=0) < 0.0), (case, errs)
        for component in range(2):
            order = np.polyfit(np.log(sizes), np.log(errs[:, component]), 1)[0]
            assert 1.4 < order < 1.7, (case, order)  # measured 1.57
        assert np.all(errs[-1] < 4e-4), (case, errs)  # measured 3.0e-4 (u_x), 1.7e-4 (u_y)
        straight = csm_error(case, 2.5e-3, curved_clamp=False)
        assert np.all(straight > 1e-3), (case, straight)  # measured +3.6e-3, +2.0e-3
        assert np.all(np.abs(straight) < 1e-2), (case, straight)


# ------------------------------------------------------------------ 4. incompressibility


def test_nearly_incompressible_tube_keeps_its_volume() -> None:
    solid, result = inflated_tube(4, 8)
    change = abs(solid.volume_change(result)) / solid.reference_area
    assert change < 1e-4, change  # measured 4.4e-5 (hoop stretch 1.4 at the bore)
    assert result.min_det_F > 0.99  # pointwise the P1 pressure enforces J = 1 weakly: 0.9983
    looser, looser_result = inflated_tube(4, 8, nu=0.499)
    looser_change = abs(looser.volume_change(looser_result)) / looser.reference_area
    # ∫(J − 1) = −∫ p/λ exactly (constant test function), so ∝ 1/λ: measured 4.4e-4
    assert 8.0 < looser_change / change < 12.0, (change, looser_change)


def test_p2_refused_for_nearly_incompressible_material() -> None:
    material = HyperelasticMaterial("neo-hookean", 1e3, 0.495)
    with pytest.raises(InputError, match="element='p2' needs poisson_ratio < 0.49"):
        HyperelasticSolid(quarter_annulus(2, 4), material, [], element="p2", roller=SYMMETRY)


# ------------------------------------------------------------------ 5. linear limit


@pytest.mark.parametrize(("model", "element", "nu"), [
    ("neo-hookean", "taylor-hood", 0.45), ("neo-hookean", "taylor-hood", 0.4999),
    ("mooney-rivlin", "taylor-hood", 0.3), ("svk", "taylor-hood", 0.3), ("svk", "p2", 0.3),
    ("neo-hookean", "p2", 0.3)])
def test_linear_limit_is_second_order_in_the_load(model: str, element: str, nu: float) -> None:
    """‖u(q) − q u_lin(1)‖ ∝ q² for internal pressures q = 1e-4 … 1e-2 μ on the same mesh and
    element as :class:`LinearElasticSolid` (and the same for the pressure field)."""
    material = HyperelasticMaterial(model, E_TUBE_PA, nu)  # type: ignore[arg-type]
    mesh = quarter_annulus(4, 8)
    solid = HyperelasticSolid(mesh, material, [], element=element, roller=SYMMETRY)  # type: ignore[arg-type]
    linear = LinearElasticSolid(mesh, material.elastic, [], element=element, roller=SYMMETRY)  # type: ignore[arg-type]
    unit = linear.solve(linear.pressure_load("inner", lambda x, y: np.ones_like(x)))
    loads = np.array([1e-4, 1e-3, 1e-2]) * material.shear_modulus_Pa
    du, dp = [], []
    for q in loads:
        r = solid.solve_pressure("inner", float(q))
        du.append(np.linalg.norm(r.displacement - q * unit.displacement))
        if element == "taylor-hood":
            assert r.pressure is not None and unit.pressure is not None
            dp.append(np.linalg.norm(r.pressure - q * unit.pressure))
    slope = np.polyfit(np.log(loads), np.log(du), 1)[0]
    assert 1.9 < slope < 2.1, (du, slope)  # measured 2.001-2.003
    # relative to the response itself the difference is about q/μ: 1.1e-4 at q = 1e-4 μ
    assert du[0] < 3e-4 * np.linalg.norm(loads[0] * unit.displacement)
    if dp:
        slope_p = np.polyfit(np.log(loads), np.log(dp), 1)[0]
        assert 1.9 < slope_p < 2.1, (dp, slope_p)


# ------------------------------------------------------------------ 6. follower pressure


@pytest.mark.parametrize("model", ["neo-hookean", "mooney-rivlin"])
def test_tube_under_follower_pressure_matches_closed_form(model: str) -> None:
    """Bore stretch a/A = 1.4 (hoop strain 40 %) at ν = 0.4999 on 2×4 and 4×8 cells."""
    errors = []
    for nr, nt in ((2, 4), (4, 8)):
        solid, result = inflated_tube(nr, nt, model)
        errors.append(np.abs(bore_radii(solid, result) / (1.4 * A_M) - 1.0).max())
    # measured neo-Hookean 3.2e-4, 5.7e-5; Mooney–Rivlin 2.9e-4, 6.4e-5
    assert errors[1] < errors[0] < 1e-3, errors
    assert errors[1] < 1e-4, errors


def test_dead_pressure_gives_a_different_and_predicted_answer() -> None:
    r"""The same pressure as a dead load (per reference area) inflates less: the traction on
    the deformed bore is then p A/a, so a solves p A / a = p_follower(a) (closed form)."""
    solid, result = inflated_tube(4, 8, follower=False)
    mu = solid.material.shear_modulus_Pa
    p = tube_pressure(1.4 * A_M, mu)
    a_dead = brentq(lambda a: p * A_M / a - tube_pressure(a, mu), 1.0001 * A_M, 1.4 * A_M)
    radii = bore_radii(solid, result)
    assert np.abs(radii / (1.4 * A_M) - 1.0).min() > 0.05  # measured 8.9 % smaller
    assert np.abs(radii / a_dead - 1.0).max() < 2e-4  # measured 5e-5


@pytest.mark.slow
def test_tube_mesh_study() -> None:
    """Down to 16×32 cells: the error stops at the compressibility of ν = 0.4999 (3.7e-5)
    and falls tenfold at ν = 0.49999 (4.0e-6); pointwise det F tends to 1."""
    errs, min_det = [], []
    for n in (2, 4, 8, 16):
        solid, result = inflated_tube(n, 2 * n)
        errs.append(np.abs(bore_radii(solid, result) / (1.4 * A_M) - 1.0).max())
        min_det.append(result.min_det_F)
    assert np.all(np.diff(errs) < 0.0), errs  # measured 3.2e-4, 5.7e-5, 3.9e-5, 3.7e-5
    assert np.all(np.diff(min_det) > 0.0) and min_det[-1] > 0.9998, min_det  # 0.9941-0.9999
    stiffer = np.abs(bore_radii(*inflated_tube(16, 32, nu=0.49999)) / (1.4 * A_M) - 1.0).max()
    assert stiffer < 0.3 * errs[-1], (stiffer, errs)


# ------------------------------------------------------------------ 7. robustness


def test_overloaded_block_fails_with_a_named_load_step_error() -> None:
    """SVK under a dead compression beyond its limit load (it softens in compression)."""
    solid = HyperelasticSolid(unit_block(4), HyperelasticMaterial("svk", 1.0, 0.3), [],
                              element="p2", roller={"bottom": 1, "left": 0})
    with pytest.raises(LoadStepError) as info:
        solid.solve_pressure("top", 1.0, follower=False, n_steps=2,
                             newton=NewtonSettings(max_halvings=3))
    message = str(info.value)
    for needle in ("load step", "load fraction", "Δ =", "halvings", "iterations",
                   "relative residual"):
        assert needle in message, message
    err = info.value
    assert 0.0 < err.load_fraction < 1.0 and err.step_size == pytest.approx(0.0625)
    assert err.iterations >= 1 and err.residual > 1e-10 and err.step >= 1
    assert isinstance(err, SolidSolveError)


def test_inverting_step_raises_inverted_element_error() -> None:
    """Without line search, the first (linear) step of a crushing load inverts elements."""
    solid = HyperelasticSolid(unit_block(4), HyperelasticMaterial("svk", 1.0, 0.3), [],
                              element="p2", roller={"bottom": 1, "left": 0})
    with pytest.raises(InvertedElementError, match="centroid") as info:
        solid.solve_pressure("top", 3.0, follower=False,
                             newton=NewtonSettings(line_search="none", max_halvings=0))
    err = info.value
    assert err.det_F <= 0.0 and err.load_fraction == 1.0
    assert 0.0 < err.centroid_m[0] < 1.0 and 0.0 < err.centroid_m[1] < 1.0
    centroid = solid.mesh.p[:, solid.mesh.t[:, err.element]].mean(axis=1)
    np.testing.assert_allclose(err.centroid_m, centroid)


def test_check_inversion_names_the_element() -> None:
    solid = HyperelasticSolid(unit_block(2), HyperelasticMaterial("neo-hookean", 1.0, 0.3),
                              ["left"])
    u = np.zeros(solid.ndofs_u)
    ydofs = np.concatenate([solid.basis_u.nodal_dofs[1], solid.basis_u.facet_dofs[1]])
    y = solid.basis_u.doflocs[1, ydofs]
    u[ydofs] = np.where(y > 0.5, -2.5 * (y - 0.5), 0.0)  # folds the upper half over itself
    with pytest.raises(InvertedElementError) as info:
        solid.check_inversion(SolidState(u, None))
    assert info.value.centroid_m[1] > 0.5 and info.value.det_F < 0.0
    assert solid.check_inversion(SolidState(np.zeros(solid.ndofs_u), None)) == 1.0


def test_neo_hookean_never_inverts_under_huge_follower_pressure() -> None:
    """The J^{-2/3} barrier keeps det F > 0: 50 E of follower pressure still converges."""
    solid = HyperelasticSolid(unit_block(4), HyperelasticMaterial("neo-hookean", 1.0, 0.3),
                              [], roller={"bottom": 1, "left": 0})
    result = solid.solve_pressure("top", 50.0, n_steps=2)
    assert 0.0 < result.min_det_F < 0.1  # measured 0.036
    assert solid.check_inversion(result) == pytest.approx(result.min_det_F)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"model": "ogden"}, "model"),
    ({"youngs_modulus_Pa": 0.0}, "youngs_modulus_Pa"),
    ({"youngs_modulus_Pa": float("nan")}, "youngs_modulus_Pa"),
    ({"poisson_ratio": 0.5}, "poisson_ratio"),
    ({"poisson_ratio": -1.0}, "poisson_ratio"),
    ({"mooney_rivlin_fraction": 1.5}, "mooney_rivlin_fraction"),
])
def test_bad_material_names_the_field(kwargs: dict[str, object], field: str) -> None:
    args: dict[str, object] = {"model": "neo-hookean", "youngs_modulus_Pa": 1e3,
                               "poisson_ratio": 0.45, **kwargs}
    with pytest.raises(InputError, match=field):
        HyperelasticMaterial(**args)  # type: ignore[arg-type]


def test_bad_solver_input_names_the_field() -> None:
    material = HyperelasticMaterial("neo-hookean", 1e3, 0.45)
    mesh = unit_block(2)
    with pytest.raises(InputError, match="element"):
        HyperelasticSolid(mesh, material, ["left"], element="p1")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="unknown boundary 'wall'"):
        HyperelasticSolid(mesh, material, ["wall"])
    with pytest.raises(InputError, match="poisson_ratio must be != 0"):
        HyperelasticSolid(mesh, HyperelasticMaterial("svk", 1e3, 0.0), ["left"])
    with pytest.raises(InputError, match="residual_rtol"):
        NewtonSettings(residual_rtol=1e-6)
    with pytest.raises(InputError, match="line_search"):
        NewtonSettings(line_search="armijo")  # type: ignore[arg-type]
    solid = HyperelasticSolid(mesh, material, ["left"])
    with pytest.raises(InputError, match="n_steps"):
        solid.solve(n_steps=0)
    with pytest.raises(InputError, match="nodal load"):
        solid.solve(np.ones(3))
    with pytest.raises(InputError, match="nodal pressure on 'top'"):
        solid.solve_pressure("top", np.ones(2))


# ------------------------------------------------------------------ 8. Newton


def quadratic_pairs(result: HyperelasticResult) -> list[list[tuple[float, float]]]:
    """Per step, the pairs (r_k, r_{k+1}) of the final, monotonically decreasing run of its
    residuals with r_k <= 0.5 and r_{k+1} above round-off (at least the step's residual floor,
    four times the residual of a randomly rounded state, and 1e-13)."""
    out = []
    for history, floor in zip(result.residuals, result.residual_floors, strict=True):
        start = len(history) - 1
        while start > 0 and history[start - 1] > history[start]:
            start -= 1
        tail = history[start:]
        out.append([(r0, r1) for r0, r1 in zip(tail[:-1], tail[1:], strict=False)
                    if r0 <= 0.5 and r1 >= max(floor, 1e-13)])
    return out


@pytest.mark.parametrize("which", ["tube", "CSM2", "CSM1"])
def test_newton_converges_quadratically(which: str) -> None:
    """r_{k+1} <= 10 r_k² at the end of every load step (once r_k <= 0.5). Measured
    r_{k+1}/r_k²: follower tube 7e-4 to 2e-3 (e.g. r = 0.26, 1.5e-4, 3.4e-11), CSM2 0.23,
    CSM1 6e-4 to 3.1."""
    result = inflated_tube(4, 8)[1] if which == "tube" else csm(which, 5e-3)[2]
    per_step = quadratic_pairs(result)
    assert all(per_step), result.residuals  # every step ends in a measurable quadratic phase
    for r0, r1 in (pair for pairs in per_step for pair in pairs):
        assert r1 <= 10.0 * r0**2, (r0, r1, result.residuals)
    for increments in result.increments:
        assert increments[-1] <= 1e-9
    assert len(result.iterations) == len(result.residuals) == len(result.load_fractions)
    assert max(result.iterations) <= 12  # measured tube (4, 3, 3, 3), CSM1 (9, 4, 5, 5)


def test_warm_start_follows_the_load_from_the_previous_state() -> None:
    solid = tube_solid(4, 8, nu=0.45)
    first = solid.solve_pressure("inner", 3000.0, n_steps=2)
    warm = solid.solve_pressure("inner", 4000.0, initial=first)
    cold = solid.solve_pressure("inner", 4000.0)
    scale = np.abs(cold.displacement).max()
    assert np.abs(warm.displacement - cold.displacement).max() < 1e-8 * scale
    assert warm.iterations[0] < cold.iterations[0]  # measured 4 against 5
    assert warm.loads.pressures[0].pressure == 4000.0


# ------------------------------------------------------------------ loads


def test_pressure_forms_agree() -> None:
    """Nodal values, stations and a function give the same follower load; the dead
    reference-configuration operators are those of the linear solid."""
    solid = tube_solid(4, 8, nu=0.45)
    linear = LinearElasticSolid(solid.mesh, solid.material.elastic, [], roller=SYMMETRY)

    def p(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return 100.0 + 5e3 * x  # a P2 function on the isoparametric mesh

    state = solid.solve_pressure("inner", p, n_steps=1)
    by_function = HyperelasticLoads(pressures=(PressureLoad("inner", p),))
    pts, dofs_x, _ = solid.boundary_nodes("inner")
    order = np.arange(dofs_x.size)[::-1]  # any node order, named by node_dofs
    by_nodes = HyperelasticLoads(pressures=(
        PressureLoad("inner", p(pts[0], pts[1])[order], node_dofs=dofs_x[order]),))
    stations = np.linspace(-1e-3, 0.011, 6)
    by_stations = HyperelasticLoads(pressures=(
        PressureLoad.at_stations("inner", stations, p(stations, stations)),))
    ref = solid.residual(state, by_function)
    scale = np.abs(solid.residual(state, HyperelasticLoads())).max()
    for loads in (by_nodes, by_stations):
        assert np.abs(solid.residual(state, loads) - ref).max() < 1e-12 * scale

    f = solid.pressure_load("inner", p)
    np.testing.assert_allclose(f, linear.pressure_load("inner", p), rtol=0, atol=1e-15)
    G = solid.boundary_pressure_operator("inner", stations)
    G_lin = linear.boundary_pressure_operator("inner", stations)
    assert abs(G - G_lin).max() < 1e-14 * abs(G_lin).max()
    S = solid.boundary_shear_operator("inner", stations)
    assert abs(S - linear.boundary_shear_operator("inner", stations)).max() < 1e-14 * abs(S).max()
    # a dead nodal load vector is the same as the dead pressure
    dead = solid.solve(f)
    dead_pressure = solid.solve_pressure("inner", p, follower=False)
    np.testing.assert_allclose(dead.displacement, dead_pressure.displacement, rtol=0,
                               atol=1e-10 * np.abs(dead.displacement).max())


def tube_mean_pressure(R: np.ndarray, mu: float, stretch: float = 1.4) -> np.ndarray:
    """Closed-form 3D mean pressure −tr σ/3 (Pa) at reference radius R in the inflated tube:
    σ_rr(r) = −(the pressure inflating the tube r..b, :func:`tube_pressure`'s integral),
    σ_θθ = σ_rr + μ(λ_θ² − λ_r²), σ_zz = σ_rr + μ(1 − λ_r²)."""
    c = (stretch * A_M) ** 2 - A_M**2
    b = math.sqrt(B_M**2 + c)
    r = np.sqrt(R**2 + c)
    lt2, lr2 = (r / R) ** 2, (R / r) ** 2
    srr = -mu * (np.log(B_M / R) - np.log(b / r) + 0.5 * c * (1 / r**2 - 1 / b**2))
    return -(3 * srr + mu * (lt2 - lr2) + mu * (1 - lr2)) / 3


def test_state_and_fields_for_the_walls() -> None:
    """Shapes of the state and vertex fields; the vertex pressure p = −λ(J − 1) is (λ/κ) times
    the closed-form mean pressure (1.7 % max error on 4×8 cells, 0.5 % on 8×16)."""
    errors = []
    for n in (4, 8):
        solid, result = inflated_tube(n, 2 * n)
        assert isinstance(result, SolidState) and result.pressure is not None
        assert result.displacement.shape == (solid.ndofs_u,)
        assert result.pressure.shape == (solid.ndofs - solid.ndofs_u,)
        disp, pressure = solid.vertex_fields(result)
        nverts = solid.mesh.t.max() + 1
        assert disp.shape == (2, nverts) and pressure.shape == (nverts,)
        material = solid.material
        exact = (material.lame_lambda_Pa / material.bulk_modulus_Pa) * tube_mean_pressure(
            np.hypot(*solid.mesh.p[:, :nverts]), material.shear_modulus_Pa)
        errors.append(np.abs(pressure - exact).max() / np.abs(exact).max())
    assert errors[1] < errors[0] < 0.03, errors
    assert solid.element == "taylor-hood"
    p2 = HyperelasticSolid(solid.mesh, HyperelasticMaterial("svk", 1e3, 0.3), [],
                           element="p2", roller=SYMMETRY)
    r = p2.solve_pressure("inner", 10.0)
    assert r.pressure is None and p2.vertex_fields(r)[1].shape == (nverts,)
