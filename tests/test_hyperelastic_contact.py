"""Frictionless contact of the large-deformation (neo-Hookean) solid with a rigid wall
(``solid/hyperelastic_contact.py``) and of the hyperelastic wall with the opposite wall in the
coupled solve (``coupling/hyperelastic_wall.py``, ``coupling/contact.py``).

* Hertz (plane strain) as ``tests/test_contact.py`` for the linear solid: the in-vitro cylinder
  (R = 12.5 mm, E = 100 kPa, ν = 0.3, lower half clamped, displacement-only P2) pressed by
  δ = 40 µm onto a rigid plane, a/R = 0.038. The neo-Hookean contact differs from Hertz by its
  large-deformation part, which does not vanish under refinement: on the meshes 0.2, 0.1 and
  0.05 mm the half-width is −1.57, +0.56, +0.35 % off Hertz (linear solid: −1.99, +0.23,
  −0.01 %) and the peak pressure −2.62, −1.50, −0.59 % (linear: −2.10, −1.04, −0.17 %); the
  neo-Hookean minus the linear solid on the same mesh is +0.3 to +0.4 % (half-width) and −0.4
  to −0.5 % (peak), the contact strain a/R being 3.8 %. That difference goes to zero with the
  load like a/R (∝ P^½).
* The closed palate with the neo-Hookean velum held shut by its tissue pressure.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import skfem

from airwayfsi.errors import ContactError
from airwayfsi.geometry.invitro import InVitroGeometry
from airwayfsi.geometry.mesh import mesh_invitro
from airwayfsi.solid.contact import contact_with_line
from airwayfsi.solid.hyperelastic import HyperelasticMaterial, HyperelasticSolid
from airwayfsi.solid.hyperelastic_contact import ObstacleContact, solve_with_obstacle
from airwayfsi.solid.linear import ElasticMaterial, LinearElasticSolid

R, E, NU, DELTA = 0.0125, 1e5, 0.3, 4e-5
E_STAR = E / (1 - NU**2)
GEOMETRY = InVitroGeometry(radius_m=R)
TOP = GEOMETRY.centre_m[1] + R


class Hertz:
    """The cylinder on one mesh, linear and neo-Hookean, and their contact with the plane."""

    def __init__(self, size_m: float) -> None:
        mesh = mesh_invitro(GEOMETRY, size_min_m=size_m, size_max_m=2e-3,
                            refine_distance_m=3e-3)
        self.linear = LinearElasticSolid(mesh, ElasticMaterial(E, NU), ["clamped"], element="p2")
        self.solid = HyperelasticSolid(mesh, HyperelasticMaterial("neo-hookean", E, NU),
                                       ["clamped"], element="p2")
        pts, dx, dy = self.solid.boundary_nodes("wetted")
        free = ~np.isin(dx, self.solid.dirichlet_dofs)
        self.dofs = np.vstack([dx[free], dy[free]])
        self.x = pts[0, free] - GEOMETRY.centre_m[0]
        # the reference boundary mass matrix: nodal forces → traction (as the linear test)
        fb = skfem.FacetBasis(mesh, skfem.ElementTriP2(), facets=mesh.boundaries["wetted"])
        s_of_x = np.full(self.solid.ndofs_u, -1)
        bs = self.solid.basis_u.with_element(skfem.ElementTriP2())
        s_of_x[self.solid.basis_u.nodal_dofs[0]] = bs.nodal_dofs[0]
        s_of_x[self.solid.basis_u.facet_dofs[0]] = bs.facet_dofs[0]
        self.scalar = s_of_x[self.dofs[0]]
        mass = skfem.BilinearForm(lambda u_, v_, w_: u_ * v_).assemble(fb).tocsr()
        self.mass = mass[self.scalar][:, self.scalar].toarray()

    def neo_hookean(self, delta: float = DELTA) -> ObstacleContact:
        wall = TOP - delta

        def gap(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return wall - p[1], np.vstack([np.zeros(p.shape[1]), np.ones(p.shape[1])])

        return solve_with_obstacle(self.solid, self.dofs, gap, 1e-12 * delta)

    def linear_force(self, delta: float = DELTA) -> float:
        c = contact_with_line(self.linear, np.zeros(self.linear.ndofs), "wetted", (0.0, -1.0),
                              -(TOP - delta), exclude="clamped")
        return c.total_force_N_m

    def errors(self, c: ObstacleContact) -> tuple[float, float]:
        """Relative errors of the half-width (second moment of the forces) and of the peak
        pressure (traction recovered at the top node) against Hertz with the computed force."""
        p = float(np.sum(c.force_N_m))
        a = 2 * np.sqrt(np.sum(c.force_N_m * self.x**2) / p)
        a_hertz = np.sqrt(4 * p * R / (np.pi * E_STAR))
        traction = np.linalg.solve(self.mass, c.force_N_m)
        peak = traction[np.argmin(np.abs(self.x))]
        return a / a_hertz - 1, peak / (2 * p / (np.pi * a_hertz)) - 1


def check_signorini(c: ObstacleContact, tol: float) -> None:
    assert np.all(c.force_N_m >= 0)
    assert np.all(c.gap_m >= -tol)  # no penetration beyond the tolerance
    assert np.max(np.abs(c.gap_m[c.active])) <= tol
    assert np.all(c.force_N_m[c.gap_m > tol] == 0)  # complementarity
    assert np.max(np.abs(c.force_N_m * c.gap_m)) <= tol * float(np.max(c.force_N_m))


@pytest.fixture(scope="module")
def coarse() -> Hertz:
    return Hertz(2e-4)


def test_hertz_with_the_neo_hookean_solid(coarse: Hertz) -> None:
    """0.2 mm: the half-width within 2 % and the peak pressure within 3 % of Hertz (measured
    −1.57 % and −2.62 %); the Signorini conditions to 1e-12 δ; four semi-smooth Newton
    iterations; the forces are the equilibrium's loads, normal to the plane."""
    c = coarse.neo_hookean()
    err_a, err_p = coarse.errors(c)
    assert abs(err_a) < 0.02 and abs(err_p) < 0.03, (err_a, err_p)
    check_signorini(c, 1e-12 * DELTA)
    assert c.iterations <= 5  # measured 4
    assert 1.53 < float(np.sum(c.force_N_m)) < 1.55  # measured 1.539 N/m
    f = c.state.loads.nodal
    assert f is not None and np.all(f[coarse.dofs[0]] == 0)
    assert np.sum(f[coarse.dofs[1]]) == pytest.approx(-np.sum(c.force_N_m), rel=1e-14)


