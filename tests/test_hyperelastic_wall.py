"""The coupling with a hyperelastic (large-deformation) solid: ``material.model``.

Its small-deformation limit is the exact-geometry linear wall (their narrowings differ by
O(d²): a fitted slope of 2 over four stiffnesses); on the palate at Table 1, where the velum
moves by 0.3 of its thickness, the neo-Hookean velum narrows the airway 3 % less than the
linear one; sweeps warm-start the solid, a solid that fails is a failed point, and the
combinations that cannot work are refused naming the field.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.coupling import FlatWall, HyperelasticWall, sweep
from airwayfsi.errors import ConfigError
from airwayfsi.solid.hyperelastic import NewtonSettings

COARSE = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}
PALATE = {"case": "palate", "mesh": {"size_min_m": 8e-4, "size_max_m": 1.5e-3}}
IQN = {"coupling": {"strategy": "iqn-ils"}}


def narrowing(sol: af.CoupledSolution) -> float:
    return sol.constriction_height_rest_m - sol.constriction_height_m


def test_the_small_deformation_limit_is_the_exact_linear_wall() -> None:
    """At 600 Pa: |neo-Hookean − linear| ∝ narrowing² (measured slope 2.00; 4e-5 of the
    narrowing at E = 8e5 Pa): the large-deformation wall reduces to the exact linear one, load,
    geometry and solid alike."""
    narrow, diff = [], []
    for e in (8e5, 4e5, 2e5, 1e5):
        n = {}
        for model in ("linear", "neo-hookean"):
            case = af.build_case(config_from_dict({**COARSE, **IQN, "material": {
                "model": model, "youngs_modulus_Pa": e}}))
            sol = case.solve()
            assert sol.converged and sol.iterations <= 7
            n[model] = narrowing(sol)
        narrow.append(n["linear"])
        diff.append(abs(n["neo-hookean"] - n["linear"]))
    slope = np.polyfit(np.log(narrow), np.log(diff), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.1)
    assert diff[0] < 1e-4 * narrow[0]


@pytest.mark.parametrize("model", ["neo-hookean", "mooney-rivlin"])
def test_the_palate_narrows_less_with_large_deformations(model: str) -> None:
    """Table 1: linear 8.29 %, neo-Hookean and Mooney–Rivlin 8.02 % (the same small-strain
    modulus; at 5 % strain the invariants' second-order terms barely differ)."""
    lin = af.build_case(config_from_dict(PALATE)).solve()
    case = af.build_case(config_from_dict({**PALATE, **IQN, "material": {"model": model}}))
    sol = case.solve()
    assert sol.converged and sol.iterations <= 10
    ratio = [1 - s.constriction_height_m / s.constriction_height_rest_m for s in (lin, sol)]
    assert ratio[0] == pytest.approx(0.0829, abs=5e-4)
    assert ratio[1] == pytest.approx(0.0802, abs=5e-4)
    assert ratio[1] / ratio[0] - 1 == pytest.approx(-0.032, abs=0.004)
    wall = case.wall
    assert isinstance(wall, HyperelasticWall)
    # a nonlinear solve per coupling iteration, most of them with the reused tangent
    assert wall.solves == sol.iterations
    assert case.solid.factorizations <= 12  # type: ignore[attr-defined]
    report = case.report(sol, case.solid_state(sol))
    assert report["warnings"] == []  # no small-deformation warnings for a nonlinear solid
    sd = report["small_deformation"]
    assert sd["material_model"] == model and sd["threshold_strain"] is None


def test_a_sweep_warm_starts_the_solid() -> None:
    case = af.build_case(config_from_dict({**COARSE, **IQN, "material": {
        "model": "neo-hookean", "youngs_modulus_Pa": 5e4}}))
    result = case.sweep([150.0, 300.0, 450.0, 600.0])
    assert all(p.converged for p in result.points)
    h = result.column("constriction_height_ratio")
    assert np.all(np.diff(h) < 0)
    wall = case.wall
    assert isinstance(wall, HyperelasticWall)
    # after the first point, each solve starts from the last equilibrium: few factorisations
    assert case.solid.factorizations <= 12  # type: ignore[attr-defined]


def test_a_solid_that_fails_is_a_failed_point_and_the_sweep_goes_on() -> None:
    """One Newton iteration, no halving, no reuse: the larger loads cannot converge; the
    sweep records ``solid-failed`` with the solid's message and goes on."""
    case = af.build_case(config_from_dict({**COARSE, "material": {
        "model": "neo-hookean", "youngs_modulus_Pa": 5e4}}))
    r = case.config.geometry.radius_m
    wall = HyperelasticWall(case.solid, "wetted", (-r, r),  # type: ignore[arg-type]
                            FlatWall(case.geometry.channel_height_m), case.wall.width_m,
                            case.geometry.channel_height_m, (-0.95 * r, 0.95 * r),
                            newton=NewtonSettings(max_iterations=1, max_halvings=0))
    result = sweep(wall, case.fluid, [0.0, 600.0])
    assert result.points[0].converged
    bad = result.points[1]
    assert bad.outcome == "solid-failed"
    assert "LoadStepError" in bad.message and "600" in bad.message


@pytest.mark.parametrize(("data", "field"), [
    ({"material": {"model": "neo-hookean"}, "wall": {"geometry": "linearised"}},
     "wall.geometry = 'exact'"),
    ({"material": {"model": "neo-hookean"}, "coupling": {"strategy": "newton"}},
     "coupling.strategy = 'newton'"),
    ({"material": {"model": "svk"}, "coupling": {"operator": "compliance"}},
     "coupling.operator = 'compliance'"),
    ({"material": {"model": "neo-hookean", "element": "p1"}}, "element = 'p1'"),
    ({"material": {"model": "mooney-rivlin", "element": "p2"}}, "element = 'p2' locks"),
    ({"material": {"model": "mooney-rivlin", "mooney_rivlin_fraction": 1.5}},
     "mooney_rivlin_fraction"),
    ({"material": {"model": "ogden"}}, "material.model"),
])
def test_combinations_that_cannot_work_are_refused(data: dict, field: str) -> None:
    with pytest.raises(ConfigError, match="material|coupling|wall") as err:
        config_from_dict(data)
    assert field in str(err.value)


def test_continuation_needs_the_linear_solid() -> None:
    case = af.build_case(config_from_dict({**COARSE, **IQN, "material": {
        "model": "neo-hookean"}}))
    sol = case.solve()
    with pytest.raises(ConfigError, match="continuation needs the wall's Jacobian"):
        case.trace(sol)


def test_the_command_line_runs_a_hyperelastic_case(tmp_path: Path) -> None:
    """``run`` writes the usual files with the neo-Hookean solid; ``sweep --continuation`` is
    refused with exit 2 before anything is computed or written."""
    from typer.testing import CliRunner

    from airwayfsi.cli import app

    cfg = tmp_path / "nh.toml"
    cfg.write_text('case = "palate"\n[material]\nmodel = "neo-hookean"\n[coupling]\n'
                   'strategy = "iqn-ils"\n[mesh]\nsize_min_m = 8e-4\nsize_max_m = 1.5e-3\n')
    runner = CliRunner()
    r = runner.invoke(app, ["run", str(cfg), "--out", str(tmp_path / "run")])
    assert r.exit_code == 0, r.output
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["converged"] and summary["small_deformation"]["material_model"] == "neo-hookean"
    assert summary["config"]["material"]["model"] == "neo-hookean"
    assert (tmp_path / "run" / "solid.vtu").is_file()
    r = runner.invoke(app, ["sweep", str(cfg), "--out", str(tmp_path / "sweep"),
                            "--points", "3", "--continuation", "2"])
    assert r.exit_code == 2
    assert "--continuation needs the wall's Jacobian" in r.output.replace("\n", " ")
    assert not (tmp_path / "sweep").exists()


def test_the_flow_rate_tolerance_is_never_below_the_walls_accuracy() -> None:
    """``flow_rate_tolerance``: the larger of ``coupling.tolerance_flow_rate`` and the wall's
    ``response_rtol`` (the large-deformation solid's Newton increment tolerance); a wall
    solved by a direct factorisation keeps the setting."""
    from airwayfsi.coupling.iteration import CouplingSettings, flow_rate_tolerance

    case = af.build_case(config_from_dict({**COARSE, "material": {"model": "neo-hookean"}}))
    settings = CouplingSettings()
    assert case.wall.response_rtol == 1e-9  # type: ignore[attr-defined]
    assert flow_rate_tolerance(case.wall, settings) == 1e-9
    assert flow_rate_tolerance(case.wall, CouplingSettings(tolerance_flow_rate=1e-6)) == 1e-6
    linear = af.build_case(config_from_dict(COARSE))
    assert flow_rate_tolerance(linear.wall, settings) == 1e-12


@pytest.mark.slow
def test_a_converged_flow_rate_is_held_to_the_solids_accuracy() -> None:
    """The neo-Hookean wall's response is Newton's to a relative increment of 1e-9, and two
    responses to nearly the same load differ by that much, the flow rate with them. Held to
    ``coupling.tolerance_flow_rate = 1e-12`` instead, the velum at P_us = 0 and ps = −300 Pa
    (reached in steps of 75 Pa, default mesh) needs 54 iterations: from the 15th on, its
    displacement change sits at 4e-11 to 3e-10 and its flow-rate change at 1e-10 to 8e-10
    until the solid happens to return its warm start unchanged. Held to the solid's 1e-9 it
    needs 15 (13, 15, 15, 15 over the four steps), and its flow rates and narrowings equal
    those with the solid solved to 1e-11 (and the flow rate held to that) within 1.5e-10
    relative (asserted: 1e-9)."""
    from dataclasses import replace

    from airwayfsi.cases.base import coupling_settings
    from airwayfsi.coupling.iteration import solve_coupled

    def states(tight: bool) -> list[af.CoupledSolution]:
        case = af.build_case(config_from_dict({"case": "palate",
                                               "material": {"model": "neo-hookean"}}))
        wall = case.wall
        assert isinstance(wall, HyperelasticWall)
        if tight:
            wall.newton = replace(wall.newton, increment_rtol=1e-11, residual_rtol=1e-12)
        settings = coupling_settings(case.config.coupling)
        out: list[af.CoupledSolution] = []
        z = None
        for ps in (-75.0, -150.0, -225.0, -300.0):
            sol = solve_coupled(wall, case.fluid, -ps, ps, settings, case.relaxation(), z)
            out.append(sol)
            z = sol.state_m
        return out

    held = states(False)
    assert [s.iterations for s in held][-1] <= 20
    assert sum(s.iterations for s in held) <= 65
    for s in held:
        assert s.flow_rate_residuals[-1] < 1e-9
    for s, ref in zip(held, states(True), strict=True):
        assert s.fluid.flow_rate_m3_s == pytest.approx(ref.fluid.flow_rate_m3_s, rel=1e-9)
        assert narrowing(s) == pytest.approx(narrowing(ref), rel=1e-9)


def test_chord_iterations_are_judged_by_their_corrections() -> None:
    """The palate at Table 1 with the neo-Hookean solid and the case's own Aitken coupling
    (the reproduction's comparison): 12 coupling iterations, a solid solve each, 5 tangent
    factorisations in all. The chord iterations hand over to Newton when a correction is not
    0.7 times the last one; judged on the relative residual instead (whose volumetric part
    stays near 1 after the first correction of a new load) they took 9."""
    case = af.build_case(config_from_dict({"case": "palate",
                                           "material": {"model": "neo-hookean"}}))
    sol = case.solve()
    wall = case.wall
    assert isinstance(wall, HyperelasticWall)
    assert sol.converged and sol.iterations == 12 and wall.solves == 12
    assert case.solid.factorizations <= 5  # type: ignore[attr-defined]
