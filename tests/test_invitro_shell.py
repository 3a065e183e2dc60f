"""The coupled in-vitro shell case: a latex ring around its sealed water core in the pipe.

Measured (Bernoulli, Table 1 geometry, E = 8e5 Pa, ν = 0.499; narrowing = 1 − h/hc):

* t = 0.3 mm (the default, mesh 0.1/0.15 mm, Newton): 2.6 % at Δp = 1 Pa, 15 % at 5 Pa, 35 % at
  10 Pa, 82 % at 20 Pa, closure before 50 Pa, so no open steady state at Table 1's 600 Pa (the
  solid cylinder narrows by 0.187 % there, 0.0016 % at 5 Pa);
* t = 2 mm (mesh 0.67/1 mm): 5.6 % at 600 Pa, 30 times the solid cylinder's.
"""

from __future__ import annotations

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.cases import InVitroShellCase
from airwayfsi.config import config_from_dict, ring_buckling_pressure_Pa
from airwayfsi.errors import ConfigError
from airwayfsi.solid import FilledCavitySolid


@pytest.fixture(scope="module")
def shell() -> InVitroShellCase:
    # two elements across everywhere, no corner grading: the default's narrowing at 5 Pa to
    # 0.2 % (15.07 % against 15.10 %) with fewer wetted nodes to build the compliance of
    case = af.build_case(config_from_dict({"case": "invitro-shell", "mesh": {
        "size_min_m": 1.5e-4, "corner_size_m": 0.0}}))
    assert isinstance(case, InVitroShellCase)
    return case


def unsealed_area_change(case: af.Case, sol: af.CoupledSolution) -> float:
    """The area change of the core under the converged air load if it were not sealed."""
    solid = case.solid
    assert isinstance(solid, FilledCavitySolid)
    wall = case.wall
    load = wall.load_operator @ wall.forces(sol.fluid.pressure_Pa, sol.state_m)  # type: ignore[attr-defined]
    return solid.area_change(solid.base.solve(np.asarray(load)[:-1]).displacement)


