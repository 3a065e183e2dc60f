"""The 3D latex tube around its water core (``case = "invitro-3d"``, ``tube3d.body = "shell"``).

* the enclosed volume of a deformed P2 surface (:func:`~airwayfsi.solid.cavity.
  enclosed_volume_p2`): exact under a linear map, and its error at rest against the exact
  quarter cylinder falls at the P2 geometry's fourth order;
* the tube in plane-strain conditions (rollers ``w = 0`` on its end faces) under a load
  constant along ``z`` converges to the 2D ring on the same cross-section (displacements and
  water pressure);
* the coupled case: the core's linearised volume is conserved to round-off, the deformed
  volume changes at second order (four times at twice the load); Newton–Krylov (a solve per
  product) reaches the state of Newton with the dense compliance; the pre-pressure inflates
  the core and is carried by every response;
* the configuration's errors name the field.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial import cKDTree

from airwayfsi.cases import build_case
from airwayfsi.cases.invitro3d import Tube3DCase
from airwayfsi.config import config_from_dict
from airwayfsi.errors import ConfigError
from airwayfsi.geometry import InVitroShellGeometry, mesh_ring_graded
from airwayfsi.geometry.extrude import extrude_mesh
from airwayfsi.solid import ElasticMaterial, FilledCavitySolid, LinearElasticSolid
from airwayfsi.solid.cavity import enclosed_volume_p2
from airwayfsi.solid.linear3d import LinearElasticSolid3D
from test_solid_lame_3d import A_M, L_M, ROLLERS, quarter_annulus

MATERIAL = ElasticMaterial(1e5, 0.45)
#: a small case: coarse ring, two strips of two layers, the wall 1 mm thick
SMALL = {"case": "invitro-3d", "tube3d": {"body": "shell", "n_strips": 2},
         "coupling": {"strategy": "newton"},
         "shell": {"thickness_m": 1e-3}, "material": {"youngs_modulus_Pa": 2e5},
         "mesh": {"size_min_m": 1.5e-3, "size_max_m": 1.5e-3}}


def test_enclosed_volume_is_exact_under_a_linear_map_and_converges_at_rest() -> None:
    """A uniform radial stretch ``u = ε (x, y, 0)`` maps the P2 surface onto a P2 surface
    exactly, so the volume scales by (1 + ε)² to round-off; at rest the quarter cylinder's
    volume π a² L / 4 is approached at order 4 (the P2 circle). Measured errors at nθ = 2, 4, 8:
    7.8e-4, 4.9e-5, 3.1e-6 (orders 3.98, 4.00)."""
    errors = []
    exact = 0.25 * np.pi * A_M**2 * L_M
    for nth in (2, 4, 8):
        mesh = extrude_mesh(quarter_annulus(1, nth), np.linspace(0.0, L_M, 2))
        base = LinearElasticSolid3D(mesh, MATERIAL, clamped=[], roller=ROLLERS, lazy=True)
        facets = mesh.boundaries["inner"]
        v0 = enclosed_volume_p2(mesh, base.basis_u, facets)
        errors.append(abs(v0 - exact) / exact)
        eps = 1e-2
        x = base.basis_u.doflocs
        u = np.zeros(base.ndofs_u)
        b = base.basis_u
        for dofs in (b.nodal_dofs, b.edge_dofs):
            u[dofs[0]] = eps * x[0, dofs[0]]
            u[dofs[1]] = eps * x[1, dofs[1]]
        v1 = enclosed_volume_p2(mesh, base.basis_u, facets, u)
        assert v1 / v0 == pytest.approx((1.0 + eps) ** 2, rel=1e-12)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.8), (errors, orders)
    assert errors[-1] < 4e-6


def plane_strain_difference(k: int) -> tuple[float, float, float]:
    """The 3D tube with end rollers against the 2D ring under the same z-independent load,
    on the graded ring of 2k cells through a 1 mm wall (cells along it 1.5/k mm at the top,
    4/k mm far from it), two layers over 4 mm: the difference of u_y at the top node and the
    RMS difference of (u_x, u_y) over all nodes, over the largest |u|, and the water
    pressures' relative difference."""
    geo = InVitroShellGeometry(thickness_m=1e-3)
    section = mesh_ring_graded(geo, 2 * k, 1.5e-3 / k, 4e-3 / k, 3e-3)
    mesh = extrude_mesh(section, np.linspace(0.0, 4e-3, 3))
    base3 = LinearElasticSolid3D(mesh, MATERIAL, clamped=["clamped"],
                                 roller={"end_lo": 2, "end_hi": 2})
    base2 = LinearElasticSolid(section, MATERIAL, clamped=["clamped"])
    s3, s2 = FilledCavitySolid(base3, "cavity"), FilledCavitySolid(base2, "cavity")

    def p(x: np.ndarray, y: np.ndarray) -> np.ndarray:  # a suction peak at the top (Pa)
        return -20.0 * np.exp(-((x / 4e-3) ** 2)) + 0.0 * y

    st3 = s3.solve(s3.pressure_load("wetted", p))
    st2 = s2.solve(s2.pressure_load("wetted", p))
    b3, b2 = s3.basis_u, s2.basis_u
    u3, u2 = st3.displacement, st2.displacement
    d2 = np.hstack([b2.nodal_dofs, b2.facet_dofs])
    d3 = np.hstack([b3.nodal_dofs, b3.edge_dofs])
    dist, near = cKDTree(b2.doflocs[:, d2[0]].T).query(b3.doflocs[:2, d3[0]].T)
    assert np.max(dist) < 1e-12  # every 3D node lies above a 2D node
    scale = float(np.max(np.abs(u2)))
    diff = np.stack([u3[d3[c]] - u2[d2[c, near]] for c in (0, 1)])
    top = int(np.argmax(b3.doflocs[1, d3[0]]))
    assert st3.cavity_pressure_Pa is not None and st2.cavity_pressure_Pa is not None
    return (abs(float(diff[1, top])) / scale, float(np.sqrt(np.mean(diff**2))) / scale,
            abs(st3.cavity_pressure_Pa / st2.cavity_pressure_Pa - 1.0))


