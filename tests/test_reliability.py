"""Never lose a user's file, never pass off a wrong answer: output safety, input guards and the
exit status of every command (0 done, 2 bad input, 3 failed solve, 4 some points failed).

The exit status is the point of most of these, so they run the installed command line in a
subprocess (``python -m airwayfsi``), as a user or a script would.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import airwayfsi as af
from airwayfsi.cli import app
from airwayfsi.config import config_from_dict
from airwayfsi.coupling import sweep
from airwayfsi.fluid import Bernoulli, Channel, FluidSolution
from airwayfsi.io import MARKER, remove_stale_temporaries

runner = CliRunner()
COARSE = '[mesh]\nsize_min_m = 4e-4\nsize_max_m = 2e-3\n'


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """``airwayfsi ARGS`` in a subprocess (its own process: exit status as a shell sees it)."""
    env = {**os.environ, "COLUMNS": "200"}
    return subprocess.run([sys.executable, "-m", "airwayfsi", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=600)


@pytest.fixture()
def case_file(tmp_path: Path) -> Path:
    p = tmp_path / "case.toml"
    p.write_text(COARSE)
    return p


# --------------------------------------------------------------------------- output safety


def test_out_holding_the_input_is_refused_and_nothing_is_lost(tmp_path: Path) -> None:
    d = tmp_path / "d"
    d.mkdir()
    case = d / "case.toml"
    case.write_text(COARSE)
    (d / "data.csv").write_text("x\n")
    for extra in ([], ["--force"]):
        r = cli("run", str(case), "--out", str(d), *extra)
        assert r.returncode == 2, r.stderr
        assert "holds the input" in r.stderr
        assert case.read_text() == COARSE and (d / "data.csv").read_text() == "x\n"


def test_out_that_is_a_file_is_refused(tmp_path: Path, case_file: Path) -> None:
    target = tmp_path / "result"
    target.write_text("mine\n")
    r = cli("run", str(case_file), "--out", str(target), "--force")
    assert r.returncode == 2 and "is a file" in r.stderr
    assert target.read_text() == "mine\n"


def test_foreign_directory_needs_force_and_a_result_is_replaced(tmp_path: Path,
                                                                case_file: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("keep\n")
    r = runner.invoke(app, ["run", str(case_file), "--out", str(out)])
    assert r.exit_code == 2 and "did not write" in r.output
    assert (out / "notes.txt").read_text() == "keep\n"
    r = runner.invoke(app, ["run", str(case_file), "--out", str(out), "--force"])
    assert r.exit_code == 0, r.output
    assert (out / MARKER).is_file() and not (out / "notes.txt").exists()
    r = runner.invoke(app, ["run", str(case_file), "--out", str(out)])  # an earlier result
    assert r.exit_code == 0, r.output
    empty = tmp_path / "empty"
    empty.mkdir()
    r = runner.invoke(app, ["fluid", str(_bump_csv(tmp_path)), "--out", str(empty)])
    assert r.exit_code == 0, r.output


def test_unwritable_output_is_refused_before_computing(tmp_path: Path, case_file: Path) -> None:
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    r = cli("sweep", str(case_file), "--out", str(blocker / "sub"))
    assert r.returncode == 2 and "is a file" in r.stderr
    assert "meshing" not in r.stdout + r.stderr and "sweep" not in r.stdout  # nothing ran


def test_result_directories_honour_the_umask(tmp_path: Path, case_file: Path) -> None:
    out = tmp_path / "out"
    old = os.umask(0o022)
    try:
        r = runner.invoke(app, ["run", str(case_file), "--out", str(out)])
    finally:
        os.umask(old)
    assert r.exit_code == 0, r.output
    assert out.stat().st_mode & 0o777 == 0o755
    assert (out / "summary.json").stat().st_mode & 0o777 == 0o644


def test_stale_temporaries_of_a_killed_run_are_removed(tmp_path: Path, case_file: Path) -> None:
    out = tmp_path / "out"
    dead = 2**22 + 12345  # above the default pid_max: no such process
    stale = tmp_path / f".out.{dead}.abc123.tmp"
    stale.mkdir()
    (stale / MARKER).write_text("airwayfsi 0 result directory\n")
    (stale / "profile.csv").write_text("partial")
    foreign = tmp_path / f".out.{dead}.zzz.tmp"  # no marker: not ours, never touched
    foreign.mkdir()
    r = runner.invoke(app, ["run", str(case_file), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert not stale.exists() and foreign.exists()
    assert remove_stale_temporaries(out) == []


def test_init_replaces_only_a_case_file(tmp_path: Path) -> None:
    d = tmp_path / "dir"
    d.mkdir()
    (d / "keep").write_text("k")
    r = cli("init", "invitro", "--out", str(d), "--force")
    assert r.returncode == 2 and "is a directory" in r.stderr and (d / "keep").exists()
    other = tmp_path / "notes.toml"
    other.write_text("title = 'mine'\n")
    r = runner.invoke(app, ["init", "invitro", "--out", str(other), "--force"])
    assert r.exit_code == 2 and "not written by airwayfsi init" in r.output
    assert other.read_text() == "title = 'mine'\n"
    ours = tmp_path / "case.toml"
    assert runner.invoke(app, ["init", "invitro", "--out", str(ours)]).exit_code == 0
    assert runner.invoke(app, ["init", "palate", "--out", str(ours), "--force"]).exit_code == 0
    assert 'case = "palate"' in ours.read_text()


# --------------------------------------------------------------------------- input guards


@pytest.mark.parametrize(("name", "command"), [("b.toml", "run"), ("b.csv", "fluid")])
def test_binary_inputs_exit_2_naming_the_file(tmp_path: Path, name: str, command: str) -> None:
    bad = tmp_path / name
    bad.write_bytes(b"\xff\xfe\x00binary")
    r = cli(command, str(bad), "--out", str(tmp_path / "out"))
    assert r.returncode == 2, r.stderr
    assert "not UTF-8" in r.stderr and name in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "out").exists()


@pytest.mark.parametrize(("toml", "field"), [
    ("[fluid]\nviscous_loss = 1\n", "fluid.viscous_loss"),
    ("[study]\npoints = \"4\"\n", "study.points"),
    ("[coupling]\ntolerance_displacement = 0.9\n", "coupling.tolerance_displacement"),
    ("[fluid]\npressure_drop_Pa = 1e5\n", "allow_high_mach"),
    ("[palate]\ngap_m = 9e-3\n", "[palate]"),
])
def test_bad_values_and_types_exit_2(tmp_path: Path, toml: str, field: str) -> None:
    p = tmp_path / "c.toml"
    p.write_text(toml)
    r = runner.invoke(app, ["run", str(p), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and field in r.output, r.output
    assert not (tmp_path / "o").exists()


def test_high_mach_is_accepted_when_asked_for() -> None:
    cfg = config_from_dict({"fluid": {"pressure_drop_Pa": 1e4, "allow_high_mach": True}})
    assert cfg.fluid.pressure_drop_Pa == 1e4
    with pytest.raises(af.ConfigError, match="Mach 0.38"):
        config_from_dict({"fluid": {"pressure_drop_Pa": 1e4}})
    with pytest.raises(af.ConfigError, match="study.pressure_drop_max_Pa"):  # a sweep's end
        config_from_dict({"study": {"pressure_drop_max_Pa": 2e4}})


def test_a_mesh_too_fine_is_refused_before_meshing(case_file: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    def no_meshing(*args: object, **kwargs: object) -> None:
        raise AssertionError("gmsh was called")

    monkeypatch.setattr("airwayfsi.cases.invitro.mesh_invitro", no_meshing)
    r = runner.invoke(app, ["run", str(case_file), "--set", "mesh.size_min_m=1e-7",
                            "--set", "mesh.size_max_m=1e-7", "--out", str(case_file.parent / "o")])
    assert r.exit_code == 2 and "mesh.max_elements" in r.output, r.output


def test_repeated_vary_is_refused(case_file: Path) -> None:
    r = runner.invoke(app, ["study", str(case_file), "--vary", "geometry.gap_m=1e-3",
                            "--vary", "geometry.gap_m=1.1e-3", "--out",
                            str(case_file.parent / "o")])
    assert r.exit_code == 2 and "given twice" in r.output


def test_palate_inlet_narrower_than_the_jet_exits_2_naming_the_field(tmp_path: Path) -> None:
    p = tmp_path / "p.toml"
    p.write_text('case = "palate"\n[palate]\ninlet_height_m = 5e-3\n')
    r = cli("run", str(p), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "palate.inlet_height_m" in r.stderr, r.stderr


@pytest.mark.parametrize("model", ["bernoulli", "rnsp"])
def test_diverging_channel_is_bad_input_for_every_model(tmp_path: Path, model: str) -> None:
    x = np.linspace(0.0, 0.04, 41)
    prof = tmp_path / "diffuser.csv"
    prof.write_text("x_m,h_m\n" + "".join(f"{float(a)!r},{0.002 + 0.05 * float(a)!r}\n" for a in x))
    r = runner.invoke(app, ["fluid", str(prof), "--model", model, "--out",
                            str(tmp_path / "o")])
    assert r.exit_code == 2 and "narrowest section is its first station" in r.output, r.output


def test_messages_keep_square_brackets(tmp_path: Path) -> None:
    r = cli("run", str(tmp_path / "case[1].toml"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "case[1].toml" in r.stderr


# --------------------------------------------------------------------------- the operator cache


def test_a_cache_directory_that_is_a_file_warns_and_runs(tmp_path: Path,
                                                         case_file: Path) -> None:
    blocker = tmp_path / "cache-file"
    blocker.write_text("")
    out = tmp_path / "o"
    r = runner.invoke(app, ["run", str(case_file), "--set", f'coupling.cache_dir="{blocker}"',
                            "--set", 'coupling.operator="compliance"', "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "cannot be used" in r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["compliance_operator"]["source"] == "built (cache miss)"
    assert any("cannot be used" in w for w in s["warnings"])


def test_a_cache_entry_replaced_by_a_directory_is_rebuilt(tmp_path: Path) -> None:
    data = {**tomllike(COARSE), "coupling": {"operator": "compliance",
                                             "cache_dir": str(tmp_path)}}
    first = af.build_case(config_from_dict(data))
    assert first.compliance_source == "built (cache miss)"
    entry = next(tmp_path.glob("compliance-*.npz"))
    entry.unlink()
    entry.mkdir()
    second = af.build_case(config_from_dict(data))
    assert second.compliance_source.startswith("built (corrupted")
    assert np.array_equal(second.wall.compliance, first.wall.compliance)
    assert second.warnings and "cannot be used" in second.warnings[0]
    third = af.build_case(config_from_dict({**data, "coupling": {
        "operator": "compliance", "cache_dir": str(tmp_path / "fresh")}}))
    fourth = af.build_case(config_from_dict({**data, "coupling": {
        "operator": "compliance", "cache_dir": str(tmp_path / "fresh")}}))
    assert third.compliance_source == "built (cache miss)"
    assert fourth.compliance_source == "cache hit"


def tomllike(text: str) -> dict[str, dict[str, float]]:
    import tomllib

    return tomllib.loads(text)


# --------------------------------------------------------------------------- exit statuses


def test_sweep_exit_status_counts_the_failed_points(tmp_path: Path, case_file: Path) -> None:
    # E = 500 Pa: open at 10 and 107 Pa, not converged at 203 Pa, the gap driven to zero at
    # 300 Pa and above (safe iterations: no overshooting iterate is taken for closure)
    soft = ["--set", "material.youngs_modulus_Pa=5e2", "--set", 'wall.geometry="linearised"']
    some = cli("sweep", str(case_file), *soft, "--dp-min", "10", "--dp-max", "300",
               "--points", "4", "--out", str(tmp_path / "some"))
    assert some.returncode == 4, some.stdout + some.stderr
    curve = (tmp_path / "some" / "curve.csv").read_text().splitlines()
    assert len(curve) == 5 and curve[-1].endswith("closure")  # everything still written
    none = cli("sweep", str(case_file), *soft, "--dp-min", "400", "--dp-max", "600",
               "--points", "2", "--out", str(tmp_path / "none"))
    assert none.returncode == 3 and (tmp_path / "none" / "curve.csv").is_file()
    ok = cli("sweep", str(case_file), "--points", "3", "--out", str(tmp_path / "ok"))
    assert ok.returncode == 0, ok.stderr


def test_failed_solve_exits_3(tmp_path: Path, case_file: Path) -> None:
    r = cli("run", str(case_file), "--set", "coupling.max_iterations=1", "--out",
            str(tmp_path / "o"))
    assert r.returncode == 3 and "not-converged" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "o").exists()


def test_sweep_message_names_the_point_and_the_failing_sub_step() -> None:
    """A fluid model that fails above 450 Pa: the point at 600 Pa is retried from 300 Pa in 2,
    then (from 450 Pa) in 4 and 8 sub-steps; the message names 600 Pa and the last sub-step."""

    class Fragile(Bernoulli):
        def solve(self, channel: Channel, pressure_drop_Pa: float,
                  outlet_pressure_Pa: float = 0.0) -> FluidSolution:
            if pressure_drop_Pa > 450.0 and channel.h_m.min() < 0.5:  # the deformed channel
                raise ValueError("too fast")
            return super().solve(channel, pressure_drop_Pa, outlet_pressure_Pa)

    x = np.linspace(-1.0, 1.0, 41)
    wall = af.WinklerWall(x, 1.0 - 0.5 * np.exp(-x**2 / 0.1), 1e5, 1.0, 2.0)
    res = sweep(wall, Fragile(), [0.0, 300.0, 600.0])
    last = res.points[-1]
    assert [p.outcome for p in res.points] == ["converged", "converged", "fluid-failed"]
    assert last.message.startswith("at Δp = 600 Pa, after retrying in up to 8 sub-steps from "
                                   "450 Pa: sub-step 1 of 8 (Δp = 468.75 Pa) failed")


# --------------------------------------------------------------------------- fine meshes


def test_small_curved_elements_far_from_the_origin_get_a_facet_basis() -> None:
    """scikit-fem's inverse mapping needs |Δ| < 1e-12 in the reference element, which
    round-off (ε·|x|/h per point) forbids for h ≈ 5 µm at |x| = 25 mm; the solid's facet
    basis works."""
    import skfem

    from airwayfsi.solid import ElasticMaterial, LinearElasticSolid

    base = skfem.MeshTri2.init_circle(1)  # curved P2 disk of radius 1, 16 triangles
    mesh = skfem.MeshTri2(base.doflocs * 1e-5 + np.array([[0.0], [0.025]]), base.t)
    mesh = mesh.with_boundaries({"all": lambda p: np.ones(p.shape[1], dtype=bool)})
    with pytest.raises(Exception, match="Newton iteration didn't converge"):
        skfem.FacetBasis(mesh, skfem.ElementVector(skfem.ElementTriP2()),
                         facets=mesh.boundaries["all"], intorder=6)
    solid = LinearElasticSolid(mesh, ElasticMaterial(1e4, 0.3), clamped=[], lazy=True)
    fb = solid.facet_basis(mesh.boundaries["all"])
    length = float(np.sum(fb.dx))
    assert length == pytest.approx(2 * np.pi * 1e-5, rel=1e-3)


@pytest.mark.slow
def test_the_fine_mesh_of_the_report_runs(tmp_path: Path, case_file: Path) -> None:
    """size_min 25 µm, size_max 0.2 mm (≈ 1.2e5 triangles): a traceback before the fix."""
    r = cli("run", str(case_file), "--set", "mesh.size_min_m=2.5e-5", "--set",
            "mesh.size_max_m=2e-4", "--out", str(tmp_path / "fine"))
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "fine" / "summary.json").read_text())
    assert s["converged"] and s["mesh"]["elements"] > 1e5
    assert s["constriction_height_m"] == pytest.approx(1.0979465e-3, rel=2e-6)


def _bump_csv(tmp: Path) -> Path:
    x = np.linspace(-0.01, 0.03, 41)
    h = 0.005 * (1 - 0.5 * np.exp(-((x - 0.005) / 0.005) ** 2))
    p = tmp / "bump.csv"
    p.write_text("x_m,h_m\n" + "".join(f"{float(a)!r},{float(b)!r}\n"
                                        for a, b in zip(x, h, strict=True)))
    return p


def test_a_read_only_cache_warns_and_runs(monkeypatch: pytest.MonkeyPatch,
                                          tmp_path: Path) -> None:
    """As root a directory is never read-only to the process, so the store's failure is
    simulated: a PermissionError from the cache gives a warning and a run without the cache."""
    from airwayfsi.cache import OperatorCache

    def refuse(self: OperatorCache, key: str, matrix: np.ndarray) -> Path:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(OperatorCache, "store", refuse)
    case = af.build_case(config_from_dict({**tomllike(COARSE), "coupling": {
        "operator": "compliance", "cache_dir": str(tmp_path)}}))
    assert case.compliance_source == "built (cache miss)" and case.cache is None
    assert "Permission denied" in case.warnings[0]
    assert case.solve().converged
