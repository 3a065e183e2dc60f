"""Closing pressures with flow (``coupling/clinical_pcrit.py``): the clinical Pcrit (the
upstream pressure at which the flow ceases, the downstream pressure held) and the Starling fit.

* Winkler wall ``h = h_rest + (p − p_t)/k`` under Bernoulli flow with separation at
  ``A = c·Ac``: as ``h_c → 0`` the throat pressure tends to ``ps − (c² − 1)Δp``, so the airway
  closes on raising ``Δp`` (``ps`` held) at ``Δp = (ps − p_t + k·h_c)/(c² − 1)`` — the scalar
  check, to 1e-6 relative. Its throat pressure never exceeds ``ps``, so lowering the upstream
  pressure opens it: no clinical Pcrit above ``ps``, and the search says so.
* The palate: lowering the nasal pressure closes the velum (its airway face is held forward by
  the upstream pressure). Measured, ``ps = −600 Pa``: −221.80 Pa (first-order wall; passive
  −226.43 Pa), the Starling fit −203.9 Pa (r² 0.994), every branch point flow-limited with a
  negative downstream slope (negative effort dependence).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.cases import coupling_settings
from airwayfsi.config import config_from_dict
from airwayfsi.coupling import (
    AitkenRelaxation,
    CouplingSettings,
    PcritError,
    UpstreamPoint,
    WinklerWall,
    clinical_pcrit,
    closing_upstream_pressure,
    reopening_upstream_pressure,
    solve_coupled,
    starling_fit,
)
from airwayfsi.coupling.relaxation import NewtonStrategy, Relaxation
from airwayfsi.errors import ClosureError, ConvergenceError
from airwayfsi.fluid import Bernoulli

RHO, W, H0, H_IN, C = 1.2, 0.025, 1.1e-3, 26.1e-3, 1.05
SETTINGS = CouplingSettings(tolerance_displacement=1e-12, tolerance_flow_rate=1e-12,
                            max_iterations=500, closure_gap_fraction=1e-5)


def winkler(k: float, tissue_Pa: float) -> WinklerWall:
    """A throat at x = 0 with a parabolic inlet (curvature enough that the throat stays there
    as the wall deforms) and a sudden expansion behind it."""
    x = np.linspace(-10e-3, 5e-3, 301)
    h = np.where(x <= 0, H0 + 100.0 * x**2, 5 * H0)
    return WinklerWall(x, h, k, W, H_IN, reference_pressure_Pa=tissue_Pa)


def relax() -> AitkenRelaxation:
    return AitkenRelaxation(0.5)


@pytest.mark.parametrize(("tissue_Pa", "downstream_Pa"), [(0.0, 0.0), (50.0, -20.0),
                                                          (-80.0, 60.0)])
@pytest.mark.parametrize("k", [1e5, 4e5])
def test_winkler_closing_pressure_is_the_scalar_limit(k: float, tissue_Pa: float,
                                                      downstream_Pa: float) -> None:
    """Measured: within 6e-9 of the closed form for every combination."""
    exact = (downstream_Pa - tissue_Pa + k * H0) / (C**2 - 1)
    b = closing_upstream_pressure(winkler(k, tissue_Pa), Bernoulli(C, RHO), downstream_Pa,
                                  downstream_Pa + 1.0, downstream_Pa + 2 * exact, SETTINGS,
                                  relax)
    assert b.pressure_Pa - downstream_Pa == pytest.approx(exact, rel=1e-6)
    assert b.continuous
    # past the end the iterations drive the gap to zero (or, within a step or two of it,
    # neither settle nor close in 500 iterations)
    assert b.beyond in ("closed", "no steady state")
    assert abs(b.closure_x_m) < 1e-12  # at the throat
    assert 0 < b.gap_before_m < 1e-3 * H0
    # the bracket: open just before its end, closed just after
    wall, fluid = winkler(k, tissue_Pa), Bernoulli(C, RHO)
    last_open, _ = b.bracket_Pa
    sol = solve_coupled(wall, fluid, last_open - downstream_Pa, downstream_Pa, SETTINGS, relax())
    assert not sol.closed and sol.constriction_height_m == pytest.approx(b.gap_before_m,
                                                                         rel=1e-3)
    with pytest.raises(ClosureError):
        solve_coupled(wall, fluid, 1.01 * exact, downstream_Pa, SETTINGS, relax(), sol.state_m)


def test_winkler_has_no_clinical_pcrit_above_the_downstream_pressure() -> None:
    """Its throat pressure is at most ps: lowering the upstream pressure opens it."""
    k, pt, ps = 2e5, 0.0, -100.0  # passive Pcrit p_t − k·h_c = −220 Pa < ps: open at P_us → ps
    with pytest.raises(PcritError, match=r"stays open from P_us = 0 Pa to -99.9 Pa"):
        clinical_pcrit(winkler(k, pt), Bernoulli(C, RHO), ps, SETTINGS, relax)
    # below the passive Pcrit the throat is closed whatever the upstream pressure
    with pytest.raises(PcritError, match=r"not open for upstream pressures from 0 Pa to 500 Pa"):
        clinical_pcrit(winkler(k, pt), Bernoulli(C, RHO), -300.0, SETTINGS, relax,
                       highest_Pa=500.0, steps=4)


def test_starling_fit_recovers_a_line_and_needs_three_limited_points() -> None:
    pts = [UpstreamPoint(p, "open", (p + 150.0) / 2e5, 1e-3, s)
           for p, s in [(0.0, 0.2), (-50.0, 0.1), (-100.0, -0.1), (20.0, 0.9)]]
    fit, note = starling_fit(pts, 0.5)
    assert fit is not None and "3 flow-limited" in note
    assert fit.pcrit_Pa == pytest.approx(-150.0, rel=1e-12)
    assert fit.resistance_Pa_s_m3 == pytest.approx(2e5, rel=1e-12)
    assert fit.r_squared == pytest.approx(1.0) and fit.upstream_pressures_Pa.size == 3
    fit, note = starling_fit(pts[:2] + pts[3:], 0.5)
    assert fit is None and "2 flow-limited point(s)" in note


@pytest.fixture(scope="module")
def palate() -> af.Case:
    return af.build_case(config_from_dict({"case": "palate",
                                           "wall": {"geometry": "linearised"}}))


def test_palate_closes_as_the_nasal_pressure_falls(palate: af.Case) -> None:
    result = palate.pcrit()
    passive = palate.passive_pcrit().pressure_Pa
    assert result.downstream_pressure_Pa == -600.0
    assert -225.0 < result.pressure_Pa < -218.0
    # the downstream suction closes the velum's tail: a little above the passive Pcrit
    assert passive < result.pressure_Pa < passive + 10.0
    b = result.boundary
    assert b.continuous and b.beyond == "closed" and b.gap_before_m < 0.01 * 8.5e-3
    # every branch point is flow-limited, with negative effort dependence
    slopes = np.array([q.downstream_slope for q in result.branch])
    assert len(result.branch) == 12 and np.all(slopes < 0) and np.all(slopes > -0.5)
    fit = result.starling
    assert fit is not None and fit.upstream_pressures_Pa.size == 12
    assert fit.r_squared > 0.99
    assert result.pressure_Pa < fit.pcrit_Pa < result.pressure_Pa + 25.0
    flows = np.array([q.flow_rate_m3_s for q in result.branch])
    assert np.all(np.diff(flows) < 0)  # falling with the upstream pressure
    # the states around the end: open with a tiny gap above it, closed below
    ps = result.downstream_pressure_Pa
    hi, lo = b.bracket_Pa
    sol = solve_coupled(palate.wall, palate.fluid, hi - ps, ps,
                        coupling_settings(palate.config.coupling), palate.relaxation())
    assert sol.constriction_height_m < 1e-2 * sol.constriction_height_rest_m
    with pytest.raises(ClosureError):
        solve_coupled(palate.wall, palate.fluid, lo - 0.5 - ps, ps,
                      coupling_settings(palate.config.coupling), palate.relaxation(),
                      sol.state_m)


def test_pcrit_settings_are_checked() -> None:
    with pytest.raises(Exception, match="upstream_start_Pa"):
        config_from_dict({"pcrit": {"downstream_pressure_Pa": 10.0, "upstream_start_Pa": 0.0}})
    with pytest.raises(Exception, match="pcrit.steps"):
        config_from_dict({"pcrit": {"steps": 1}})


def test_the_command_line_writes_both_pcrits(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from airwayfsi.cli import app

    runner = CliRunner()
    case = tmp_path / "palate.toml"
    assert runner.invoke(app, ["init", "palate", "--out", str(case)]).exit_code == 0
    coarse = {"mesh": {"size_min_m": 8e-4, "size_max_m": 1.5e-3},
              "wall": {"geometry": "linearised"}}
    sets = ["--set", "mesh.size_min_m=8e-4", "--set", "mesh.size_max_m=1.5e-3",
            "--set", "wall.geometry='linearised'"]
    out = tmp_path / "res"
    r = runner.invoke(app, ["pcrit", str(case), "--out", str(out), "--downstream", "-400",
                            *sets])
    assert r.exit_code == 0, r.output
    assert "clinical Pcrit" in r.output and "Starling fit" in r.output
    summary = json.loads((out / "summary.json").read_text())
    api = af.build_case(config_from_dict({"case": "palate", **coarse})).pcrit(-400.0)
    clinical = summary["clinical"]
    assert clinical["pcrit_Pa"] == pytest.approx(api.pressure_Pa, rel=1e-12)
    assert clinical["downstream_pressure_Pa"] == -400.0
    assert api.starling is not None
    assert clinical["starling_fit"]["pcrit_Pa"] == pytest.approx(api.starling.pcrit_Pa,
                                                                 rel=1e-12)
    assert "passive_pcrit_Pa" in summary and clinical["warning"] is None
    for name in ("flow_curve.csv", "clinical_pcrit.png", "passive_curve.csv",
                 "passive_pcrit.png", "config.json"):
        assert (out / name).is_file(), name
    rows = (out / "flow_curve.csv").read_text().splitlines()
    assert rows[0] == ("upstream_pressure_Pa,flow_rate_m3_s,constriction_height_m,"
                       "downstream_slope,flow_limited") and len(rows) == 13
    # only the clinical kind; an airway that stays open down to ps: exit 3, nothing written
    r = runner.invoke(app, ["pcrit", str(case), "--kind", "clinical", "--downstream", "-100",
                            "--out", str(tmp_path / "no"), *sets])
    assert r.exit_code == 3 and "stays open" in r.output
    assert not (tmp_path / "no").exists()
    r = runner.invoke(app, ["pcrit", str(case), "--kind", "wrong", "--out",
                            str(tmp_path / "x")])
    assert r.exit_code == 2 and "--kind" in r.output


def test_palate_reopening_with_contact_leaves_no_steady_state_between() -> None:
    """Measured (ps = −600 Pa, first-order wall with contact): the open branch ends at
    −221.6 Pa, the closed branch (no flow) at −229.5 Pa as the nasal pressure rises again;
    between them the iterations alternate between open and closed."""
    case = af.build_case(config_from_dict({"case": "palate", "wall": {"geometry": "linearised"},
                                           "coupling": {"contact": True}}))
    result = case.pcrit()
    ro = result.reopening
    assert ro is not None and result.reopening_note == ""
    assert -225.0 < result.pressure_Pa < -218.0
    assert -233.0 < ro.pressure_Pa < -226.0
    hyst = result.hysteresis_Pa
    assert hyst is not None and -10.0 < hyst < -5.0
    ps = result.downstream_pressure_Pa
    settings = coupling_settings(case.config.coupling)
    below = solve_coupled(case.wall, case.fluid, ro.pressure_Pa - 2.0 - ps, ps, settings,
                          case.relaxation())
    assert below.closed and below.fluid.flow_rate_m3_s == 0.0
    # the closed state's balance: the wall's displacement is its response to the fluid load
    # and the contact pressure together, the gap is closed where the contact presses and the
    # contact presses only where it is closed
    lam = below.contact.load
    moved = case.wall.displacement(below.fluid.pressure_Pa + lam)
    scale = float(np.max(np.abs(below.displacement_m)))
    assert np.max(np.abs(moved - below.displacement_m)) < 1e-8 * scale
    assert np.all(lam >= 0) and np.any(lam > 0)
    assert np.max(np.abs(below.gap_m[lam > 0])) < 1e-8 * below.constriction_height_rest_m
    assert np.all(below.gap_m >= -1e-12) and np.all(lam[below.gap_m > 1e-9] == 0)
    middle = 0.5 * (ro.pressure_Pa + result.pressure_Pa)
    for start in (below.state_m, None):
        with pytest.raises(ConvergenceError):
            solve_coupled(case.wall, case.fluid, middle - ps, ps, settings, case.relaxation(),
                          start)


def test_reopening_needs_contact_and_a_closed_start(palate: af.Case) -> None:
    settings = coupling_settings(palate.config.coupling)
    with pytest.raises(PcritError, match="coupling.contact"):
        reopening_upstream_pressure(palate.wall, palate.fluid, -600.0, -300.0, 0.0, settings,
                                    palate.relaxation)
    assert palate.pcrit().reopening is None


@pytest.mark.slow
def test_exact_wall_reopening_with_contact() -> None:
    """The default (exact-geometry) velum with contact, ps = −600 Pa. Measured: the open branch
    ends at −178.8 Pa, the closed branch at −188.8 Pa as the nasal pressure rises; no steady
    state between (68 coupled solves, about a minute: the solves in the gap run to the
    iteration limit)."""
    case = af.build_case(config_from_dict({"case": "palate", "coupling": {"contact": True}}))
    result = case.pcrit()
    ro = result.reopening
    assert ro is not None
    assert -182.0 < result.pressure_Pa < -176.0
    assert -192.0 < ro.pressure_Pa < -185.0
    hyst = result.hysteresis_Pa
    assert hyst is not None and -13.0 < hyst < -7.0


def test_a_start_that_does_not_converge_from_rest_is_approached(palate: af.Case) -> None:
    """With 30 coupling iterations (and no Newton retry) the first-order velum at P_us = 0,
    ps = −600 Pa does not converge from rest (it needs 35); lowering the downstream pressure
    in steps from 75 Pa, doubled after each state that converges and halved after one that
    does not, each state started from the secant through the last two, reaches the same
    state: −75, −225, −300, −450, −525 and −600 Pa converge (in at most 28 iterations),
    −525, −375 and −600 Pa tried on the way do not (measured: 10 solves with the one from
    rest)."""
    from airwayfsi.coupling.clinical_pcrit import _approach, _solver

    few = CouplingSettings(max_iterations=30)
    solve = _solver(palate.wall, palate.fluid, few, palate.relaxation, newton_retry=False)
    point, sol, used = _approach(solve, palate.wall, few, 0.0, -600.0)
    assert sol is not None and used == 10 and "lowering the downstream" in point.note
    # the search with so few iterations stops where a solve first fails, far above the
    # closure, and says so
    from airwayfsi.io import clinical_pcrit_summary

    early = clinical_pcrit(palate.wall, palate.fluid, -600.0, few, palate.relaxation,
                           newton_retry=False)
    assert early.boundary.beyond == "no steady state" and not early.boundary.continuous
    warning = clinical_pcrit_summary(early)["warning"]
    assert warning is not None and "not a closure" in warning
    full = solve_coupled(palate.wall, palate.fluid, 600.0, -600.0,
                         coupling_settings(palate.config.coupling), palate.relaxation())
    assert full.iterations > 30
    assert sol.fluid.flow_rate_m3_s == pytest.approx(full.fluid.flow_rate_m3_s, rel=1e-8)
    # with the Newton retry (the wall with its compliance operator) the same 30 iterations
    # per state find the Pcrit of the full iteration budget, −221.80 Pa, to 0.3 Pa: once the
    # retry was needed the states are solved by Newton, which reaches open states nearer the
    # closure (the last one at −219.96 Pa, gap 8.5 µm) than Aitken's safe iterates, which fall
    # below the closure floor first (−219.21 Pa, 12.3 µm); the gap's secant to zero from there
    # gives −221.57 Pa
    palate.ensure_compliance()
    retried = clinical_pcrit(palate.wall, palate.fluid, -600.0, few, palate.relaxation)
    assert retried.boundary.beyond == "closed" and retried.boundary.continuous
    assert retried.pressure_Pa == pytest.approx(-221.80, abs=0.3)
    assert retried.boundary.gap_before_m < 1e-5


def test_the_end_of_the_open_branch_does_not_depend_on_the_strategy() -> None:
    """The soft in-vitro tube (E = 5 kPa, first-order wall) as the pressure drop grows: its
    open branch ends at Δp = 1627.82 Pa (gap 0.52 mm; no steady state beyond). Aitken alone
    stopped converging within its 200 iterations at 1558.8 Pa, and a march failure seen from a
    state a whole step away ended the branch at 1624.0 Pa: with the Newton retry and the
    re-test of the march's failure from the branch, the default strategy ends where Newton
    does (to the bisection's 1e-3 Pa)."""
    case = af.build_case(config_from_dict({
        "case": "invitro", "material": {"youngs_modulus_Pa": 5e3},
        "wall": {"geometry": "linearised"}}))
    case.ensure_compliance()
    settings = coupling_settings(case.config.coupling)
    assert case.config.coupling.strategy == "aitken"
    configured: list[int] = []

    def aitken() -> Relaxation:
        configured.append(1)
        return case.relaxation()

    b = closing_upstream_pressure(case.wall, case.fluid, 0.0, 40.0, 4000.0, settings, aitken,
                                  steps=20)
    # once a state has needed the Newton retry the search goes on with Newton first: Aitken
    # runs on the 11 states up to the first retry and on the 12 after it that Newton does not
    # reach, not on all 47 (each would spend its 200 iterations before the retry)
    assert b.evaluations == 47 and len(configured) == 23
    newton = closing_upstream_pressure(
        case.wall, case.fluid, 0.0, 40.0, 4000.0, replace(settings, max_iterations=30),
        lambda: NewtonStrategy(), steps=20)
    assert b.beyond == newton.beyond == "no steady state"
    assert b.pressure_Pa == pytest.approx(newton.pressure_Pa, abs=2e-3)
    assert 1627.0 < b.pressure_Pa < 1628.5
    assert 0.5e-3 < b.gap_before_m < 0.55e-3
    assert not b.continuous


@pytest.mark.slow
def test_large_deformation_palate_pcrit() -> None:
    """The neo-Hookean velum (exact geometry), ps = −600 Pa: its start at P_us = 0 is reached
    by lowering the downstream pressure (a nonlinear wall is not tried from rest) and the
    search runs to closure. Measured: the gap closes continuously at P_us = −228.53 Pa, the
    Starling fit over its 12 flow-limited points gives −216.82 Pa (r² 0.997; 51 coupled
    solves, asserted ≤ 56; the linear solid on the same wall closes at −176.9 Pa, where its
    open branch ends). Every branch point carries its downstream slope: with the flow rate
    held to 1e-12 rather than to the solid's 1e-9 (``flow_rate_tolerance``) two of the slope
    solves ran out of iterations and the fit had 10 points (−216.10 Pa)."""
    case = af.build_case(config_from_dict({"case": "palate",
                                           "material": {"model": "neo-hookean"}}))
    result = case.pcrit()
    b = result.boundary
    assert b.beyond == "closed" and b.continuous
    assert result.pressure_Pa == pytest.approx(-228.53, abs=0.05)
    fit = result.starling
    assert fit is not None and fit.pcrit_Pa == pytest.approx(-216.82, abs=0.1)
    assert fit.r_squared > 0.99
    assert len(fit.upstream_pressures_Pa) == len(result.branch) == 12
    assert result.evaluations <= 56
