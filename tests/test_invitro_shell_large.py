"""The in-vitro shell with a large-deformation latex ring: the water holds the deformed area.

``case = "invitro-shell"`` with ``material.model = "neo-hookean"``
(:class:`~airwayfsi.solid.hyperelastic_cavity.HyperelasticCavity` on a
:class:`~airwayfsi.coupling.hyperelastic_wall.HyperelasticWall`), the graded ring mesh (600
cells, 3,451 dofs). Measured (Bernoulli, Table 1 geometry, t = 0.3 mm, E = 8e5 Pa,
ν = 0.499; narrowing = 1 − h/hc): the deformed cavity's area held to 1e-10 of itself (measured
≤ 1e-11); the
coupled narrowing tends to the linear ring's as Δp → 0 (relative difference 0.12 %, 0.35 %,
1.2 % at 0.05, 0.1, 0.2 Pa: order 1.6–1.8); at 5 Pa 6.3 % against the linear ring's 15.0 %,
and open up to Table 1's 600 Pa (35 %), where the linear ring closes before 50 Pa: holding
the deformed area, the ring cannot flatten without stretching its hoop, and the water's
pressure rises above the air's (18 Pa at Δp = 5 Pa).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.cases import InVitroShellCase
from airwayfsi.config import config_from_dict
from airwayfsi.coupling.hyperelastic_wall import HyperelasticWall
from airwayfsi.errors import ConfigError, InputError
from airwayfsi.solid.hyperelastic import HyperelasticSolid, PressureLoad
from airwayfsi.solid.hyperelastic_cavity import HyperelasticCavity

GRADED: dict[str, Any] = {"case": "invitro-shell", "shell": {"mesh": "graded"}}
LARGE: dict[str, Any] = {**GRADED, "material": {"model": "neo-hookean"}}


def narrowing(sol: af.CoupledSolution) -> float:
    return 1.0 - sol.constriction_height_m / sol.constriction_height_rest_m


@pytest.fixture(scope="module")
def large() -> InVitroShellCase:
    case = af.build_case(config_from_dict(LARGE))
    assert isinstance(case, InVitroShellCase)
    assert case.config.coupling.strategy == "iqn-ils"  # Newton needs a compliance operator
    return case


def cavity_of(case: af.Case) -> HyperelasticCavity:
    wall = case.wall
    assert isinstance(wall, HyperelasticWall) and wall.cavity is not None
    return wall.cavity


def test_the_area_gradient_is_the_derivative_of_the_deformed_area(
        large: InVitroShellCase) -> None:
    cavity = cavity_of(large)
    rng = np.random.default_rng(0)
    u = 2e-4 * rng.standard_normal(cavity.solid.ndofs_u)  # 0.2 mm: far from the rest state
    v = rng.standard_normal(u.size)
    h = 1e-7
    fd = (cavity.area(u + h * v) - cavity.area(u - h * v)) / (2 * h)
    assert cavity.area_gradient(u) @ v == pytest.approx(fd, rel=1e-6)
    # the cavity dilated about the ring's centre by (1 + δ/a): its P2 boundary, and so its
    # area, scales exactly, by (1 + δ/a)² (a the inner radius)
    b = cavity.solid.basis_u
    xd = np.concatenate([b.nodal_dofs[0], b.facet_dofs[0]])
    yd = np.concatenate([b.nodal_dofs[1], b.facet_dofs[1]])
    centre_y = large.geometry.radius_m
    a = large.geometry.inner_radius_m
    delta = 1e-4
    dilation = np.zeros(cavity.solid.ndofs_u)
    dilation[xd] = (delta / a) * b.doflocs[0, xd]
    dilation[yd] = (delta / a) * (b.doflocs[1, yd] - centre_y)
    a0 = cavity.area()
    assert cavity.area(dilation) == pytest.approx(a0 * (1 + delta / a) ** 2, rel=1e-13)
    assert cavity.area_gradient(np.zeros(u.size)) @ (dilation / delta) == pytest.approx(
        2 * a0 / a, rel=1e-12)


def test_the_deformed_area_is_held_under_the_coupled_load(large: InVitroShellCase) -> None:
    sol = large.solve(5.0)
    assert sol.converged
    state = large.solid_state(sol)
    core = large.water_core(state)
    assert abs(core["deformed_area_change_relative"]) <= 1e-10  # measured ≤ 1e-11
    assert core["area_sealed_m2"] == core["area_rest_m2"]  # sealed at 0 Pa
    # the air alone, the water's pressure not found: the area would change by far more
    cavity = cavity_of(large)
    wall = large.wall
    assert isinstance(wall, HyperelasticWall)
    free = cavity.solid.solve(pressures=wall._loads(sol.fluid.pressure_Pa))
    assert abs(cavity.area(free.displacement) / core["area_rest_m2"] - 1.0) > 1e-4
    # holding the deformed area stretches the hoop: the water's pressure above the air's
    assert 17.5 < core["pressure_Pa"] < 19.0  # measured 18.33 Pa
    assert core["pressure_Pa"] == state.cavity_pressure_Pa
    assert large.report(sol, state)["water_core"] == core
    assert max(cavity.pressure_iterations) <= 12


def test_the_large_deformation_ring_tends_to_the_linear_one_at_small_loads() -> None:
    """The relative difference of the narrowings falls faster than Δp (measured 0.12 %,
    0.35 %, 1.2 % at 0.05, 0.1, 0.2 Pa: observed order 1.6 and 1.7)."""
    linear = af.build_case(config_from_dict(GRADED))
    large = af.build_case(config_from_dict(LARGE))
    dps = [0.05, 0.1, 0.2]
    rel = []
    for dp in dps:
        a, b = linear.solve(dp), large.solve(dp)
        assert a.converged and b.converged
        rel.append(abs(narrowing(b) / narrowing(a) - 1.0))
    assert rel == pytest.approx([1.16e-3, 3.54e-3, 1.18e-2], rel=0.05)  # as measured
    orders = np.diff(np.log(rel)) / np.diff(np.log(dps))
    assert np.all(orders > 1.3), orders


@pytest.mark.slow
def test_the_large_deformation_ring_is_stiffer_than_the_linear_one_and_stays_open() -> None:
    """At 5 Pa: 6.3 % against the linear ring's 15.0 %; at Table 1's 600 Pa open (35 %), where
    the linear ring has no open steady state."""
    large = af.build_case(config_from_dict(LARGE))
    linear = af.build_case(config_from_dict(GRADED))
    five = large.solve(5.0)
    assert 0.0625 < narrowing(five) < 0.0640  # measured 6.321 %
    assert 0.145 < narrowing(linear.solve(5.0)) < 0.155  # measured 14.97 %
    table1 = large.solve(600.0)
    assert table1.converged and 0.345 < narrowing(table1) < 0.355  # measured 35.05 %
    assert table1.fluid.flow_rate_m3_s < table1.rigid.flow_rate_m3_s


def test_pre_pressure_inflates_the_large_deformation_ring() -> None:
    case = af.build_case(config_from_dict({**LARGE, "shell": {"mesh": "graded",
                                                              "pre_pressure_Pa": 2.0}}))
    assert isinstance(case, InVitroShellCase)
    cavity = cavity_of(case)
    assert cavity.area_sealed_m2 > cavity.area_rest_m2
    rest = case.wall.constriction(np.zeros(case.wall.state_size))
    sol = case.solve(1e-3)  # ~ no air load: the inflated ring
    core = case.water_core(case.solid_state(sol))
    assert core["pressure_Pa"] == pytest.approx(2.0, rel=2e-3)
    assert abs(core["deformed_area_change_relative"]) <= 1e-10
    assert sol.constriction_height_m < rest[1]


def test_bad_large_deformation_shell_input_is_refused() -> None:
    with pytest.raises(ConfigError, match="coupling.contact is not implemented"):
        config_from_dict({**LARGE, "coupling": {"contact": True}})
    with pytest.raises(ConfigError, match="coupling.strategy = 'newton'"):
        config_from_dict({**LARGE, "coupling": {"strategy": "newton"}})
    case = af.build_case(config_from_dict(LARGE))
    solid = case.solid
    assert isinstance(solid, HyperelasticSolid)
    with pytest.raises(InputError, match="area_rtol"):
        HyperelasticCavity(solid, "cavity", area_rtol=0.0)
    with pytest.raises(InputError, match="cavity"):
        HyperelasticCavity(solid, "wetted")  # an open curve
    cavity = HyperelasticCavity(solid, "cavity", max_iterations=1)
    with pytest.raises(af.SolveError, match="pressure was not found in 1 iterations"):
        cavity.solve((PressureLoad("wetted", -2.0, True),))


def test_the_water_pressure_is_found_in_few_solid_solves_along_a_sweep() -> None:
    """The reproduction's nine Δp (1–600 Pa), each from the last state: 2.4 solid solves per
    coupling iteration (measured 164 for 69; 3.7 with the last pressure as each solve's first
    trial and the chord slope alone), the narrowings those of that iteration (to the 8 digits
    it printed)."""
    case = af.build_case(config_from_dict(LARGE))
    cavity = cavity_of(case)
    last = None
    out = []
    for dp in (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 600.0):
        last = case.solve(dp, None if last is None else last.state_m)
        assert last.converged
        out.append(narrowing(last))
    its = cavity.pressure_iterations
    assert len(its) >= 9 and sum(its) / len(its) <= 2.5
    assert max(its) <= 6
    assert out == pytest.approx([0.02187232, 0.03652792, 0.06320914, 0.0887817, 0.11917505,
                                 0.16762678, 0.21129861, 0.26127021, 0.35050363], rel=1e-6)