def test_thin_shell_narrows_far_more_than_the_solid_cylinder(shell: InVitroShellCase) -> None:
    sol = shell.solve(5.0)
    assert sol.converged
    narrowing = 1 - sol.constriction_height_m / sol.constriction_height_rest_m
    assert 0.10 < narrowing < 0.20  # measured 15.07 % (15.10 % on the default mesh)
    solid = af.build_case(config_from_dict({"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}))
    ref = solid.solve(5.0)
    assert narrowing > 1000 * (1 - ref.constriction_height_m / ref.constriction_height_rest_m)


def test_water_area_is_conserved_under_the_coupled_load(shell: InVitroShellCase) -> None:
    sol = shell.solve(5.0)
    state = shell.solid_state(sol)
    core = shell.water_core(state)
    free = unsealed_area_change(shell, sol)
    assert abs(free) > 1e-5 * core["area_rest_m2"]  # unsealed: measured 8e-5 of it
    # the linearised area ∮u·n ds, the constraint, to round-off
    assert abs(core["linearised_area_change_after_sealing_m2"]) <= 1e-8 * abs(free)
    assert abs(core["linearised_area_change_after_sealing_m2"]) <= 1e-8 * core["area_rest_m2"]
    # the deformed cavity's area moves at second order in |u|/R, the linear model's error
    # (measured 6.5e-4 with |u| up to 1 mm: the thin ring is outside the linear range here)
    u_over_r = np.max(np.abs(state.displacement)) / shell.geometry.radius_m
    assert abs(core["deformed_area_change_relative"]) <= u_over_r**2
    assert core["pressure_Pa"] == state.cavity_pressure_Pa
    assert 0.0 < core["pressure_Pa"] < 5.0  # the air pushes on the upstream half
    assert shell.report(sol, state)["water_core"] == core


def test_pre_pressure_inflates_the_ring_and_adds_to_the_water_pressure() -> None:
    cfg = {"case": "invitro-shell", "shell": {"pre_pressure_Pa": 2.0}}
    case = af.build_case(config_from_dict(cfg))
    assert isinstance(case, InVitroShellCase)
    rest = case.wall.constriction(np.zeros(case.wall.state_size))
    sol = case.solve(1e-3)  # ~ no air load: the inflated ring
    core = case.water_core(case.solid_state(sol))
    assert core["pressure_Pa"] == pytest.approx(2.0, rel=1e-3)
    assert core["area_sealed_m2"] > core["area_rest_m2"]
    assert abs(core["linearised_area_change_after_sealing_m2"]) <= 1e-8 * (
        core["area_sealed_m2"] - core["area_rest_m2"])
    assert sol.constriction_height_m < rest[1]  # inflated towards the upper wall


def test_table1_on_a_thick_shell_against_the_solid_cylinder() -> None:
    cfg = {"case": "invitro-shell", "shell": {"thickness_m": 2e-3},
           "mesh": {"size_min_m": 6.7e-4, "size_max_m": 1e-3}}
    sol = af.build_case(config_from_dict(cfg)).solve()
    assert sol.converged
    narrowing = 1 - sol.constriction_height_m / sol.constriction_height_rest_m
    assert 0.04 < narrowing < 0.08  # measured 5.6 %; the solid cylinder's 0.187 %
    assert sol.fluid.flow_rate_m3_s < sol.rigid.flow_rate_m3_s


def test_compliance_and_direct_responses_agree() -> None:
    cfg = {"case": "invitro-shell", "shell": {"thickness_m": 2e-3, "pre_pressure_Pa": 30.0},
           "mesh": {"size_min_m": 6.7e-4, "size_max_m": 1e-3}}
    dense = af.build_case(config_from_dict({**cfg, "coupling": {"operator": "compliance"}}))
    direct = af.build_case(config_from_dict({**cfg, "coupling": {"operator": "direct",
                                                                 "strategy": "aitken"}}))
    z = np.random.default_rng(2).normal(size=dense.wall.state_size) * 1e-6
    fl = dense.fluid.solve(dense.wall.channel(z), 600.0)
    a, b = dense.wall.response(fl, z), direct.wall.response(fl, z)
    assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b))


@pytest.mark.parametrize(("cfg", "match"), [
    ({"shell": {"thickness_m": 0.0125}}, "thicker than the radius"),
    ({"mesh": {"size_min_m": 1e-4, "size_max_m": 2e-4}}, "mesh.size_max_m .* too coarse"),
    ({"shell": {"pre_pressure_Pa": -4.0}}, "beyond collapse"),
    ({"wall": {"geometry": "linearised"}}, "wall.geometry = 'exact'"),
])
def test_bad_shell_input_is_refused(cfg: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        config_from_dict({"case": "invitro-shell", **cfg})


def test_shell_section_belongs_to_its_case_and_the_collapse_bound_is_3D_over_R3() -> None:
    with pytest.raises(ConfigError, match=r"\[shell\] applies"):
        config_from_dict({"shell": {"thickness_m": 1e-3}})
    e, nu, t, r = 8e5, 0.499, 3e-4, 0.0125 - 1.5e-4
    d = e * t**3 / (12 * (1 - nu**2))
    assert ring_buckling_pressure_Pa(e, nu, t, r) == pytest.approx(3 * d / r**3, rel=1e-14)
    # just inside the bound is accepted (p_cr = 3.82 Pa for the defaults)
    config_from_dict({"case": "invitro-shell", "shell": {"pre_pressure_Pa": -3.8}})


def test_graded_ring_mesh_matches_the_gmsh_mesh_with_under_half_the_wall_nodes(
        shell: InVitroShellCase) -> None:
    """``shell.mesh = "graded"``: a structured polar grid, cells stretched along the ring away
    from the constriction (8 times their radial size). Measured at 5 Pa: 14.975 % narrowing on
    233 wall nodes (600 triangles), 14.963 % with the top cells halved and the far cells half as
    long (461 nodes), against 15.07 % on the gmsh mesh of the fixture (525 nodes; 641 on the
    default one); the water core's area held to round-off as on the gmsh mesh."""
    def narrowing(case: af.Case) -> tuple[float, int]:
        sol = case.solve(5.0)
        assert sol.converged
        return 1 - sol.constriction_height_m / sol.constriction_height_rest_m, sol.iterations

    graded = af.build_case(config_from_dict({"case": "invitro-shell",
                                             "shell": {"mesh": "graded"}}))
    fine = af.build_case(config_from_dict({"case": "invitro-shell", "mesh": {
        "size_min_m": 5e-5}, "shell": {"mesh": "graded", "cell_aspect": 4.0}}))
    assert isinstance(graded, InVitroShellCase)
    n_graded, n_gmsh = graded.wall.n_nodes, shell.wall.n_nodes  # type: ignore[attr-defined]
    assert n_graded < 0.5 * n_gmsh  # 233 against 525 (641 on the default gmsh mesh)
    a, its = narrowing(graded)
    b, _ = narrowing(fine)
    c, _ = narrowing(shell)
    assert its <= 6
    assert abs(a - b) < 2e-3 * b  # the graded meshes: 0.08 % apart
    assert abs(a - c) < 1.5e-2 * c  # against the gmsh mesh: 0.6 %
    core = graded.water_core(graded.solid_state(graded.solve(5.0)))
    assert abs(core["linearised_area_change_after_sealing_m2"]) <= 1e-12 * core["area_rest_m2"]


def test_graded_ring_grid_is_symmetric_and_has_the_boundary_ends_as_vertices() -> None:
    from airwayfsi.geometry import ring_angles_graded

    theta = ring_angles_graded(12.5e-3, 1e-4, 1.2e-3, 3e-3)
    for a in (0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi):
        assert np.min(np.abs(theta - a)) < 1e-12
    upper = theta[theta <= np.pi]
    assert np.allclose(np.sort(np.pi - upper), upper, atol=1e-12)
    d = np.diff(upper) * 12.5e-3
    assert d.min() == pytest.approx(1e-4, rel=0.02) and d.max() <= 1.2e-3 * 1.02
    with pytest.raises(ConfigError, match="shell.cell_aspect"):
        config_from_dict({"case": "invitro-shell", "shell": {"cell_aspect": 0.5}})


def test_a_built_shell_is_reused_for_another_modulus() -> None:
    """``Case.reconfigured`` on the linear shell (what a study over E does), sealed at a
    pre-pressure: the same steady state and water core as a shell built for that modulus (the
    bordered system's displacement scales with 1/E, the water's pressure does not)."""
    from airwayfsi.cases import reusable_keys

    data = {"case": "invitro-shell", "shell": {"mesh": "graded", "pre_pressure_Pa": 2.0}}
    base = config_from_dict(data)
    assert "material.youngs_modulus_Pa" in reusable_keys(base)
    assert not reusable_keys(config_from_dict({**data, "material": {"model": "neo-hookean"}}))
    built = af.build_case(base)
    built.solve(1.0)
    other = config_from_dict({**data, "material": {"youngs_modulus_Pa": 1.6e6}})
    reused, fresh = built.reconfigured(other), af.build_case(other)
    assert isinstance(reused, InVitroShellCase) and isinstance(fresh, InVitroShellCase)
    a, b = reused.solve(5.0), fresh.solve(5.0)
    # to the coupling's tolerance (the iterations differ in their round-off: measured 1e-9)
    assert a.constriction_height_m == pytest.approx(b.constriction_height_m, rel=1e-8)
    core_a = reused.water_core(reused.solid_state(a))
    core_b = fresh.water_core(fresh.solid_state(b))
    for key, value in core_b.items():
        assert core_a[key] == pytest.approx(value, rel=1e-7, abs=1e-14), key