def test_shell_tube_in_plane_strain_converges_to_the_2d_ring() -> None:
    """Rollers on the end faces (plane strain), the lower outer half clamped, a wetted-surface
    pressure constant along z: the exact 3D solution is the 2D ring's, and the discrete ones
    converge to each other (the curved tetrahedra's isoparametric space does not hold the 2D
    P2 field exactly). Measured at k = 1, 2: u_y at the top 2.6e-3, 1.0e-3 of the largest |u|
    (order 1.4); RMS 1.0e-3, 4.8e-4 (order 1.05); the water pressures 1.7e-3, 1.4e-3 apart
    (measured once at k = 4, not run here: 1.6e-3 max, 2.1e-4 RMS, 5.9e-4)."""
    (t1, r1, p1), (t2, r2, p2) = plane_strain_difference(1), plane_strain_difference(2)
    assert t2 < 1.2e-3 and r2 < 6e-4 and max(p1, p2) < 2e-3
    assert np.log2(t1 / t2) > 1.2
    assert np.log2(r1 / r2) > 0.9


@cache
def small_case(**over: object) -> Tube3DCase:
    data: dict[str, dict[str, object] | str] = {k: dict(v) if isinstance(v, dict) else v
                                                for k, v in SMALL.items()}
    for key, value in over.items():
        section, name = key.split("__")
        sec = data.setdefault(section, {})
        assert isinstance(sec, dict)
        sec[name] = value
    case = build_case(config_from_dict(data))
    assert isinstance(case, Tube3DCase)
    return case


def test_shell_tube_keeps_its_water_volume_under_load() -> None:
    """Coupled at 20 Pa and 40 Pa (Bernoulli): the linearised volume change is zero to
    1e-12 of the core's volume, the deformed core's relative volume change is second order
    (its ratio between the two loads 4 within 5 %); the water pressure grows with the load
    (the upstream overpressure squeezes the tube). Measured: water 7.4 and 14.9 Pa;
    |ΔV_lin| / V ≤ 2e-20; deformed −5.6e-7 and −2.3e-6 (ratio 4.005); 3 and 4
    Newton–Krylov iterations; narrowing 1.2 % and 2.4 %."""
    case = small_case()
    changes: list[float] = []
    water: list[float] = []
    its: list[int] = []
    narrowing: list[float] = []
    for dp in (20.0, 40.0):
        sol = case.solve(dp)
        core = case.water_core(case.solid_state(sol))
        assert abs(core["linearised_volume_change_after_sealing_m3"]) \
            < 1e-12 * core["volume_rest_m3"]
        assert core["volume_rest_m3"] == pytest.approx(
            np.pi * (case.geometry.radius_m - 1e-3) ** 2 * case.geometry.width_m, rel=1e-3)
        changes.append(core["deformed_volume_change_relative"])
        assert 0.0 < abs(changes[-1]) < 1e-4
        water.append(core["pressure_Pa"])
        its.append(sol.iterations)
        narrowing.append(1.0 - sol.constriction_height_m / sol.constriction_height_rest_m)
    assert changes[1] / changes[0] == pytest.approx(4.0, rel=0.05)
    assert water == pytest.approx([7.388, 14.867], rel=1e-3)
    assert its == [3, 4]
    assert narrowing == pytest.approx([1.2132e-2, 2.4078e-2], rel=1e-3)


