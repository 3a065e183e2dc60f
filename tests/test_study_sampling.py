"""Sampled studies (Latin hypercube, Sobol) and the labelled result (xarray, netCDF)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from airwayfsi.cli import app
from airwayfsi.studies import Distribution, sample_points

runner = CliRunner()
E = Distribution("loguniform", 2e4, 8e5)
GAP = Distribution("uniform", 0.8e-3, 1.2e-3)


@pytest.mark.parametrize("method", ["lhs", "sobol"])
def test_samples_fill_every_stratum_once(method: str) -> None:
    """n = 8: each of the 8 equal-probability strata of every parameter holds one point (Latin
    hypercube by construction; a scrambled Sobol net of 2³ points likewise); seeded."""
    pts = sample_points({"material.youngs_modulus_Pa": E, "geometry.gap_m": GAP}, 8, method, 3)
    e = np.array([p["material.youngs_modulus_Pa"] for p in pts])
    g = np.array([p["geometry.gap_m"] for p in pts])
    u_e = (np.log(e) - np.log(2e4)) / (np.log(8e5) - np.log(2e4))
    u_g = (g - 0.8e-3) / 0.4e-3
    for u in (u_e, u_g):
        assert sorted(np.floor(8 * u).astype(int)) == list(range(8))
    assert pts == sample_points({"material.youngs_modulus_Pa": E, "geometry.gap_m": GAP}, 8,
                                method, 3)
    assert pts != sample_points({"material.youngs_modulus_Pa": E, "geometry.gap_m": GAP}, 8,
                                method, 4)


def test_normal_samples_have_their_moments() -> None:
    pts = sample_points({"fluid.separation_coefficient": Distribution("normal", 1.1, 0.02)},
                        512, "lhs", 0)
    c = np.array([p["fluid.separation_coefficient"] for p in pts])
    assert c.mean() == pytest.approx(1.1, abs=1e-3) and c.std() == pytest.approx(0.02, rel=0.02)


@pytest.mark.parametrize(("args", "match"), [
    (("uniform", 2.0, 1.0), "a < b"), (("loguniform", 0.0, 1.0), "a > 0"),
    (("normal", 1.0, 0.0), "sd > 0"), (("beta", 1.0, 2.0), "one of")])
def test_bad_distributions_say_why(args: tuple[str, float, float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Distribution(*args)


def test_a_sampled_study_writes_labelled_data(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[mesh]\nsize_min_m = 4e-4\nsize_max_m = 2e-3\n")
    out = tmp_path / "s"
    r = runner.invoke(app, ["study", str(cfg), "--vary",
                            "material.youngs_modulus_Pa=loguniform(2e4,8e5)", "--sample", "lhs",
                            "--samples", "3", "--seed", "7", "--out", str(out)])
    assert r.exit_code == 0, r.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["design"] == {"method": "lhs", "samples": 3, "seed": 7, "distributions": {
        "material.youngs_modulus_Pa": "loguniform(20000, 800000)"}}
    with xr.open_dataset(out / "study.nc", engine="scipy") as ds:
        assert ds.sizes["point"] == 3
        assert ds["constriction_height_m"].attrs["units"] == "m"
        assert ds["flow_rate_m3_s"].attrs["units"] == "m3/s"
        assert json.loads(ds.attrs["design"])["seed"] == 7
        assert json.loads(ds.attrs["config"])["case"] == "invitro"
        commit = ds.attrs["commit"]  # this checkout's commit (a clone) or says why not
        assert len(commit.split("-")[0]) == 40 or commit.startswith("unknown")
        assert summary["commit"] == commit
        e = ds["material.youngs_modulus_Pa"].values
        h = ds["constriction_height_ratio"].values
    drawn = sample_points({"material.youngs_modulus_Pa": E}, 3, "lhs", 7)
    np.testing.assert_allclose(e, [p["material.youngs_modulus_Pa"] for p in drawn], rtol=1e-15)
    order = np.argsort(e)
    assert np.all(np.diff(h[order]) > 0)  # stiffer narrows less


@pytest.mark.parametrize(("extra", "match"), [
    (["--vary", "material.youngs_modulus_Pa=uniform(1e4,2e4)"], "add --sample"),
    (["--vary", "material.youngs_modulus_Pa=1e4,2e4", "--sample", "lhs"], "distribution"),
    (["--vary", "material.youngs_modulus_Pa=uniform(2e4,1e4)", "--sample", "lhs"], "a < b"),
    (["--vary", "material.youngs_modulus_Pa=uniform(1e4,2e4)", "--sample", "grid"],
     "'lhs' or 'sobol'"),
])
def test_bad_sampling_arguments_are_refused(tmp_path: Path, extra: list[str], match: str) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("")
    r = runner.invoke(app, ["study", str(cfg), *extra, "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and match in r.output, r.output
    assert not (tmp_path / "o").exists()
