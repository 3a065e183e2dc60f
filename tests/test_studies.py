"""Parameter studies, serial and on a local Dask cluster, through the API and the CLI."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from airwayfsi.cli import app
from airwayfsi.config import config_from_dict
from airwayfsi.studies import grid_points, parameter_study

BASE = config_from_dict({"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}})
GRID = {"material.youngs_modulus_Pa": [3e2, 5e4, 8e5], "geometry.gap_m": [0.8e-3, 1.1e-3]}


def test_grid_order_and_validation() -> None:
    pts = grid_points({"a.x": [1, 2], "b.y": [3, 4, 5]})
    assert len(pts) == 6 and pts[0] == {"a.x": 1, "b.y": 3} and pts[1] == {"a.x": 1, "b.y": 4}
    with pytest.raises(ValueError, match="dotted"):
        grid_points({"youngs": [1]})
    with pytest.raises(ValueError, match="no values"):
        grid_points({"a.x": []})


def test_serial_and_dask_give_the_same_points() -> None:
    serial = parameter_study(BASE, GRID, workers=1)
    dask = parameter_study(BASE, GRID, workers=2)
    assert dask.scheduler.startswith("dask")
    for a, b in zip(serial.points, dask.points, strict=True):
        assert a.parameters == b.parameters and a.outcome == b.outcome
        if a.outcome == "converged":
            assert a.results["constriction_height_m"] == b.results["constriction_height_m"]
    outcomes = [p.outcome for p in serial.points]
    # at E = 300 Pa the iterations drive the gap to zero at 600 Pa: recorded, the study goes on
    assert outcomes[:2] == ["closure", "closure"] and outcomes[2:] == ["converged"] * 4
    ratio = np.array(serial.columns()["constriction_height_ratio"][2:])
    assert np.all(ratio < 1) and ratio[0] < ratio[2]  # softer narrows more


def test_cli_study(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[mesh]\nsize_min_m = 4e-4\nsize_max_m = 2e-3\n")
    out = tmp_path / "study"
    runner = CliRunner()
    r = runner.invoke(app, ["study", str(cfg), "--vary", "material.youngs_modulus_Pa=5e4,8e5",
                            "--vary", "fluid.separation_coefficient=1.05,1.2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader((out / "study.csv").open()))
    assert len(rows) == 4 and all(row["outcome"] == "converged" for row in rows)
    assert json.loads((out / "summary.json").read_text())["converged_points"] == 4
    bad = runner.invoke(app, ["study", str(cfg), "--vary", "material.poisson_ratio=0.3,0.5",
                              "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 2 and "poisson_ratio" in bad.output
    assert not (tmp_path / "bad").exists()