def test_newton_krylov_reaches_the_dense_newton_state() -> None:
    """Without the compliance matrix (``coupling.operator = "direct"``) Newton's step comes
    from GMRES, a solve per product; the state equals that of Newton with the dense
    compliance (the Schur complement) to 1e-9, in the same number of iterations. Measured:
    3 iterations each, states 1.9e-13 apart (relative), flow rates 6e-15."""
    krylov = small_case()
    dense = small_case(coupling__operator="compliance")
    assert krylov.strips.compliance is None
    assert dense.strips.compliance is not None
    a, b = krylov.solve_strips(30.0), dense.solve_strips(30.0)
    assert a.iterations == b.iterations <= 6
    assert np.max(np.abs(a.state_m - b.state_m)) < 1e-9 * np.max(np.abs(b.state_m))
    assert a.flow_rate_m3_s == pytest.approx(b.flow_rate_m3_s, rel=1e-12)


def test_pre_pressure_inflates_the_sealed_core() -> None:
    """A pre-pressure p₀ inflates the core before it is sealed: the deformed P2 core's volume
    grows by p₀ s (s = gᵀK⁻¹g, the linear compliance) to first order, the rest gap narrows by
    that inflation (the reference response ``d_ref``, which every response carries: the
    wall's response to zero air pressure is ``d_ref`` with or without the compliance matrix),
    the flow through the inflated tube is smaller, and the linearised volume stays the sealed
    one under the flow. Measured: the deformed volume's growth 1.0003 × p₀ s."""
    p0 = 30.0
    plain, inflated = small_case(), small_case(shell__pre_pressure_Pa=p0)
    dense = small_case(shell__pre_pressure_Pa=p0, coupling__operator="compliance")
    w = inflated.strips
    d_ref = w.reference_displacement()
    assert float(np.max(d_ref)) > 0.0  # the tube swells towards the upper wall
    zero = np.zeros(w.state_size)
    np.testing.assert_allclose(w.displacement(zero), d_ref, rtol=0, atol=1e-12 * d_ref.max())
    np.testing.assert_allclose(dense.strips.displacement(zero), d_ref, rtol=0,
                               atol=1e-9 * d_ref.max())
    solid = inflated.solid
    assert isinstance(solid, FilledCavitySolid)
    u_ref = solid.solve(p0 * w.reference_load).displacement
    grown = solid.cavity_volume(u_ref) - solid.cavity_volume()
    assert grown == pytest.approx(p0 * solid.area_compliance_m2_Pa, rel=2e-3)
    a, b, c = plain.solve_strips(20.0), inflated.solve_strips(20.0), dense.solve_strips(20.0)
    assert np.max(np.abs(b.state_m - c.state_m)) < 1e-9 * np.max(np.abs(b.state_m))
    core = inflated.water_core(inflated.strips.state(b.pressure_Pa))
    assert abs(core["linearised_volume_change_after_sealing_m3"]) < 1e-12 * core[
        "volume_rest_m3"]
    # the flow sees the inflated wall: a narrower rest gap, a smaller flow
    assert b.flow_rate_m3_s < a.flow_rate_m3_s


def test_a_built_shell_tube_is_reused_for_another_modulus() -> None:
    """With the compliance matrix, the shell tube sealed at p₀ reconfigured to twice its
    modulus (its compliance and its pre-pressure's response halved, the water's pressure
    unchanged) gives the state of the tube built at that modulus."""
    built = small_case(shell__pre_pressure_Pa=30.0, coupling__operator="compliance")
    data = built.config.model_dump()
    data["material"]["youngs_modulus_Pa"] = 4e5
    stiffer = built.reconfigured(config_from_dict(data))
    fresh = small_case(shell__pre_pressure_Pa=30.0, coupling__operator="compliance",
                       material__youngs_modulus_Pa=4e5)
    assert isinstance(stiffer, Tube3DCase)
    a, b = stiffer.solve_strips(20.0), fresh.solve_strips(20.0)
    assert np.max(np.abs(a.state_m - b.state_m)) < 1e-9 * np.max(np.abs(b.state_m))
    assert a.flow_rate_m3_s == pytest.approx(b.flow_rate_m3_s, rel=1e-10)


