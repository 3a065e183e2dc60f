"""The 3D in-vitro tube with spanwise flow strips (``case = "invitro-3d"``).

* the strips' load operators add up: uniform strip pressures give the load, the solid state
  and the centre-line gaps of one strip across the whole width;
* a long tube approaches the 2D plane-strain in-vitro case at mid-span (the same cross-section
  mesh): the coupled narrowing of the mid-span strip differs from the 2D one by 0.30 % at
  W = 8R (1.5 % at 4R), its largest gap reduction by 0.49 % (4.9 % at 4R);
* the case end to end (``airwayfsi run``: summary, strips.csv, a tetra10 solid.vtu), and the
  configuration's errors name the field.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from airwayfsi.config import config_from_dict
from airwayfsi.coupling import CouplingSettings, FEWall, solve_coupled
from airwayfsi.coupling.relaxation import AitkenRelaxation
from airwayfsi.coupling.strips import StripWall, solve_strips
from airwayfsi.errors import ConfigError
from airwayfsi.fluid import Bernoulli
from airwayfsi.geometry import InVitroGeometry, mesh_invitro
from airwayfsi.geometry.extrude import extrude_mesh, tube_levels
from airwayfsi.solid import ElasticMaterial, LinearElasticSolid
from airwayfsi.solid.linear3d import LinearElasticSolid3D

R = 0.0125
GEOMETRY = InVitroGeometry()
MATERIAL = ElasticMaterial(8e5, 0.499)
FLUID = Bernoulli(separation_coefficient=1.05)
XF = 0.95 * R
COARSE = (2.5e-3, 5e-3)  # cross-section sizes (m) of the tests


@cache
def section() -> object:
    return mesh_invitro(GEOMETRY, *COARSE, 3e-3)


def strip_wall(width_m: float, n_strips: int, layers: int,
               operator: str = "direct") -> StripWall:
    levels, edges, centres = tube_levels(width_m, n_strips, layers)
    mesh = extrude_mesh(section(), levels)  # type: ignore[arg-type]
    solid = LinearElasticSolid3D(mesh, MATERIAL, ["clamped", "end_lo", "end_hi"], lazy=True)
    return StripWall(solid, "wetted", GEOMETRY.channel_height_m, GEOMETRY.wall_slope,
                     (-XF, XF), edges, centres, width_m, GEOMETRY.channel_height_m,
                     operator)  # type: ignore[arg-type]


@cache
def narrowing_2d() -> tuple[float, float]:
    """The 2D plane-strain case's coupled narrowing at the constriction ``hc − h_c`` and its
    largest gap reduction (m), on the same section."""
    solid = LinearElasticSolid(section(), MATERIAL, clamped=["clamped"])  # type: ignore[arg-type]
    wall = FEWall(solid, "wetted", GEOMETRY.channel_height_m, GEOMETRY.wall_slope, (-XF, XF),
                  GEOMETRY.width_m, GEOMETRY.channel_height_m, "compliance")
    sol = solve_coupled(wall, FLUID, 600.0)
    return (sol.constriction_height_rest_m - sol.constriction_height_m,
            float(sol.displacement_m.max()))


@cache
def mid_span_ratio(width_over_radius: float, n_strips: int, layers: int) -> tuple[float, float]:
    """The mid-span strip's coupled narrowing at the constriction and largest gap reduction,
    over the 2D ones."""
    wall = strip_wall(width_over_radius * R, n_strips, layers)
    sol = solve_strips(wall, FLUID, 600.0, 0.0, CouplingSettings(), AitkenRelaxation())
    d = sol.state_m.reshape(n_strips, -1)[n_strips // 2]
    h = wall.h_rest_m.reshape(n_strips, -1)[n_strips // 2] - d
    narrowing, largest = narrowing_2d()
    return (float(np.min(wall.h_rest_m) - np.min(h)) / narrowing, float(d.max()) / largest)


def test_uniform_strip_pressures_are_one_strip() -> None:
    """Four strips at the same pressure load the tube as one strip across the width (same
    levels): the same load vector, and the same gaps on every centre line."""
    four = strip_wall(0.025, 4, 2)
    one = strip_wall(0.025, 1, 8)
    p = np.linspace(-50.0, 20.0, four.x_m.size)
    np.testing.assert_array_equal(one.x_m, four.x_m)
    g4 = four.load_operator @ np.tile(p, 4)
    g1 = one.load_operator @ p
    np.testing.assert_allclose(g4, g1, atol=1e-12 * np.abs(g1).max())
    # the one-strip state sampled on the four centre lines is the four-strip response
    d4 = four.displacement(np.tile(p, 4)).reshape(4, -1)
    u1 = one.state(p).displacement
    np.testing.assert_allclose(d4, (four.sampling @ u1).reshape(4, -1), rtol=1e-9,
                               atol=1e-9 * np.abs(d4).max())
    # strip j's pressure loads its band only
    z = four.solid.basis_u.doflocs[2]
    m = four.x_m.size
    for j in range(4):
        rows = np.unique(four.load_operator[:, j * m:(j + 1) * m].nonzero()[0])
        lo, hi = four.strip_edges_m[j], four.strip_edges_m[j + 1]
        assert rows.size and np.all((z[rows] >= lo - 1e-12) & (z[rows] <= hi + 1e-12))
    # symmetric about mid-span to discretisation error (the prism split is not symmetric)
    assert np.max(np.abs(d4[0] - d4[3])) < 0.05 * np.abs(d4).max()


def test_compliance_operator_equals_direct_solves() -> None:
    wall = strip_wall(0.025, 2, 2)
    p = np.cos(np.linspace(0.0, 3.0, wall.state_size)) * 30.0
    direct = wall.displacement(p)
    wall.set_compliance(wall.compliance_matrix())
    np.testing.assert_allclose(wall.displacement(p), direct, rtol=1e-8,
                               atol=1e-10 * np.abs(direct).max())


@pytest.mark.slow
def test_long_tube_approaches_plane_strain_at_mid_span() -> None:
    """The mid-span strip of a tube clamped at both ends against the 2D plane-strain case, same
    2.5/5 mm section, one strip, layers of R/4 (3.1 mm), Δp = 600 Pa. Measured (ratios 3D/2D):

        W/R                           2       4       6       8
        narrowing hc − h_c            0.9509  1.0154  1.0071  1.0030
        largest gap reduction         0.6061  0.9514  1.0074  1.0049

    (the end effect decays with an overshoot, as elastic end effects do; the largest gap
    reduction is at the steep sides, x = ±0.95R, nearer the clamped cradle). Asserted: both
    within 1 % at W = 8R and closer than at W = 4R (about 20 s)."""
    short, long_ = mid_span_ratio(4.0, 1, 16), mid_span_ratio(8.0, 1, 32)
    for k, factor in ((0, 0.3), (1, 0.2)):
        assert abs(long_[k] - 1.0) < 0.01
        assert abs(long_[k] - 1.0) < factor * abs(short[k] - 1.0)
    default = mid_span_ratio(2.0, 1, 8)  # the default 25 mm tube: W = 2R
    assert 0.93 < default[0] < 0.97
    assert 0.55 < default[1] < 0.65


def test_strips_flow_rate_is_the_sum_and_converges() -> None:
    wall = strip_wall(0.025, 3, 2, "compliance")
    sol = solve_strips(wall, FLUID, 600.0, 0.0, CouplingSettings(), AitkenRelaxation())
    assert sol.flow_rate_m3_s == pytest.approx(sum(f.flow_rate_m3_s for f in sol.fluids))
    assert sol.flow_rate_m3_s < sol.rigid_flow_rate_m3_s  # suction narrows the gap
    assert sol.residuals[-1] < 1e-9
    d = sol.state_m.reshape(3, -1)
    assert d[1].max() > d[0].max() > 0  # the clamped ends hold the tube: mid-span moves most


@pytest.mark.parametrize(("overrides", "field"), [
    ({"tube3d": {"layers_per_strip": 3}}, "layers_per_strip"),
    ({"tube3d": {"n_strips": 0}}, "n_strips"),
    ({"material": {"element": "p2"}}, "material.element"),
    ({"wall": {"geometry": "exact"}}, "wall.geometry"),
    ({"coupling": {"contact": True}}, "coupling.contact"),
])
def test_bad_input_names_the_field(overrides: dict[str, object], field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        config_from_dict({"case": "invitro-3d", **overrides})


def test_tube3d_section_only_for_its_case() -> None:
    with pytest.raises(ConfigError, match=r"\[tube3d\]"):
        config_from_dict({"tube3d": {"n_strips": 4}})


@pytest.mark.slow
def test_run_writes_3d_results(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from airwayfsi.cli import app

    case = tmp_path / "tube.toml"
    case.write_text('case = "invitro-3d"\n[mesh]\nsize_min_m = 2.5e-3\nsize_max_m = 5e-3\n'
                    '[tube3d]\nn_strips = 4\n[coupling]\ncache = false\n')
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["run", str(case), "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    strips = summary["tube3d"]["strips"]
    assert summary["flow_rate_m3_s"] == pytest.approx(sum(strips["flow_rate_m3_s"]))
    assert summary["constriction_height_m"] == pytest.approx(min(strips["constriction_height_m"]))
    import meshio

    mesh = meshio.read(out / "solid.vtu")
    assert mesh.cells[0].type == "tetra10"
    assert np.abs(mesh.point_data["displacement_m"]).max() == pytest.approx(
        summary["tube3d"]["max_displacement_m"], rel=0.2)
    assert (out / "strips.csv").is_file() and (out / "strip_profiles.csv").is_file()


def test_sweep_warm_starts_and_refuses_pcrit() -> None:
    """A Δp sweep of the strips: each point from the last, the same steady state as from rest,
    the flow rate rising with Δp; Pcrit is refused naming the case."""
    from airwayfsi.cases import build_case

    case = build_case(config_from_dict({
        "case": "invitro-3d", "mesh": {"size_min_m": COARSE[0], "size_max_m": COARSE[1]},
        "tube3d": {"n_strips": 2}, "coupling": {"cache": False}}))
    result = case.sweep([200.0, 400.0, 600.0])
    assert [p.outcome for p in result.points] == ["converged"] * 3
    q = result.column("flow_rate_m3_s")
    assert np.all(np.diff(q) > 0)
    cold = case.solve(600.0)
    warm = result.points[-1].solution
    assert warm is not None
    np.testing.assert_allclose(warm.state_m, cold.state_m, rtol=0,
                               atol=1e-8 * np.abs(cold.state_m).max())
    assert result.points[-1].flow_rate_m3_s == pytest.approx(cold.fluid.flow_rate_m3_s,
                                                             rel=1e-9)
    with pytest.raises(ConfigError, match="invitro-3d"):
        case.pcrit()


def test_a_built_tube_is_reused_for_another_modulus_and_fluid() -> None:
    """``Case.reconfigured`` on the tube (what a study over E and the fluid keys does): the
    same steady state and 3D displacement as a tube built for them, to the coupling's
    tolerance; the geometry still needs a rebuild."""
    from airwayfsi.cases import build_case, reusable_keys
    from airwayfsi.config import with_overrides

    base = config_from_dict({
        "case": "invitro-3d", "mesh": {"size_min_m": COARSE[0], "size_max_m": COARSE[1]},
        "tube3d": {"n_strips": 2}, "coupling": {"cache": False}})
    keys = reusable_keys(base)
    assert {"material.youngs_modulus_Pa", "fluid.separation_coefficient",
            "fluid.tissue_pressure_Pa"} <= keys and "geometry.gap_m" not in keys
    assert "material.youngs_modulus_Pa" not in reusable_keys(
        with_overrides(base, {"coupling.operator": "direct", "coupling.strategy": "aitken"}))
    built = build_case(base)
    built.solve(600.0)
    other = with_overrides(base, {"material.youngs_modulus_Pa": 2e5,
                                  "fluid.separation_coefficient": 1.2,
                                  "fluid.tissue_pressure_Pa": 20.0})
    reused = built.reconfigured(other)
    assert reused.last is None  # type: ignore[attr-defined]
    fresh = build_case(other)
    a, b = reused.solve(300.0), fresh.solve(300.0)
    assert a.constriction_height_m == pytest.approx(b.constriction_height_m, rel=1e-9)
    assert a.fluid.flow_rate_m3_s == pytest.approx(b.fluid.flow_rate_m3_s, rel=1e-9)
    ua = reused.solid_state(a).displacement
    ub = fresh.solid_state(b).displacement
    assert np.max(np.abs(ua - ub)) <= 1e-7 * np.max(np.abs(ub))
    # the original is left as it was
    assert built.config.material.youngs_modulus_Pa == 8e5
    with pytest.raises(ValueError, match="geometry.gap_m need build_case"):
        built.reconfigured(with_overrides(base, {"geometry.gap_m": 1e-3}))


def test_a_failed_sweep_point_keeps_its_rigid_flow_rate() -> None:
    """A point whose coupling does not converge is recorded with its reason and the rigid
    tube's flow rate at its Δp (the sum over the strips), as a converged point has it."""
    from airwayfsi.cases import build_case

    data = {"case": "invitro-3d", "mesh": {"size_min_m": COARSE[0], "size_max_m": COARSE[1]},
            "tube3d": {"n_strips": 2}, "coupling": {"cache": False}}
    good = build_case(config_from_dict(data)).sweep([600.0]).points[0]
    data["coupling"] = {"cache": False, "max_iterations": 1}
    bad = build_case(config_from_dict(data)).sweep([600.0]).points[0]
    assert good.outcome == "converged" and bad.outcome != "converged" and bad.message
    assert bad.flow_rate_rigid_m3_s == pytest.approx(good.flow_rate_rigid_m3_s, rel=1e-12)
