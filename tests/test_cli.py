"""The command line end to end on tiny cases, and its handling of bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from airwayfsi.cli import app

runner = CliRunner()

COARSE_TOML = """
[mesh]
size_min_m = 4e-4
size_max_m = 2e-3
"""


def write(tmp: Path, name: str, text: str) -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def test_init_writes_a_valid_commented_config(tmp_path: Path) -> None:
    out = tmp_path / "invitro.toml"
    r = runner.invoke(app, ["init", "invitro", "--out", str(out)])
    assert r.exit_code == 0, r.output
    text = out.read_text()
    assert "youngs_modulus_Pa = 800000.0" in text and "# " in text
    r = runner.invoke(app, ["init", "invitro", "--out", str(out)])
    assert r.exit_code == 2 and "exists" in r.output
    nested = tmp_path / "new" / "dir" / "palate.toml"  # as `make run` does on a fresh clone
    r = runner.invoke(app, ["init", "palate", "--out", str(nested)])
    assert r.exit_code == 0, r.output
    assert 'case = "palate"' in nested.read_text()


def test_run_writes_every_output(tmp_path: Path) -> None:
    cfg = write(tmp_path, "c.toml", COARSE_TOML)
    out = tmp_path / "run"
    r = runner.invoke(app, ["run", str(cfg), "--out", str(out)])
    assert r.exit_code == 0, r.output
    for name in ("summary.json", "profile.csv", "solid.vtu", "wall.png", "pressure.png",
                 "config.json"):
        assert (out / name).is_file(), name
    s = json.loads((out / "summary.json").read_text())
    for key in ("pressure_drop_Pa", "flow_rate_m3_s", "flow_rate_rigid_m3_s",
                "constriction_height_m", "constriction_height_rest_m", "constriction_x_m",
                "separation_x_m", "max_displacement_m", "converged", "iterations", "residuals",
                "fluid_model", "config", "airwayfsi_version"):
        assert key in s, key
    assert s["converged"] is True and s["pressure_drop_Pa"] == 600.0
    assert s["constriction_height_m"] < s["constriction_height_rest_m"] == pytest.approx(1.1e-3)
    assert s["config"]["material"]["youngs_modulus_Pa"] == 8e5
    with (out / "profile.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:4] == ["x_m", "h_rest_m", "h_m", "p_Pa"]
    import meshio

    m = meshio.read(out / "solid.vtu")
    assert "displacement_m" in m.point_data and m.cells[0].type == "triangle6"
    # nothing temporary left behind
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_sweep_writes_curve_and_figures(tmp_path: Path) -> None:
    cfg = write(tmp_path, "c.toml", COARSE_TOML)
    out = tmp_path / "sweep"
    r = runner.invoke(app, ["sweep", str(cfg), "--out", str(out), "--dp-min", "100",
                            "--dp-max", "900", "--points", "5"])
    assert r.exit_code == 0, r.output
    with (out / "curve.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["pressure_drop_Pa"]) for r in rows] == [100, 300, 500, 700, 900]
    assert list(rows[0]) == ["pressure_drop_Pa", "flow_rate_rigid_m3_s", "flow_rate_m3_s",
                             "constriction_height_m", "constriction_height_ratio",
                             "normalised_slope", "iterations", "converged", "outcome"]
    ratio = np.array([float(r["constriction_height_ratio"]) for r in rows])
    assert np.all(np.diff(ratio) < 0)  # narrows as Δp grows
    assert (out / "constriction_height.png").is_file() and (out / "flow_rate.png").is_file()


def test_fluid_on_a_profile(tmp_path: Path) -> None:
    x = np.linspace(-0.01, 0.01, 201)
    h = 1.1e-3 + 8 * x**2
    lines = ["x_m,h_m"] + [f"{a:.17g},{b:.17g}" for a, b in zip(x, h, strict=True)]
    prof = write(tmp_path, "p.csv", "\n".join(lines) + "\n")
    out = tmp_path / "fluid"
    r = runner.invoke(app, ["fluid", str(prof), "--model", "bernoulli", "--dp", "600",
                            "--width", "0.025", "--c", "1.05", "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    a_s, a0 = 1.05 * 0.025 * 1.1e-3, 0.025 * h[0]
    phi = a_s * np.sqrt(2 * 600 / (1.2 * (1 - (a_s / a0) ** 2)))
    assert s["flow_rate_m3_s"] == pytest.approx(phi, rel=1e-12)
    assert s["separation_x_m"] == pytest.approx(np.sqrt(0.05 * 1.1e-3 / 8), abs=1e-4)
    with (out / "profile.csv").open() as fh:
        assert next(csv.reader(fh)) == ["x_m", "h_m", "p_Pa"]


@pytest.mark.parametrize("toml, field", [
    ("[material]\npoisson_ratio = 0.5\n", "material.poisson_ratio"),
    ("[material]\nyoungs_modulus_Pa = 0\n", "material.youngs_modulus_Pa"),
    ("[material]\nyoungs_modulus_Pa = -5\n", "material.youngs_modulus_Pa"),
    ("[geometry]\ngap_m = 0\n", "geometry.gap_m"),
    ("[geometry]\nradius_m = -0.01\n", "geometry.radius_m"),
    ("[fluid]\nseparation_coefficient = 0.9\n", "fluid.separation_coefficient"),
    ("[fluid]\nviscosity = 1e-5\n", "fluid.viscosity"),
    ("[fluid]\npressure_drop_Pa = 'high'\n", "fluid.pressure_drop_Pa"),
    ("colour = 'red'\n", "colour"),
    ("[study]\npressure_drop_min_Pa = 500\npressure_drop_max_Pa = 100\n", "pressure_drop_min_Pa"),
    ("[material\n", "invalid TOML"),
])
def test_bad_config_exits_nonzero_naming_the_field(tmp_path: Path, toml: str, field: str) -> None:
    cfg = write(tmp_path, "bad.toml", toml)
    out = tmp_path / "out"
    for cmd in ("run", "sweep"):
        r = runner.invoke(app, [cmd, str(cfg), "--out", str(out)])
        assert r.exit_code == 2, r.output
        assert field in r.output
        assert not out.exists()


def test_bad_config_message_gives_the_allowed_range(tmp_path: Path) -> None:
    cfg = write(tmp_path, "bad.toml", "[material]\npoisson_ratio = 0.5\n")
    r = runner.invoke(app, ["run", str(cfg), "--out", str(tmp_path / "o")])
    assert "less than 0.5" in r.output


@pytest.mark.parametrize("text, needle", [
    ("x,h\n0,1\n1,1\n2,1\n", "header"),
    ("x_m,h_m\n0,1e-3\n1,abc\n2,1e-3\n", "line 3"),
    ("x_m,h_m\n0,1e-3\n1,-1e-3\n2,1e-3\n", "h_m must be > 0"),
    ("x_m,h_m\n0,1e-3\n0,1e-3\n2,1e-3\n", "strictly increasing"),
    ("x_m,h_m\n0,1e-3\n1,1e-3,5\n", "2 columns"),
    ("x_m,h_m\n0,1e-3\n", "at least 3"),
])
def test_malformed_profile_is_rejected(tmp_path: Path, text: str, needle: str) -> None:
    prof = write(tmp_path, "p.csv", text)
    out = tmp_path / "out"
    r = runner.invoke(app, ["fluid", str(prof), "--out", str(out)])
    assert r.exit_code == 2 and needle in r.output, r.output
    assert not out.exists()


@pytest.mark.parametrize("args, needle", [
    (["--c", "0.5"], "--c"), (["--dp", "-1"], "--dp"), (["--rho", "0"], "--rho"),
    (["--width", "0"], "--width"),
])
def test_bad_fluid_options_name_the_option(tmp_path: Path, args: list[str], needle: str) -> None:
    prof = write(tmp_path, "p.csv", "x_m,h_m\n0,2e-3\n1,1e-3\n2,2e-3\n")
    out = tmp_path / "out"
    r = runner.invoke(app, ["fluid", str(prof), *args, "--out", str(out)])
    assert r.exit_code == 2 and needle in r.output, r.output
    assert not out.exists()


@pytest.mark.slow
def test_fluid_navier_stokes_reference_agrees_with_rnsp(tmp_path: Path) -> None:
    """The NS reference on a slender bump at Re = 40 through the CLI; RNS/P within 5 %
    (measured: Δp 1.633 Pa NS vs 1.664 Pa RNS/P, 1.8 %)."""
    h0 = 2e-3
    x = np.linspace(-10 * h0, 20 * h0, 301)
    yl = 0.5 * h0 * np.exp(-((x / (2.5 * h0)) ** 2))
    lines = ["x_m,y_lower_m,y_upper_m"] + [f"{a:.17g},{b:.17g},{h0:.17g}"
                                          for a, b in zip(x, yl, strict=True)]
    prof = write(tmp_path, "bump.csv", "\n".join(lines) + "\n")
    res = {}
    for model in ("navier-stokes", "rnsp"):
        out = tmp_path / model
        r = runner.invoke(app, ["fluid", str(prof), "--model", model, "--flow-rate", "1.5e-5",
                                "--width", "0.025", "--out", str(out)])
        assert r.exit_code == 0, r.output
        res[model] = json.loads((out / "summary.json").read_text())
        with (out / "profile.csv").open() as fh:
            assert "tau_lower_Pa" in next(csv.reader(fh))
    assert res["navier-stokes"]["pressure_drop_Pa"] == pytest.approx(
        res["rnsp"]["pressure_drop_Pa"], rel=0.05)


def test_sweep_with_continuation_writes_the_branch(tmp_path: Path) -> None:
    cfg = write(tmp_path, "c.toml", COARSE_TOML + "[material]\nyoungs_modulus_Pa = 5e3\n"
                "[wall]\ngeometry = \"linearised\"\n")
    out = tmp_path / "sweep"
    r = runner.invoke(app, ["sweep", str(cfg), "--out", str(out), "--dp-min", "100",
                            "--dp-max", "500", "--points", "5", "--continuation", "15"])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    cont = s["continuation"]
    assert cont["points"] == 16 and cont["folds"] == []
    # the soft tube's flow rate peaks on the continued branch (≈ 650 Pa, see ex02)
    assert 500 < cont["pressure_drop_at_max_flow_Pa"] < 900
    with (out / "branch.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    dp = [float(x["pressure_drop_Pa"]) for x in rows]
    assert dp[0] == pytest.approx(500.0) and dp[-1] > dp[0]


def test_summary_keys_have_one_meaning_each(tmp_path: Path) -> None:
    """max_displacement_m is the largest nodal |u| (the palate's small-deformation check finds
    the same), max_gap_change_m the largest |d| on the fluid grid: with the exact geometry the
    gap cannot change by more than the wall moves; with the first-order gap it exceeds |u|
    where the wall is steep (d = u_y − y′u_x)."""
    for geometry, more in (("exact", False), ("linearised", True)):
        cfg = write(tmp_path, "c.toml", COARSE_TOML + f'[wall]\ngeometry = "{geometry}"\n')
        r = runner.invoke(app, ["run", str(cfg), "--out", str(tmp_path / geometry)])
        assert r.exit_code == 0, r.output
        s = json.loads((tmp_path / geometry / "summary.json").read_text())
        assert (s["max_gap_change_m"] > s["max_displacement_m"]) is more
        assert s["max_gap_reduction_m"] <= s["max_gap_change_m"] and s["max_displacement_m"] > 0
    pal = write(tmp_path, "p.toml", 'case = "palate"\n')
    r = runner.invoke(app, ["run", str(pal), "--out", str(tmp_path / "pal")])
    assert r.exit_code == 0, r.output
    s = json.loads((tmp_path / "pal" / "summary.json").read_text())
    assert s["max_displacement_m"] == s["small_deformation"]["max_displacement_m"]