@pytest.mark.parametrize(("overrides", "field"), [
    ({"shell": {"thickness_m": 0.02}}, "shell.thickness_m"),
    ({"shell": {"mesh": "gmsh"}, "mesh": {"size_min_m": 1e-3, "size_max_m": 1e-3}},
     "mesh.size_max_m"),
    ({"shell": {"pre_pressure_Pa": -1e4}}, "shell.pre_pressure_Pa"),
    ({"fluid": {"tissue_pressure_Pa": 100.0}}, "fluid.tissue_pressure_Pa"),
])
def test_bad_shell_tube_input_names_the_field(overrides: dict[str, dict[str, object]],
                                              field: str) -> None:
    data: dict[str, object] = {"case": "invitro-3d", "tube3d": {"body": "shell"}, **overrides}
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        config_from_dict(data)


def test_shell_section_needs_the_shell_body() -> None:
    with pytest.raises(ConfigError, match="tube3d.body = 'shell'"):
        config_from_dict({"case": "invitro-3d", "shell": {"thickness_m": 1e-3}})
    cfg = config_from_dict({"case": "invitro-3d", "tube3d": {"body": "shell"}})
    assert cfg.shell.mesh == "graded" and cfg.coupling.operator == "direct"
    assert cfg.coupling.strategy == "iqn-ils"
    with pytest.raises(ConfigError, match="Newton–Krylov without it is for case"):
        config_from_dict({"coupling": {"strategy": "newton", "operator": "direct"}})


def test_run_writes_the_shell_tube(tmp_path: Path) -> None:
    """``airwayfsi run`` on the shell tube: the summary's water core and body, tetra10
    solid.vtu, the strips' tables."""
    from typer.testing import CliRunner

    from airwayfsi.cli import app

    case = tmp_path / "shell3d.toml"
    case.write_text('case = "invitro-3d"\n[tube3d]\nbody = "shell"\nn_strips = 2\n'
                    '[shell]\nthickness_m = 1e-3\n[material]\nyoungs_modulus_Pa = 2e5\n'
                    '[mesh]\nsize_min_m = 1.5e-3\nsize_max_m = 1.5e-3\n'
                    '[fluid]\npressure_drop_Pa = 20.0\n[coupling]\ncache = false\n')
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["run", str(case), "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tube3d"]["body"] == "shell"
    assert summary["tube3d"]["thickness_m"] == pytest.approx(1e-3)
    core = summary["water_core"]
    assert abs(core["linearised_volume_change_after_sealing_m3"]) < 1e-12 * core[
        "volume_rest_m3"]
    import meshio

    mesh = meshio.read(out / "solid.vtu")
    assert mesh.cells[0].type == "tetra10"
    assert (out / "strips.csv").is_file()


@pytest.mark.slow
def test_default_shell_tube_in_the_setup_comparison() -> None:
    """The reproduction's setup-as-built section with the 3D latex tube (``--shell3d``), at
    the default 3D shell (0.3 mm, E = 8e5 Pa, 8 strips × 2 layers, IQN-ILS): narrowing
    1.2886 % at 5 Pa (the 2D ring: about 15 %) and open at Table 1's 600 Pa, 43.36 %, each Δp
    from the last state. Measured 1.28857e-2 and 4.33598e-1 (the README's numbers)."""
    from airwayfsi.reproduce.setup import setup_as_built

    solid = build_case(config_from_dict({"case": "invitro",
                                         "mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}))
    result = setup_as_built(solid, (1.0, 5.0, 600.0), include_3d=False, include_large=False,
                            include_shell3d=True)
    tube = result.variants[-1]
    assert tube.label.startswith("3D latex tube")
    assert tube.outcomes == ["converged"] * 3
    assert tube.at(5.0) == pytest.approx(1.28857e-2, rel=1e-4)
    assert tube.at(600.0) == pytest.approx(4.33598e-1, rel=1e-4)
    thin = result.variants[1]
    assert thin.at(5.0) > 10.0 * tube.at(5.0)  # the 2D ring: no clamped ends


def test_a_large_displacement_of_the_shell_tube_is_warned() -> None:
    """The linear 3D tube's small-deformation check: at 200 Pa the 1 mm shell moves by more
    than 0.2 of the gap at rest (a warning naming validity.max_displacement_over_gap), at
    1 Pa by far less (no warning)."""
    case = small_case()

    def report(dp: float) -> dict[str, Any]:
        sol = case.solve(dp)
        return case.report(sol, case.solid_state(sol))

    low = report(1.0)
    assert low["warnings"] == []
    assert 0.0 < low["small_deformation"]["max_displacement_over_gap"] < 0.2
    high = report(200.0)
    ratio = high["small_deformation"]["max_displacement_over_gap"]
    assert ratio > 0.2
    assert any("validity.max_displacement_over_gap" in w for w in high["warnings"])
