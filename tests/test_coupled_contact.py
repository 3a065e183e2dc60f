"""Contact in the coupled solve (``coupling.contact``, ``coupling/contact.py``): a gap that
closes is a converged closed state, verified against closed forms on a Winkler wall and for the
Signorini conditions on the palate.

Winkler wall held shut by its tissue pressure: springs ``h = h_rest + (p − p_t)/k`` with
``p_t = 800 Pa``, ``k = 5e5 Pa/m``, nasal ``p0 = 0`` and downstream ``ps = −600 Pa``. Closed,
the stations upstream of the contact see ``p0``: ``h = h_rest − 1.6 mm``; the dry contact zone
(no fluid load) is where ``h_rest ≤ p_t/k = 1.6 mm`` (−7.9 mm ≤ x ≤ 0 on the parabola
``h0 + 8x²``), with the contact pressure ``λ = p_t − k h_rest``; downstream ``ps``: the step,
5 h0 = 5.5 mm, stays open at 5.5 − 2.8 = 2.7 mm.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.coupling import (
    AitkenRelaxation,
    ConstantRelaxation,
    ConvergenceError,
    CouplingSettings,
    WinklerWall,
    solve_coupled,
)
from airwayfsi.coupling.relaxation import IQNILS
from airwayfsi.errors import ConfigError
from airwayfsi.fluid import Bernoulli

sys.path.insert(0, str(Path(__file__).parent))
from test_coupling_winkler import DP, H0, H_IN, RHO, C, W, rest_gap  # noqa: E402

K, P_T, PS = 5e5, 800.0, -600.0
CONTACT = CouplingSettings(contact=True, max_iterations=500)


@pytest.mark.parametrize(("relaxation", "most"), [(AitkenRelaxation(0.5), 10),
                                                  (IQNILS(0.5), 150),
                                                  (ConstantRelaxation(0.5), 50)],
                         ids=["aitken", "iqn-ils", "constant"])
def test_winkler_closed_state_is_the_closed_form(relaxation: object, most: int) -> None:
    x, hr = rest_gap()
    wall = WinklerWall(x, hr, K, W, H_IN, reference_pressure_Pa=P_T)
    sol = solve_coupled(wall, Bernoulli(C, RHO), DP, PS, CONTACT, relaxation)  # type: ignore
    shut = hr <= P_T / K
    first, last = np.flatnonzero(shut)[[0, -1]]
    k = np.arange(x.size)
    p = np.where(k < first, 0.0, np.where(k > last, PS, 0.0))
    h_exact = np.maximum(hr + (p - P_T) / K, 0.0)
    assert sol.closed and sol.fluid.flow_rate_m3_s == 0.0
    assert np.max(np.abs(sol.gap_m - h_exact)) < 1e-12 * H0
    assert x[first] == pytest.approx(-np.sqrt((P_T / K - H0) / 8.0), abs=x[1] - x[0])
    assert h_exact[-1] == pytest.approx(5 * H0 - (P_T - PS) / K)
    lam = np.where(shut, P_T - K * hr, 0.0)
    np.testing.assert_allclose(sol.contact.load, lam, atol=1e-9 * P_T)  # type: ignore
    np.testing.assert_array_equal(sol.fluid.pressure_Pa, p)
    assert sol.iterations <= most  # measured 5 (Aitken), 104 (IQN-ILS), 36 (constant)


def test_contact_changes_nothing_on_an_open_state() -> None:
    x, hr = rest_gap()
    wall = WinklerWall(x, hr, 1e6, W, H_IN, reference_pressure_Pa=DP)
    a = solve_coupled(wall, Bernoulli(C, RHO), DP, 0.0, CouplingSettings())
    b = solve_coupled(wall, Bernoulli(C, RHO), DP, 0.0, CouplingSettings(contact=True))
    assert not b.closed and b.contact is not None and b.contact.contact_length_m == 0.0
    assert b.constriction_height_m == a.constriction_height_m
    assert b.iterations == a.iterations


PALATE = {"case": "palate", "wall": {"geometry": "linearised"},
          "mesh": {"size_min_m": 8e-4, "size_max_m": 1.5e-3}}


def test_the_palate_closes_under_its_tissue_pressure() -> None:
    """Tissue (reference) pressure 300 Pa on the velum's other faces, above its passive
    closing pressure (226 Pa on the default mesh): closed at Table 1, the Signorini conditions
    hold, no flow; at 150 Pa it stays open, and contact changes nothing there."""
    closed_case = af.build_case(config_from_dict({**PALATE, "palate": {
        "reference_pressure_Pa": 300.0}, "coupling": {"contact": True}}))
    sol = closed_case.solve()
    c = sol.contact
    assert sol.closed and c is not None and sol.fluid.flow_rate_m3_s == 0.0
    assert np.all(sol.gap_m >= 0) and np.min(sol.gap_m) == 0.0
    assert np.all(c.load >= 0) and np.max(np.abs(c.load * sol.gap_m)) == 0.0
    assert np.all(sol.gap_m[c.active] == 0.0)
    first = int(np.argmax(c.active))
    p0 = closed_case.config.fluid.pressure_drop_Pa  # ps = 0
    assert np.all(sol.fluid.pressure_Pa[:first] == p0)
    assert np.all(sol.fluid.pressure_Pa[first:] == 0.0)
    assert sol.iterations <= 10  # measured 7
    # the solid state of the closed wall is its response to the fluid and contact loads: its
    # displacement at the stations is the coupled state (without the contact load it would
    # cross the opposite wall)
    wall = closed_case.wall
    full = closed_case.solid_state(sol)
    d = np.asarray(wall.sampling @ full.displacement)  # type: ignore[union-attr]
    scale = float(np.max(np.abs(sol.displacement_m)))
    assert np.max(np.abs(d - sol.displacement_m)) < 1e-8 * scale
    bare = wall.solid_state(sol.fluid, sol.state_m)
    d_bare = np.asarray(wall.sampling @ bare.displacement)  # type: ignore[union-attr]
    assert np.min(wall.h_rest_m - d_bare) < -1e-4  # would penetrate by more than 0.1 mm
    base = {**PALATE, "palate": {"reference_pressure_Pa": 150.0}}
    open_ = af.build_case(config_from_dict({**base, "coupling": {"contact": True}})).solve()
    plain = af.build_case(config_from_dict(base)).solve()
    assert not open_.closed
    assert open_.constriction_height_m == pytest.approx(plain.constriction_height_m, rel=1e-12)


def test_the_exact_wall_closes_with_the_signorini_conditions() -> None:
    """The exact-geometry wall (the default) with contact: the contact pressure is a follower
    load on the moved surface and the gap is measured on it. Tissue pressure 600 Pa: closed
    at Table 1 over 3.1 mm (the first-order wall: 2.3 mm), the gap zero to round-off where the
    contact presses, the contact pressure zero where the gap is open, and the state the
    response to the fluid and contact loads together (to the coupling tolerance)."""
    from dataclasses import replace

    case = af.build_case(config_from_dict({"case": "palate", "palate": {
        "reference_pressure_Pa": 600.0}, "coupling": {"contact": True}}))
    sol = case.solve()
    c = sol.contact
    assert sol.closed and c is not None and sol.fluid.flow_rate_m3_s == 0.0
    h0 = sol.constriction_height_rest_m
    assert np.max(np.abs(sol.gap_m[c.active])) < 1e-12 * h0
    assert np.min(sol.gap_m) > -1e-12 * h0
    assert np.all(c.load >= 0) and np.all(c.load[sol.gap_m > 1e-9 * h0] == 0)
    loaded = replace(sol.fluid, pressure_Pa=sol.fluid.pressure_Pa + c.load)
    z = case.wall.response(loaded, sol.state_m)
    assert np.max(np.abs(z - sol.state_m)) < 1e-8 * np.max(np.abs(sol.state_m))
    assert 2.5e-3 < c.contact_length_m < 3.5e-3  # measured 3.09 mm
    assert sol.iterations <= 80  # measured 46


def test_no_steady_state_is_reported_as_not_converged() -> None:
    """The soft in-vitro tube (E = 1 kPa) with 600 Pa of downstream suction: open, it is sucked
    shut; closed, its load lets it go (no tissue pressure holds it): the iterations alternate
    and the solve says it did not converge, with its smallest gap, never a state."""
    case = af.build_case(config_from_dict({
        "mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}, "wall": {"geometry": "linearised"},
        "material": {"youngs_modulus_Pa": 1e3}, "fluid": {"outlet_pressure_Pa": -600.0},
        "coupling": {"contact": True, "max_iterations": 80}}))
    with pytest.raises(ConvergenceError, match="smallest gap"):
        case.solve(600.0)


@pytest.mark.parametrize(("data", "field"), [
    ({"coupling": {"contact": True, "strategy": "newton"}}, "contact"),
    ({"coupling": {"contact": True}, "wall": {"geometry": "linearised"},
      "material": {"model": "neo-hookean"}}, "needs wall.geometry"),
])
def test_contact_refuses_what_it_cannot_do(data: dict, field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        config_from_dict(data)


def test_the_command_line_reports_a_closed_state(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from airwayfsi.cli import app

    runner = CliRunner()
    cfg = tmp_path / "palate.toml"
    assert runner.invoke(app, ["init", "palate", "--out", str(cfg)]).exit_code == 0
    sets = ["--set", 'wall.geometry="linearised"', "--set", "coupling.contact=true",
            "--set", "palate.reference_pressure_Pa=300.0",
            "--set", "mesh.size_min_m=8e-4", "--set", "mesh.size_max_m=1.5e-3"]
    r = runner.invoke(app, ["run", str(cfg), "--out", str(tmp_path / "o"), *sets])
    assert r.exit_code == 0, r.output
    assert "closed: the wall touches the opposite wall" in r.output
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["contact"]["closed"] is True and summary["flow_rate_m3_s"] == 0.0
    assert "contact_pressure_Pa" in (tmp_path / "o" / "profile.csv").read_text().splitlines()[0]
    assert (tmp_path / "o" / "pressure.png").is_file()  # with the contact pressure
    import meshio

    vtu = meshio.read(tmp_path / "o" / "solid.vtu")
    lam = vtu.point_data["contact_pressure_Pa"]
    rows = list(csv.DictReader((tmp_path / "o" / "profile.csv").open()))
    station = np.array([float(r["contact_pressure_Pa"]) for r in rows])
    assert np.max(lam) > 0 and np.max(lam) == pytest.approx(np.max(station), rel=1e-12)
    assert np.count_nonzero(lam) == np.count_nonzero(station)


def test_a_solid_that_fails_under_contact_is_named_with_its_iteration() -> None:
    """A large-deformation solid that reaches no equilibrium inside the contact solve (here
    its Newton allowed one iteration and no halving) fails the coupled solve as on the path
    without contact: a ``SolidModelError`` that names the pressure drop and the coupling
    iteration, its cause the solid's ``LoadStepError``."""
    from dataclasses import replace

    from airwayfsi.errors import LoadStepError, SolidModelError

    case = af.build_case(config_from_dict({
        "case": "palate", "mesh": {"size_min_m": 8e-4, "size_max_m": 1.5e-3},
        "material": {"model": "neo-hookean"}, "coupling": {"contact": True}}))
    wall = case.wall
    wall.newton = replace(wall.newton, max_iterations=1, max_halvings=0)
    with pytest.raises(SolidModelError, match=r"at Δp = 600 Pa in coupling iteration 1 "
                       r"\(with contact\): LoadStepError") as info:
        case.solve(600.0)
    assert isinstance(info.value.__cause__, LoadStepError)
