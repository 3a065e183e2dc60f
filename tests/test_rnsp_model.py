"""The RNS/P fluid model (Bernoulli inlet region + RNS/P march + jet) and its wiring.

Numbers quoted as "measured" come from runs of this code (2 cores); the tolerances asserted
are a few times the measured values.
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

import airwayfsi as af
from airwayfsi import plotting
from airwayfsi.cli import app
from airwayfsi.config import config_from_dict, example_toml
from airwayfsi.coupling import solve_coupled
from airwayfsi.fluid import RNSP, Bernoulli, Channel, FluidModel
from airwayfsi.fluid.rnsp import (
    RNSPBracketError,
    RNSPConvergenceError,
    separation_points,
    solve_rnsp,
    wall_shear,
)

COARSE_RNSP = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}, "fluid": {"model": "rnsp"}}
runner = CliRunner()


@pytest.fixture(scope="module")
def rnsp_case() -> af.Case:
    """The in-vitro case of Table 1 with RNS/P, coarse mesh."""
    return af.build_case(config_from_dict(COARSE_RNSP))


def invitro_channel(case: af.Case) -> Channel:
    """The rigid in-vitro channel on the case's fluid grid (wetted P2 nodes, |x| ≤ 0.95 R)."""
    w = case.wall
    return Channel(w.x_m, w.h_rest_m, w.width_m, w.inlet_height_m)


def bump_channel(n: int = 161, a: float = 0.3, length: float = 0.02) -> Channel:
    """A smooth, mildly constricted slender channel: h = h0 (1 − a exp(−(x/λ)²))."""
    x = np.linspace(-4 * length, 4 * length, n)
    h = 0.01 * (1 - a * np.exp(-((x / length) ** 2)))
    return Channel.from_profile(x, h, 0.02)


def test_rnsp_implements_the_fluid_model_protocol() -> None:
    assert isinstance(RNSP(), FluidModel)
    assert RNSP().name == "rnsp"


