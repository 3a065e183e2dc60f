"""A study stores every finished point as it completes and resumes without losing or repeating
one (``io/journal.py``, ``studies.parameter_study(done=...)``, ``airwayfsi study --resume``)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from airwayfsi.cli import app
from airwayfsi.config import config_from_dict
from airwayfsi.errors import OutputError
from airwayfsi.io.journal import StudyJournal, journal_path
from airwayfsi.studies import StudyPoint, parameter_study
from airwayfsi.studies import grid as grid_module

BASE = config_from_dict({"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}})
GRID = {"material.youngs_modulus_Pa": [5e4, 2e5, 8e5]}
runner = CliRunner()


def test_a_resumed_study_runs_only_the_missing_points(monkeypatch: pytest.MonkeyPatch) -> None:
    full = parameter_study(BASE, GRID)
    calls: list[int] = []
    real = grid_module.run_point

    def counting(data: dict, params: dict, index: int) -> StudyPoint:  # type: ignore[type-arg]
        calls.append(index)
        return real(data, params, index)

    monkeypatch.setattr(grid_module, "run_point", counting)
    done = [StudyPoint.from_dict(json.loads(json.dumps(full.points[i].to_dict())))
            for i in (0, 2)]
    resumed = parameter_study(BASE, GRID, done=done)
    assert calls == [1]
    assert [p.index for p in resumed.points] == [0, 1, 2]
    for a, b in zip(full.points, resumed.points, strict=True):
        assert a.results["constriction_height_m"] == b.results["constriction_height_m"]
    with pytest.raises(ValueError, match="not point 1 of this grid"):
        parameter_study(BASE, GRID, done=[StudyPoint(1, {"material.youngs_modulus_Pa": 1.0},
                                                     "converged", "", {})])


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return [{k: v for k, v in r.items() if k != "seconds"} for r in csv.DictReader(fh)]


def test_the_command_line_resumes_a_killed_study(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[mesh]\nsize_min_m = 4e-4\nsize_max_m = 2e-3\n")
    vary = ["--vary", "material.youngs_modulus_Pa=5e4,2e5,8e5"]
    full = tmp_path / "full"
    r = runner.invoke(app, ["study", str(cfg), *vary, "--out", str(full)])
    assert r.exit_code == 0, r.output
    assert not journal_path(full).exists()  # removed once the results are written
    # a study killed after two points: its journal holds the signature and those two points
    out = tmp_path / "killed"
    resolved = config_from_dict({"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}})
    grid = {"material.youngs_modulus_Pa": [5e4, 2e5, 8e5]}
    journal = StudyJournal(journal_path(out), grid, resolved.model_dump(), resume=False)
    first = parameter_study(resolved, grid)
    for p in first.points[:2]:
        journal.append(p.to_dict())
    with journal_path(out).open("a") as fh:
        fh.write('{"index": 2, "parame')  # a line cut short by the kill
    r = runner.invoke(app, ["study", str(cfg), *vary, "--out", str(out)])
    assert r.exit_code == 2 and "--resume" in r.output  # never silently restarted
    r = runner.invoke(app, ["study", str(cfg), *vary, "--out", str(out), "--resume"])
    assert r.exit_code == 0, r.output
    assert "resumed: 2 points from the journal, 1 run now" in r.output
    assert json.loads((out / "summary.json").read_text())["resumed_points"] == 2
    assert _rows(out / "study.csv") == _rows(full / "study.csv")
    assert not journal_path(out).exists()


def test_a_journal_of_another_study_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "o"
    StudyJournal(journal_path(out), {"a.b": [1]}, BASE.model_dump(), resume=False)
    with pytest.raises(OutputError, match="another study"):
        StudyJournal(journal_path(out), {"a.b": [2]}, BASE.model_dump(), resume=True)
    with pytest.raises(OutputError, match="no journal"):
        StudyJournal(journal_path(tmp_path / "none"), {"a.b": [1]}, {}, resume=True)
    foreign = journal_path(tmp_path / "f")
    foreign.write_text("not a journal\n")
    with pytest.raises(OutputError, match="not a study journal"):
        StudyJournal(foreign, {"a.b": [1]}, {}, resume=True)
    assert foreign.read_text() == "not a journal\n"  # never replaced
    # a journal next to a result directory whose parents do not exist yet
    deep = journal_path(tmp_path / "a" / "b" / "study")
    StudyJournal(deep, {"a.b": [1]}, {}, resume=False)
    assert deep.is_file() and [p.name for p in deep.parent.iterdir()] == [deep.name]


def test_an_existing_dask_cluster_is_used_through_its_address() -> None:
    """What `dask scheduler` + `dask worker` give: a scheduler address. Same numbers as
    serially."""
    from distributed import LocalCluster

    serial = parameter_study(BASE, GRID)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        remote = parameter_study(BASE, GRID, scheduler=cluster.scheduler_address)
    assert remote.scheduler == f"dask ({cluster.scheduler_address})"
    for a, b in zip(serial.points, remote.points, strict=True):
        assert a.results["constriction_height_m"] == b.results["constriction_height_m"]