@pytest.mark.slow
def test_hertz_with_the_neo_hookean_solid_converges(coarse: Hertz) -> None:
    """0.2 and 0.1 mm: the half-width within 2 % and 1 %, the peak pressure within 3 % and
    2 % of Hertz (measured −1.57/−2.62 % and +0.56/−1.50 %), the peak error falling 1.7×
    (towards the −0.4 % of the large deformation, module docstring)."""
    fine = Hertz(1e-4)
    c = fine.neo_hookean()
    (_, ep0), (ea1, ep1) = coarse.errors(coarse.neo_hookean()), fine.errors(c)
    assert abs(ea1) < 0.01 and abs(ep1) < 0.02, (ea1, ep1)
    assert abs(ep1) < abs(ep0) / 1.5, (ep0, ep1)
    check_signorini(c, 1e-12 * DELTA)
    assert c.iterations <= 5  # measured 4


@pytest.mark.slow
def test_the_neo_hookean_contact_tends_to_the_linear_one(coarse: Hertz) -> None:
    """The contact force of the neo-Hookean solid against the linear solid's on the same
    mesh, at δ = 40, 20, 10 µm: −1.5e-3 at 40 µm (0.2 mm mesh); the difference falls as a/R ∝
    δ^½ (observed order in δ between 0.4 and 0.8)."""
    deltas = np.array([DELTA, DELTA / 2, DELTA / 4])
    diff = np.array([float(np.sum(coarse.neo_hookean(d).force_N_m)) / coarse.linear_force(d) - 1
                     for d in deltas])
    order = np.polyfit(np.log(deltas), np.log(np.abs(diff)), 1)[0]
    assert np.all(diff < 0) and abs(diff[0]) < 2e-3, diff
    assert 0.4 < order < 0.8, (order, diff)


