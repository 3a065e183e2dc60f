"""Frictionless contact of a linear solid with a rigid wall (``solid/contact.py``).

* The linear complementarity solver against cases with known answers and the Signorini
  conditions on random symmetric positive definite problems.
* Hertz (plane strain): the in-vitro cylinder (R = 12.5 mm, E = 100 kPa, ν = 0.3, lower half
  clamped) indented by δ = 40 µm by a rigid plane. Its contact half-width and peak pressure
  against a = sqrt(4PR/(πE*)), p0 = 2P/(πa), E* = E/(1 − ν²), with P the computed force; a/R
  = 0.038, so the clamp is far from the contact. The half-width is the second moment of the
  contact forces, a = 2 sqrt(Σλx²/Σλ) (exact for the Hertz pressure); the peak pressure is
  the traction recovered from the nodal forces at the top node.
"""

from __future__ import annotations

import numpy as np
import pytest

from airwayfsi.geometry.invitro import InVitroGeometry
from airwayfsi.geometry.mesh import mesh_invitro
from airwayfsi.solid.contact import ContactError, contact_with_line, solve_lcp
from airwayfsi.solid.linear import ElasticMaterial, LinearElasticSolid

R, E, NU, DELTA = 0.0125, 1e5, 0.3, 4e-5
E_STAR = E / (1 - NU**2)


def test_lcp_known_answers() -> None:
    sol = solve_lcp(np.array([[2.0]]), np.array([-1.0]))
    assert sol.force[0] == pytest.approx(0.5) and sol.gap[0] == pytest.approx(0.0, abs=1e-15)
    sol = solve_lcp(np.array([[2.0]]), np.array([1.0]))
    assert sol.force[0] == 0.0 and sol.gap[0] == 1.0 and not sol.active[0]
    # two coupled springs: pushing node 0 into the wall lifts node 1 off it
    m = np.array([[2.0, 1.0], [1.0, 2.0]])
    sol = solve_lcp(m, np.array([-1.0, -0.1]))
    assert sol.active.tolist() == [True, False]
    assert sol.force[0] == pytest.approx(0.5) and sol.gap[1] == pytest.approx(0.4)


@pytest.mark.parametrize("seed", range(5))
def test_lcp_meets_the_signorini_conditions(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(40, 40))
    m = a @ a.T + 40 * np.eye(40)
    q = rng.normal(size=40)
    sol = solve_lcp(m, q)
    assert np.all(sol.force >= 0) and np.all(sol.gap >= -1e-12)
    assert np.max(np.abs(sol.force * sol.gap)) < 1e-12
    assert 0 < np.sum(sol.active) < 40 and sol.iterations <= 10


def test_lcp_refuses_a_node_that_cannot_move() -> None:
    with pytest.raises(ContactError, match="clamped"):
        solve_lcp(np.zeros((2, 2)), np.array([-1.0, 1.0]))


def hertz(size_m: float) -> tuple[float, float, object]:
    """Relative errors of the half-width and the peak pressure, and the contact solution."""
    g = InVitroGeometry(radius_m=R)
    mesh = mesh_invitro(g, size_min_m=size_m, size_max_m=2e-3, refine_distance_m=3e-3)
    solid = LinearElasticSolid(mesh, ElasticMaterial(E, NU), ["clamped"], element="p2")
    top = g.centre_m[1] + R
    c = contact_with_line(solid, np.zeros(solid.ndofs), "wetted", (0.0, -1.0), -(top - DELTA),
                          exclude="clamped")
    p = c.total_force_N_m
    x = c.nodes_m[0] - g.centre_m[0]
    a = 2 * np.sqrt(np.sum(c.force_N_m * x**2) / p)
    a_hertz = np.sqrt(4 * p * R / (np.pi * E_STAR))
    p_peak = c.pressure_Pa[np.argmin(np.abs(x))]
    return a / a_hertz - 1, p_peak / (2 * p / (np.pi * a_hertz)) - 1, c


def test_hertz_at_a_moderate_mesh() -> None:
    """0.1 mm at the top (a/h ≈ 4.7; 4.6 k elements): half-width +0.23 %, peak −1.0 %
    (measured); asserted within 0.5 % and 1.5 % (the issue asks 2 %)."""
    err_a, err_p, c = hertz(1e-4)
    assert abs(err_a) < 0.005 and abs(err_p) < 0.015, (err_a, err_p)
    assert np.all(c.force_N_m >= 0) and np.all(c.gap_m >= -1e-12 * DELTA)  # type: ignore
    assert np.max(np.abs(c.force_N_m * c.gap_m)) < 1e-12 * DELTA * c.total_force_N_m  # type: ignore
    assert np.all(c.gap_m[c.active] == pytest.approx(0.0, abs=1e-12 * DELTA))  # type: ignore
    assert 1.5 < c.total_force_N_m < 1.6  # type: ignore  # measured 1.546 N/m


@pytest.mark.slow
def test_hertz_converges_under_refinement() -> None:
    """0.4, 0.2, 0.1, 0.05 mm: peak-pressure errors −7.6, −2.1, −1.0, −0.17 % (fitted order
    1.8); half-width −3.0, −2.0, +0.23, −0.01 %."""
    sizes = np.array([4e-4, 2e-4, 1e-4, 5e-5])
    errs = np.array([hertz(h)[:2] for h in sizes])
    order = np.polyfit(np.log(sizes), np.log(np.abs(errs[:, 1])), 1)[0]
    assert order > 1.4, (order, errs)
    assert np.all(np.abs(errs[-1]) < 3e-3), errs
    assert abs(errs[-1, 0]) < abs(errs[0, 0]) / 10, errs