# --------------------------------------------------------------------------------------------
# The adapter against direct solve_rnsp calls
# --------------------------------------------------------------------------------------------
def test_adapter_matches_a_direct_march_on_the_invitro_channel(coarse_case: af.Case) -> None:
    ch = invitro_channel(coarse_case)
    model = RNSP()
    sol, march = model.solve_detailed(ch, 600.0)
    assert march is not None
    grid = model.march_grid(ch)
    # the march ran on the model's own grid, from h = k·hc upstream of the throat
    assert grid.start_height_m == pytest.approx(5.0 * ch.h_m.min(), rel=1e-12)
    assert np.interp(grid.start_x_m, ch.x_m, ch.h_m) == pytest.approx(5.5e-3, rel=0.01)
    assert grid.x_m.size == model.n_x + 1 and grid.x_m[-1] == ch.x_m[-1]
    q = sol.flow_rate_m3_s
    # the adapter stops a little past separation (the march is parabolic; on the whole grid
    # it fails in the bubble, about 4 mm behind the throat)
    n = march.x_m.size
    assert n < grid.x_m.size
    direct = solve_rnsp(grid.x_m[:n], 0.0, grid.h_m[:n], q, width_m=ch.width_m, inlet="flat",
                        n_eta=100, eta_clustering=1.5, newton_tol=1e-8)
    np.testing.assert_array_equal(march.pressure_Pa, direct.pressure_Pa)
    x_s, _ = separation_points(march)
    assert sol.separation_x_m == x_s and 0 < x_s < march.x_m[-1]
    # pressure: Bernoulli from A0 upstream of the domain, RNS/P in it, ps past separation
    rho, w, a0 = 1.2, ch.width_m, ch.inlet_height_m
    p0 = 600.0
    bern = p0 + 0.5 * rho * (q / w) ** 2 * (1 / a0**2 - 1 / ch.h_m**2)
    p_start = p0 + 0.5 * rho * (q / w) ** 2 * (1 / a0**2 - 1 / grid.start_height_m**2)
    up, mid, down = (ch.x_m < grid.start_x_m), (ch.x_m >= grid.start_x_m) & (ch.x_m <= x_s), (
        ch.x_m > x_s)
    np.testing.assert_allclose(sol.pressure_Pa[up], bern[up], rtol=1e-13)
    np.testing.assert_allclose(sol.pressure_Pa[mid],
                               p_start + np.interp(ch.x_m[mid], direct.x_m, direct.pressure_Pa),
                               rtol=1e-12, atol=1e-9)
    assert np.all(sol.pressure_Pa[down] == 0.0)
    # the jet condition: p(x_s) = ps, to the root-find tolerance
    p_s = p_start + np.interp(x_s, direct.x_m, direct.pressure_Pa)
    assert abs(p_s) <= 1e-9 * p0
    # wall shear: the (symmetric) march value inside the domain, zero where inviscid
    assert sol.wall_shear_lower_Pa is not None and sol.wall_shear_upper_Pa is not None
    np.testing.assert_allclose(sol.wall_shear_lower_Pa[mid],
                               np.interp(ch.x_m[mid], direct.x_m, wall_shear(direct)),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(sol.wall_shear_lower_Pa, sol.wall_shear_upper_Pa)
    assert np.all(sol.wall_shear_lower_Pa[up | down] == 0.0)
    np.testing.assert_allclose(wall_shear(direct), direct.tau_lower_Pa, rtol=1e-8, atol=1e-8)
    # the peak shear sits just upstream of the throat (RNSP notes §3.5); measured 10.37 Pa
    assert sol.extras["wall_shear_max_Pa"] == pytest.approx(10.37, rel=0.01)
    assert sol.extras["reynolds_number"] == pytest.approx(q / w / 1.5e-5, rel=1e-12)
    assert sol.flare_active is not None and not sol.flare_active.any()  # attached up to x_s
    assert sol.reattachment_x_m is None
    assert sol.constriction_height_m == ch.h_m.min() and sol.model == "rnsp"
    assert set(sol.extras) >= {"wall_shear_max_Pa", "reynolds_number", "rnsp_start_x_m"}


def test_recovery_mode_matches_a_direct_march_on_a_slender_bump() -> None:
    ch = bump_channel()
    model = RNSP(downstream="recovery", inlet="poiseuille")
    sol, march = model.solve_detailed(ch, 5.0)
    assert march is not None
    grid = model.march_grid(ch)
    # the gap never reaches k·hc upstream: the domain starts at the first station
    assert grid.start_x_m == ch.x_m[0]
    direct = solve_rnsp(grid.x_m, 0.0, grid.h_m, sol.flow_rate_m3_s, width_m=ch.width_m,
                        inlet="poiseuille", n_eta=100, eta_clustering=1.5, newton_tol=1e-8)
    np.testing.assert_array_equal(march.pressure_Pa, direct.pressure_Pa)
    np.testing.assert_allclose(sol.pressure_Pa, 5.0 + np.interp(ch.x_m, direct.x_m,
                                                                  direct.pressure_Pa),
                               rtol=1e-12, atol=1e-9)
    assert sol.pressure_Pa[-1] == pytest.approx(0.0, abs=1e-10)
    assert sol.separation_x_m == separation_points(direct)[0]


def test_flow_rate_mode_is_consistent_with_the_pressure_drop_root_find(
        coarse_case: af.Case) -> None:
    ch = invitro_channel(coarse_case)
    model = RNSP()
    for dp in (50.0, 600.0):
        sol = model.solve(ch, dp, outlet_pressure_Pa=20.0)
        assert abs(sol.extras["pressure_drop_error_Pa"]) <= 1e-12 * dp * 1.0001
        assert sol.extras["root_evaluations"] <= 10  # measured 5-6
        assert sol.extras["marches"] <= sol.extras["root_evaluations"] + 3
        back = model.solve_flow_rate(ch, sol.flow_rate_m3_s, outlet_pressure_Pa=20.0)
        assert back.pressure_drop_Pa == pytest.approx(dp, rel=1e-11)
        np.testing.assert_allclose(back.pressure_Pa, sol.pressure_Pa, rtol=1e-10, atol=1e-9)
        assert sol.pressure_Pa[0] <= 20.0 + dp and sol.pressure_Pa[-1] == 20.0
    # Δp(Q) grows with Q
    q = model.solve(ch, 600.0).flow_rate_m3_s
    assert model.solve_flow_rate(ch, 1.01 * q).pressure_drop_Pa > 600.0


def test_zero_pressure_drop_is_no_flow(coarse_case: af.Case) -> None:
    ch = invitro_channel(coarse_case)
    sol = RNSP().solve(ch, 0.0, outlet_pressure_Pa=3.0)
    assert sol.flow_rate_m3_s == 0.0 and np.all(sol.pressure_Pa == 3.0)
    assert sol.separation_x_m is None


def test_pressure_is_a_continuous_function_of_the_gap(coarse_case: af.Case) -> None:
    """The marching grid moves with the gap but keeps its size, so a perturbation of 1e-9 of
    the gap moves Q by ~1e-9, not by a jump (the coupling's fixed point needs this); the
    round-off level is ~1e-13 (measured)."""
    ch = invitro_channel(coarse_case)
    model = RNSP()
    base = model.solve(ch, 600.0)
    rng = np.random.default_rng(3)
    for eps in (1e-9, 1e-12):
        h = ch.h_m * (1 + eps * rng.standard_normal(ch.h_m.size))
        sol = model.solve(Channel(ch.x_m, h, ch.width_m, ch.inlet_height_m), 600.0)
        rel = abs(sol.flow_rate_m3_s / base.flow_rate_m3_s - 1)
        assert rel < 5 * eps + 2e-12


def test_independent_of_the_channel_stations(coarse_case: af.Case) -> None:
    """The same circle on the coarse FE grid and on a dense uniform grid: the gap is
    interpolated onto the model's own marching grid (measured difference 2e-6 in Q)."""
    geo = coarse_case.geometry
    fe = invitro_channel(coarse_case)
    x = np.linspace(fe.x_m[0], fe.x_m[-1], 1201)
    dense = Channel(x, geo.gap(x), fe.width_m, fe.inlet_height_m)
    a, b = RNSP().solve(fe, 600.0), RNSP().solve(dense, 600.0)
    assert a.flow_rate_m3_s == pytest.approx(b.flow_rate_m3_s, rel=2e-5)
    assert a.separation_x_m == pytest.approx(b.separation_x_m, abs=2e-6)


def test_solve_is_fast_on_the_invitro_channel(coarse_case: af.Case) -> None:
    """One solve (root find ≈ 5–9 marches of ≈ 300 stations × 101 nodes) on the in-vitro
    channel: measured 0.1–0.3 s on 2 shared cores; asserted < 1.5 s (median of 3)."""
    ch = invitro_channel(coarse_case)
    model = RNSP()
    model.solve(ch, 600.0)  # numba compile / cache load
    times = []
    for _ in range(3):
        t = time.perf_counter()
        model.solve(ch, 600.0)
        times.append(time.perf_counter() - t)
    assert float(np.median(times)) < 1.5


def test_numpy_backend_agrees(coarse_case: af.Case) -> None:
    ch = invitro_channel(coarse_case)
    a = RNSP(n_eta=40, n_x=150).solve(ch, 300.0)
    b = RNSP(n_eta=40, n_x=150, backend="numpy").solve(ch, 300.0)
    assert a.flow_rate_m3_s == pytest.approx(b.flow_rate_m3_s, rel=1e-10)


# --------------------------------------------------------------------------------------------
# Domain start and downstream treatment
# --------------------------------------------------------------------------------------------
def test_insensitive_to_the_domain_start_ratio(coarse_case: af.Case) -> None:
    """k = 3, 5, 8 on the in-vitro channel at Δp = 600 Pa. Measured: flow rate 8.3138, 8.3087,
    8.3076e-4 m³/s (0.075 % spread); throat pressure −64.24, −64.06, −64.03 Pa (0.33 % of the
    suction, 3.5e-4 of Δp); separation 2.3391, 2.3389, 2.3390 mm. Asserted: 0.2 %, 0.6 %,
    5 µm. (With a Poiseuille inlet profile the flow rate moves by 2.5 % between k = 3 and 8.)
    """
    ch = invitro_channel(coarse_case)
    i = int(np.argmin(ch.h_m))
    sols = [RNSP(start_ratio=k).solve(ch, 600.0) for k in (3.0, 5.0, 8.0)]
    q = np.array([s.flow_rate_m3_s for s in sols])
    pc = np.array([s.pressure_Pa[i] for s in sols])
    xs = np.array([s.separation_x_m for s in sols])
    assert np.ptp(q) / q[1] < 2e-3
    assert np.ptp(pc) / abs(pc[1]) < 6e-3
    assert np.ptp(xs) < 5e-6
    # the domain start moves: h = 3.3, 5.5, 8.8 mm
    starts = [s.extras["rnsp_start_height_m"] for s in sols]
    np.testing.assert_allclose(starts, np.array([3, 5, 8]) * ch.h_m[i], rtol=1e-12)


def test_recovery_mode_fails_in_the_invitro_separated_region(coarse_case: af.Case) -> None:
    """The single FLARE march cannot get through the large bubble behind the cylinder (4.7 mm
    behind the throat at 600 Pa): recovery mode with FLARE raises; jet mode (the default) does
    not need it, and ``reversed_flow="sweeps"`` crosses it (tests/test_rnsp_sweeps.py)."""
    ch = invitro_channel(coarse_case)
    with pytest.raises(RNSPConvergenceError):
        RNSP(downstream="recovery").solve(ch, 600.0)


def test_jet_separates_further_downstream_than_bernoulli(coarse_case: af.Case) -> None:
    """RNS/P separates where the wall shear vanishes, at h ≈ 1.20 hc (measured), later than
    Bernoulli's A = 1.05 Ac; the throat pressure is close (−64.1 vs −61.6 Pa, measured)."""
    ch = invitro_channel(coarse_case)
    r, b = RNSP().solve(ch, 600.0), Bernoulli().solve(ch, 600.0)
    assert r.separation_x_m is not None and b.separation_x_m is not None
    assert r.separation_x_m > b.separation_x_m
    assert r.extras["separation_height_m"] / ch.h_m.min() == pytest.approx(1.20, abs=0.02)
    i = int(np.argmin(ch.h_m))
    assert r.pressure_Pa[i] == pytest.approx(b.pressure_Pa[i], abs=5.0)
    assert r.flow_rate_m3_s < b.flow_rate_m3_s  # boundary layers and later separation


@pytest.mark.parametrize("kwargs, field", [
    ({"density_kg_m3": 0.0}, "density_kg_m3"), ({"viscosity_Pa_s": -1.0}, "viscosity_Pa_s"),
    ({"n_eta": 2}, "n_eta"), ({"n_eta": 10.5}, "n_eta"), ({"n_x": 5}, "n_x"),
    ({"eta_clustering": -1.0}, "eta_clustering"), ({"inlet": "parabolic"}, "inlet"),
    ({"start_ratio": 1.0}, "start_ratio"), ({"downstream": "wake"}, "downstream"),
    ({"backend": "cuda"}, "backend"), ({"pressure_drop_rtol": 0.1}, "pressure_drop_rtol"),
    ({"newton_tol": 0.0}, "newton_tol"), ({"max_newton_iter": 0}, "max_newton_iter"),
    ({"flare_epsilon": -1e-3}, "flare_epsilon"), ({"max_root_iterations": 1},
                                                  "max_root_iterations"),
])
def test_invalid_parameters_name_the_field(kwargs: dict[str, Any], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        RNSP(**kwargs)


def test_invalid_solve_arguments() -> None:
    ch = bump_channel()
    with pytest.raises(ValueError, match="pressure_drop_Pa"):
        RNSP().solve(ch, -1.0)
    with pytest.raises(ValueError, match="flow_rate_m3_s"):
        RNSP().solve_flow_rate(ch, 0.0)
    with pytest.raises(RNSPBracketError, match="did not reach"):
        RNSP(max_root_iterations=4).solve(ch, 5.0)


# --------------------------------------------------------------------------------------------
# Coupled in-vitro case
# --------------------------------------------------------------------------------------------
def test_coupled_invitro_rnsp_converges_and_narrows(rnsp_case: af.Case,
                                                    coarse_case: af.Case) -> None:
    assert isinstance(rnsp_case.fluid, RNSP)
    sol = rnsp_case.solve()
    assert sol.converged and sol.fluid.model == "rnsp"
    assert sol.iterations <= 8  # measured 6, as with Bernoulli
    assert sol.residuals[-1] < 1e-9 and sol.flow_rate_residuals[-1] < 1e-12
    narrowing = 1 - sol.constriction_height_m / sol.constriction_height_rest_m
    assert 1e-3 < narrowing < 3e-3  # measured 0.1857 %
    assert sol.fluid.flow_rate_m3_s < sol.rigid.flow_rate_m3_s
    assert sol.fluid.separation_x_m is not None and sol.fluid.separation_x_m > 0
    # against Bernoulli on the same mesh: measured (hc − h) 2.0424 vs 2.0333 µm (+0.45 %)
    bern = coarse_case.solve()
    d_r = sol.constriction_height_rest_m - sol.constriction_height_m
    d_b = bern.constriction_height_rest_m - bern.constriction_height_m
    assert d_r / d_b == pytest.approx(1.0045, abs=0.01)


def test_coupled_narrowing_insensitive_to_the_domain_start(rnsp_case: af.Case) -> None:
    """Coupled (hc − h) for k = 3, 5, 8: measured 2.04408, 2.04236, 2.04121 µm (0.14 %)."""
    d = []
    for k in (3.0, 8.0):
        sol = solve_coupled(rnsp_case.wall, RNSP(start_ratio=k), 600.0)
        d.append(sol.constriction_height_rest_m - sol.constriction_height_m)
    assert abs(d[1] - d[0]) / d[0] < 3e-3


def test_coupled_sweep_with_rnsp(rnsp_case: af.Case, tmp_path: Path) -> None:
    res = rnsp_case.sweep([0.0, 300.0, 600.0])
    assert all(p.converged for p in res.points)
    ratio = res.column("constriction_height_ratio")
    assert ratio[0] == 1.0 and np.all(np.diff(ratio) < 0)
    fig = plotting.constriction_comparison_figure(res, res)
    assert len(fig.axes[0].lines) == 2
    plotting.save(fig, tmp_path / "fig8.png")
    assert (tmp_path / "fig8.png").stat().st_size > 0
    assert plotting.constriction_figure(res).axes[0].get_legend_handles_labels()[1] == ["RNS/P"]


@pytest.mark.slow
def test_coupled_rnsp_converges_under_refinement() -> None:
    """(hc − h) under refinement of the mesh (size_min 2e-4 → 1e-4 m) and of the fluid grid
    (n_eta 100 → 200 and n_x 400 → 800): measured 2.050581, 2.051361 (mesh), 2.051152 µm
    (both): changes of 0.04 % and 0.01 %, asserted < 1 %."""
    out = {}
    for key, mesh, fluid in (("base", 2e-4, {}), ("mesh", 1e-4, {}),
                             ("both", 1e-4, {"rnsp_n_eta": 200, "rnsp_n_x": 800})):
        cfg = config_from_dict({"mesh": {"size_min_m": mesh},
                                "fluid": {"model": "rnsp", **fluid}})
        sol = af.build_case(cfg).solve()
        out[key] = sol.constriction_height_rest_m - sol.constriction_height_m
    assert abs(out["mesh"] / out["base"] - 1) < 0.01
    assert abs(out["both"] / out["mesh"] - 1) < 0.01


# --------------------------------------------------------------------------------------------
# Command line and outputs
# --------------------------------------------------------------------------------------------
def write_bump(tmp: Path, walls: bool = False, name: str = "p.csv") -> Path:
    """The in-vitro-like channel as a table: gap, or both walls (cylinder below, flat top)."""
    r, hc = 0.0125, 1.1e-3
    x = np.linspace(-0.0115, 0.0115, 241)
    y = r + np.sqrt(r**2 - x**2)
    top = 2 * r + hc
    if walls:
        lines = ["x_m,y_lower_m,y_upper_m"] + [f"{a:.17g},{b:.17g},{top:.17g}" for a, b in zip(x, y,
                                                                                      strict=True)]
    else:
        lines = ["x_m,h_m"] + [f"{a:.17g},{top - b:.17g}" for a, b in zip(x, y, strict=True)]
    p = tmp / name
    p.write_text("\n".join(lines) + "\n")
    return p


def test_cli_fluid_rnsp_with_flow_rate(tmp_path: Path) -> None:
    prof = write_bump(tmp_path)
    out = tmp_path / "f"
    r = runner.invoke(app, ["fluid", str(prof), "--model", "rnsp", "--flow-rate", "8e-4",
                            "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["flow_rate_m3_s"] == 8e-4 and s["fluid_model"] == "rnsp"
    assert s["imposed"] == "flow_rate" and s["pressure_drop_Pa"] > 0
    for key in ("reattachment_x_m", "wall_shear_max_Pa", "flare_active", "reynolds_number",
                "rnsp_start_x_m", "separation_x_m"):
        assert key in s, key
    assert s["flare_active"] is False and s["wall_shear_max_Pa"] > 0
    with (out / "profile.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["x_m", "h_m", "p_Pa", "tau_lower_Pa", "tau_upper_Pa"]
    for name in ("pressure.png", "wall_shear.png", "velocity.png"):
        assert (out / name).is_file(), name
    # --dp at the Δp found gives the flow rate back
    out2 = tmp_path / "g"
    r = runner.invoke(app, ["fluid", str(prof), "--model", "rnsp", "--dp",
                            repr(s["pressure_drop_Pa"]), "--out", str(out2)])
    assert r.exit_code == 0, r.output
    s2 = json.loads((out2 / "summary.json").read_text())
    assert s2["flow_rate_m3_s"] == pytest.approx(8e-4, rel=1e-10)


def test_cli_two_wall_profile_gives_the_gap_result(tmp_path: Path) -> None:
    """Only the gap matters (Prandtl transposition for RNS/P; areas for Bernoulli)."""
    gap, walls = write_bump(tmp_path), write_bump(tmp_path, walls=True, name="w.csv")
    for model in ("rnsp", "bernoulli"):
        res = []
        for prof in (gap, walls):
            out = tmp_path / f"{model}-{prof.stem}"
            r = runner.invoke(app, ["fluid", str(prof), "--model", model, "--dp", "600",
                                    "--out", str(out)])
            assert r.exit_code == 0, r.output
            res.append(json.loads((out / "summary.json").read_text()))
        assert res[1]["flow_rate_m3_s"] == pytest.approx(res[0]["flow_rate_m3_s"], rel=1e-9)
    with (tmp_path / "rnsp-w" / "profile.csv").open() as fh:
        header = next(csv.reader(fh))
    assert header == ["x_m", "h_m", "p_Pa", "tau_lower_Pa", "tau_upper_Pa", "y_lower_m",
                      "y_upper_m"]


def test_cli_bernoulli_with_flow_rate(tmp_path: Path) -> None:
    prof = write_bump(tmp_path)
    out = tmp_path / "b"
    r = runner.invoke(app, ["fluid", str(prof), "--flow-rate", "9e-4", "--viscous-loss",
                            "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["flow_rate_m3_s"] == pytest.approx(9e-4, rel=1e-12)
    assert s["wall_shear_max_Pa"] is None and s["flare_active"] is None
    with (out / "profile.csv").open() as fh:
        assert next(csv.reader(fh)) == ["x_m", "h_m", "p_Pa"]


@pytest.mark.parametrize("args, needles, code", [
    (["--dp", "600", "--flow-rate", "1e-3"], ["--dp", "--flow-rate"], 2),
    (["--flow-rate", "-1e-3"], ["--flow-rate"], 2),
    (["--model", "rnsp", "--start-ratio", "1.0"], ["--start-ratio"], 2),
    (["--model", "rnsp", "--n-eta", "2"], ["--n-eta"], 2),
    (["--model", "rnsp", "--downstream", "recovery"], ["RNS/P solve failed"], 3),
])
def test_cli_bad_option_combinations(tmp_path: Path, args: list[str], needles: list[str],
                                     code: int) -> None:
    prof = write_bump(tmp_path)
    out = tmp_path / "out"
    r = runner.invoke(app, ["fluid", str(prof), *args, "--out", str(out)])
    assert r.exit_code == code, r.output
    for needle in needles:
        assert needle in r.output, r.output
    assert not out.exists()


@pytest.mark.parametrize("text, needle", [
    ("x_m,y_lower_m,y_upper_m\n0,0,1e-3\n1,0,1e-3,4\n2,0,1e-3\n", "3 columns"),
    ("x_m,y_lower_m,y_upper_m\n0,0,1e-3\n1,2e-3,1e-3\n2,0,1e-3\n", "gap y_upper_m - y_lower_m"),
    ("x_m,y_lower_m,y_upper_m\n0,0,1e-3\n1,x,1e-3\n2,0,1e-3\n", "line 3"),
    ("x_m,y_upper_m,y_lower_m\n0,1e-3,0\n1,1e-3,0\n2,1e-3,0\n", "header"),
])
def test_malformed_two_wall_profile_is_rejected(tmp_path: Path, text: str, needle: str) -> None:
    prof = tmp_path / "p.csv"
    prof.write_text(text)
    r = runner.invoke(app, ["fluid", str(prof), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and needle in r.output, r.output


def test_cli_run_with_rnsp_writes_shear_outputs(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text('[mesh]\nsize_min_m = 4e-4\nsize_max_m = 2e-3\n[fluid]\nmodel = "rnsp"\n')
    out = tmp_path / "run"
    r = runner.invoke(app, ["run", str(cfg), "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["fluid_model"] == "rnsp" and s["converged"] is True
    assert s["reattachment_x_m"] is None and s["flare_active"] is False
    assert s["wall_shear_max_Pa"] == pytest.approx(10.3, rel=0.03)
    assert s["config"]["fluid"]["rnsp_start_ratio"] == 5.0
    with (out / "profile.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0])[-2:] == ["tau_lower_Pa", "tau_upper_Pa"]
    tau = np.array([float(r["tau_lower_Pa"]) for r in rows])
    assert np.all(np.isfinite(tau)) and tau.max() == pytest.approx(s["wall_shear_max_Pa"],
                                                                    rel=0.02)
    assert (out / "wall_shear.png").is_file()


def test_config_rejects_bad_rnsp_parameters() -> None:
    for key, value in (("rnsp_start_ratio", 1.0), ("rnsp_n_eta", 4), ("rnsp_downstream", "x"),
                       ("rnsp_pressure_tolerance", 1.0)):
        with pytest.raises(af.ConfigError, match=f"fluid.{key}"):
            config_from_dict({"fluid": {"model": "rnsp", key: value}})
    assert "rnsp_start_ratio = 5.0" in example_toml()
    assert math.isclose(config_from_dict({"fluid": {"model": "rnsp"}}).fluid.rnsp_n_x, 400)