def test_the_contact_solver_reports_what_it_cannot_do(coarse: Hertz) -> None:
    wall = TOP - DELTA

    def gap(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return wall - p[1], np.vstack([np.zeros(p.shape[1]), np.ones(p.shape[1])])

    with pytest.raises(ContactError, match="not converged after 1 semi-smooth"):
        solve_with_obstacle(coarse.solid, coarse.dofs, gap, 1e-12 * DELTA, max_iterations=1)
    with pytest.raises(ValueError, match="gap_tolerance_m"):
        solve_with_obstacle(coarse.solid, coarse.dofs, gap, 0.0)


def velum_under_tissue_pressure(tissue_Pa: float = 300.0) -> tuple[Any, Any]:
    """The neo-Hookean velum on the coarse palate mesh, tissue pressure 300 Pa (default),
    contact on: the case and its wall."""
    import airwayfsi as af
    from airwayfsi.config import config_from_dict
    from airwayfsi.coupling.hyperelastic_wall import HyperelasticWall

    case = af.build_case(config_from_dict({
        "case": "palate", "material": {"model": "neo-hookean"},
        "mesh": {"size_min_m": 8e-4, "size_max_m": 1.5e-3},
        "fluid": {"tissue_pressure_Pa": tissue_Pa}, "coupling": {"contact": True}}))
    assert isinstance(case.wall, HyperelasticWall)
    return case, case.wall


def test_the_neo_hookean_palate_closes_passively_with_the_signorini_conditions() -> None:
    """The neo-Hookean velum (coarse palate mesh) under 300 Pa of tissue pressure and no
    intraluminal pressure (above its passive closing pressure): the contact solved inside its
    equilibrium touches the opposite wall at one station (5 semi-smooth iterations,
    measured), the gap there 1.6e-13 m (tolerance 1e-10 of the 8.5 mm rest gap), no
    penetration, the station contact pressure ≥ 0 and zero where the gap is open, and the
    equilibrium with the contact forces balanced to 2e-12 (asserted 1e-8); the closed state's
    solid state is that equilibrium."""
    _, _, c = closed_passively(300.0)
    assert 1 <= int(np.sum(c.active)) <= 3 and c.iterations <= 8
    assert 1e3 < float(np.max(c.load)) < 1e4  # measured 4.6 kPa


def closed_passively(tissue_Pa: float) -> tuple[Any, np.ndarray, Any]:
    """The velum of :func:`velum_under_tissue_pressure` with no intraluminal pressure, its
    contact solved from rest, checked: closed, no penetration, the gap in contact within the
    wall's tolerance, the contact pressure ≥ 0 and zero where the gap is open, the solid's
    equilibrium with the contact forces balanced to 1e-8, its state the one sampled. Returns
    the wall, the state and the contact."""
    from airwayfsi.coupling.contact import contact_response, contact_solid_state
    from airwayfsi.coupling.hyperelastic_wall import CONTACT_GAP_TOLERANCE
    from airwayfsi.fluid.base import FluidSolution

    _, wall = velum_under_tissue_pressure(tissue_Pa)
    z0 = np.zeros(wall.state_size)
    x = wall.channel(z0).x_m
    fluid = FluidSolution(x, np.zeros(x.size), 0.0, float(x[0]), 0.0, None, 0.0, "none")
    z, c = contact_response(wall, fluid, z0)
    h = wall.channel(z).h_m
    tol = CONTACT_GAP_TOLERANCE * float(np.min(wall.h_rest_stations))
    assert c.closed
    assert np.min(h) >= -tol and np.max(np.abs(h[c.active])) <= tol
    assert np.all(c.load >= 0) and np.all(c.load[h > tol] == 0)
    state = contact_solid_state(wall, fluid, z, c)
    loads = state.loads  # type: ignore[attr-defined]
    r = wall.solid.residual(state, loads)
    free = np.setdiff1d(np.arange(wall.solid.ndofs_u), wall.solid.dirichlet_dofs)
    assert np.linalg.norm(r[free]) < 1e-8 * np.linalg.norm(loads.nodal[free])
    assert np.max(np.abs(wall._sample(state) - z)) == 0.0
    return wall, z, c


def test_the_coupled_neo_hookean_palate_closes_and_its_contact_balances_the_load() -> None:
    """The coupled steady state with contact of the neo-Hookean velum (coarse palate mesh),
    tissue pressure 300 Pa, ps = 0: at P_us = Δp = 50 Pa the throat is closed (no flow; at
    the configured 70 Pa it is open, 1.5e-5 m³/s), reached in 6 coupling iterations
    (measured, 2.2 s; asserted ≤ 10), touching at one station with a contact pressure of
    1.2 kPa (asserted 0.5–5 kPa); the gap
    there zero to 1e-14 of the rest gap, no penetration, the contact pressure zero where the
    gap is open, and the solid's equilibrium under the fluid and contact loads balanced to
    1e-8 of the contact force."""
    from airwayfsi.coupling.contact import contact_solid_state
    from airwayfsi.coupling.hyperelastic_wall import CONTACT_GAP_TOLERANCE

    case, wall = velum_under_tissue_pressure()
    sol = case.solve(50.0)
    c = sol.contact
    assert sol.closed and c is not None and sol.fluid.flow_rate_m3_s == 0.0
    assert sol.iterations <= 10
    h0 = sol.constriction_height_rest_m
    tol = CONTACT_GAP_TOLERANCE * h0
    assert 1 <= int(np.sum(c.active)) <= 3
    assert np.max(np.abs(sol.gap_m[c.active])) <= tol and np.min(sol.gap_m) >= -tol
    assert np.all(c.load >= 0) and np.all(c.load[sol.gap_m > tol] == 0)
    assert 5e2 < float(np.max(c.load)) < 5e3  # measured 1.23 kPa
    state = contact_solid_state(wall, sol.fluid, sol.state_m, c)
    loads = state.loads  # type: ignore[attr-defined]
    r = wall.solid.residual(state, loads)
    free = np.setdiff1d(np.arange(wall.solid.ndofs_u), wall.solid.dirichlet_dofs)
    assert np.linalg.norm(r[free]) < 1e-8 * np.linalg.norm(loads.nodal[free])
    assert np.max(np.abs(wall._sample(state) - sol.state_m)) == 0.0
    # above the closure the same airway is open and carries flow
    assert not case.solve(70.0).closed


def test_the_monolithic_newton_reaches_the_semismooth_contact(coarse: Hertz) -> None:
    """The monolithic Newton (displacement, pressure and forces together, an LCP per step)
    on the Hertz case from rest, handing over at a correction of 1e-6: the same contact as
    the semi-smooth iteration (the nodes in contact identical, the total force within 1e-10;
    measured 2e-15 after 3 iterations: Newton's quadratic convergence on a regular problem),
    and the semi-smooth polish from its state meets the conditions at once (measured 1
    iteration, asserted ≤ 2)."""
    from airwayfsi.solid.hyperelastic_contact import _monolithic, _semismooth

    wall = TOP - DELTA

    def gap(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return wall - p[1], np.vstack([np.zeros(p.shape[1]), np.ones(p.shape[1])])

    ref = coarse.neo_hookean()
    base = np.zeros(coarse.solid.ndofs)
    state, lam, its = _monolithic(coarse.solid, coarse.dofs, gap, 1e-12 * DELTA, None, base,
                                  (), None, np.zeros(coarse.dofs.shape[1]))
    assert its <= 5
    assert np.array_equal(lam > 0, ref.active)
    assert float(np.sum(lam)) == pytest.approx(float(np.sum(ref.force_N_m)), rel=1e-10)
    out = _semismooth(coarse.solid, coarse.dofs, gap, 1e-12 * DELTA, None, 1e-8, 40, base, (),
                      state, lam)
    assert out.iterations <= 2
    check_signorini(out, 1e-12 * DELTA)


@pytest.mark.slow
def test_the_neo_hookean_palate_closes_under_600_pa_of_tissue_pressure(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Twice the tissue pressure of the tests above: the semi-smooth iteration's equilibrium
    under trial forces fails on the way (no equilibrium holds the velum off the wall with
    too few nodes in contact), the monolithic Newton takes over (asserted: called, and
    converging at least once), and the closed state meets the Signorini conditions with its
    equilibrium balanced to 1e-8 (measured: 6 nodes in contact, peak 3.2 kPa)."""
    import airwayfsi.solid.hyperelastic_contact as hc

    inner, done = hc._monolithic, []

    def counted(*args: Any, **kwargs: Any) -> Any:
        out = inner(*args, **kwargs)
        done.append(out[2])
        return out

    monkeypatch.setattr(hc, "_monolithic", counted)
    _, _, c = closed_passively(600.0)
    assert done, "the monolithic Newton was not needed"
    assert 4 <= int(np.sum(c.active)) <= 8
    assert 2e3 < float(np.max(c.load)) < 5e3  # measured 3.2 kPa
