"""The soft-palate case end to end: default velum, Table 1, the CLI, masks and bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import airwayfsi as af
from airwayfsi.cases import PalateCase
from airwayfsi.cli import app
from airwayfsi.config import config_from_dict
from airwayfsi.coupling.curved_wall import CurvedWall
from airwayfsi.coupling.exact_wall import ExactFEWall
from airwayfsi.geometry.palate import default_pharynx, default_velum
from airwayfsi.geometry.polygon import local_thickness, points_in_polygon
from airwayfsi.io.inputs import write_contour_csv

runner = CliRunner()


@pytest.fixture(scope="module")
def palate_case() -> PalateCase:
    case = af.build_case(config_from_dict({"case": "palate"}))
    assert isinstance(case, PalateCase)
    return case


def test_default_palate_narrows_at_table_1(palate_case: PalateCase) -> None:
    """Table 1 (Δp = 70 Pa, c = 1.2, E = 5e4 Pa, ν = 0.499, hc = 8.5 mm): the coupled
    Bernoulli solution converges, the constriction narrows (by ≈ 8 %) and the flow rate falls
    below the rigid one; the rest gap is hc to round-off."""
    cfg = palate_case.config
    assert (cfg.fluid.pressure_drop_Pa, cfg.fluid.separation_coefficient) == (70.0, 1.2)
    assert (cfg.material.youngs_modulus_Pa, cfg.material.poisson_ratio) == (5e4, 0.499)
    wall = palate_case.wall
    assert isinstance(wall, ExactFEWall)  # the default geometry
    rest = np.zeros(wall.state_size)
    assert wall.constriction(rest)[1] == pytest.approx(8.5e-3, rel=1e-12)  # the surface's
    assert np.min(wall.h_rest_m) == pytest.approx(8.5e-3, rel=1e-5)  # its nodes'
    assert np.all(np.diff(wall.x_m) > 0)
    sol = palate_case.solve()
    ratio = sol.constriction_height_m / sol.constriction_height_rest_m
    assert sol.converged and 0.85 < ratio < 0.97
    assert sol.fluid.flow_rate_m3_s < sol.rigid.flow_rate_m3_s
    report = palate_case.report(sol, palate_case.solid_state(sol))
    sd = report["small_deformation"]
    assert 0.5e-3 < sd["max_displacement_m"] < 3e-3
    assert 0 < sd["max_principal_strain"] < 0.1
    assert report["palate"]["gap_rest_m"] == pytest.approx(8.5e-3)


def test_load_operator_is_consistent(palate_case: PalateCase) -> None:
    """G·1 is the load of a unit pressure on the airway surface; p_ref on the other faces with
    p = p_ref on the airway (a uniform pressure on a nearly incompressible body clamped on one
    face) barely moves it."""
    wall = palate_case.first_order
    assert isinstance(wall, CurvedWall)
    n = wall.x_m.size
    ones = wall.load_operator @ np.ones(n)
    ref = palate_case.solid.pressure_load("airway", lambda x, y: np.ones_like(x))
    assert np.max(np.abs(ones - ref)) <= 1e-12 * np.max(np.abs(ref))
    uniform = palate_case.solid.solve(ones + wall.reference_load).displacement
    bending = palate_case.solid.solve(ones).displacement
    assert np.max(np.abs(uniform)) < 0.01 * np.max(np.abs(bending))


def test_curved_wall_reproduces_fewall_on_the_invitro_case() -> None:
    """Under a flat opposite wall the closest-point gap is the vertical gap: at the top of the
    cylinder CurvedWall and FEWall give the same rest gap and the same gap change."""
    coarse_case = af.build_case(config_from_dict({
        "mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}, "wall": {"geometry": "linearised"}}))
    fe = coarse_case.wall
    assert isinstance(fe, af.FEWall)
    r = coarse_case.config.geometry.radius_m
    h0 = coarse_case.geometry.channel_height_m
    flat = np.array([[-2 * r, 2 * r], [h0, h0]])
    cw = CurvedWall(coarse_case.solid, "wetted", flat, (-r, r), fe.width_m, fe.inlet_height_m)
    i_fe, i_cw = int(np.argmin(fe.h_rest_m)), int(np.argmin(cw.h_rest_m))
    assert cw.h_rest_m[i_cw] == pytest.approx(fe.h_rest_m[i_fe], rel=1e-12)
    p_fe = -np.exp(-(fe.x_m / 3e-3) ** 2) * 50
    p_cw = -np.exp(-(cw.curved.wall_points_m[0] / 3e-3) ** 2) * 50
    d_fe = fe.displacement(p_fe)[i_fe]
    d_cw = cw.displacement(p_cw)[i_cw]
    assert d_cw == pytest.approx(d_fe, rel=2e-3)


def test_expiration_reverses_the_channel() -> None:
    cfg = config_from_dict({"case": "palate", "palate": {"flow": "expiration"},
                            "mesh": {"size_min_m": 8e-4, "size_max_m": 1.5e-3}})
    case = af.build_case(cfg)
    assert isinstance(case, PalateCase) and isinstance(case.first_order, CurvedWall)
    root = case.geometry.contour.run_points("attached").mean(axis=1)
    pts = case.first_order.curved.wall_points_m
    assert np.allclose(case.wall.interface(np.zeros(case.wall.state_size))[0], pts)
    assert np.hypot(*(pts[:, 0] - root)) > np.hypot(*(pts[:, -1] - root))


def test_local_thickness_of_a_rectangle() -> None:
    t = np.linspace(0, 1, 41)
    rect = np.hstack([np.vstack([10 * t, 0 * t]), np.vstack([10 + 0 * t, 2 * t]),
                      np.vstack([10 - 10 * t, 2 + 0 * t]), np.vstack([0 * t, 2 - 2 * t])])
    _, keep = np.unique(rect, axis=1, return_index=True)
    rect = rect[:, np.sort(keep)] * 1e-3
    th = local_thickness(rect)
    mid = (rect[0] > 2e-3) & (rect[0] < 8e-3)
    assert np.allclose(th[mid], 2e-3, rtol=1e-9)


# --------------------------------------------------------------------------- command line


def test_cli_palate_run_writes_every_output(tmp_path: Path) -> None:
    cfg = tmp_path / "palate.toml"
    r = runner.invoke(app, ["init", "palate", "--out", str(cfg)])
    assert r.exit_code == 0, r.output
    assert 'case = "palate"' in cfg.read_text() and "[geometry]" not in cfg.read_text()
    out = tmp_path / "run"
    r = runner.invoke(app, ["run", str(cfg), "--out", str(out), "--set", "mesh.size_min_m=6e-4"])
    assert r.exit_code == 0, r.output
    for name in ("summary.json", "profile.csv", "solid.vtu", "wall.png", "pressure.png",
                 "config.json", "contour.csv", "channel.csv", "velum.png"):
        assert (out / name).is_file(), name
    s = json.loads((out / "summary.json").read_text())
    assert s["pressure_drop_Pa"] == 70.0 and s["converged"] is True
    assert s["constriction_height_m"] < s["constriction_height_rest_m"]
    assert s["constriction_height_rest_m"] == pytest.approx(8.5e-3)
    assert {"max_displacement_over_thickness", "max_principal_strain"} <= set(
        s["small_deformation"])
    for w in s["warnings"]:
        assert w.split(":")[0] in r.output
    with (out / "contour.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {row["boundary"] for row in rows} == {"attached", "airway", "other"}
    attached = [row for row in rows if row["boundary"] == "attached"]
    assert all(float(row["ux_m"]) == 0.0 for row in attached)


def test_cli_palate_sweep(tmp_path: Path) -> None:
    cfg = tmp_path / "p.toml"
    cfg.write_text('case = "palate"\n[mesh]\nsize_min_m = 8e-4\nsize_max_m = 1.5e-3\n')
    out = tmp_path / "sweep"
    r = runner.invoke(app, ["sweep", str(cfg), "--out", str(out), "--dp-max", "70",
                            "--points", "4"])
    assert r.exit_code == 0, r.output
    for name in ("curve.csv", "summary.json", "constriction_height.png", "flow_rate.png",
                 "velum.png"):
        assert (out / name).is_file(), name
    with (out / "curve.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    ratios = [float(row["constriction_height_ratio"]) for row in rows]
    assert ratios[0] == pytest.approx(1.0) and all(np.diff(ratios) < 0)
    assert "small_deformation" in json.loads((out / "summary.json").read_text())


def _palate_toml(tmp: Path, velum: Path, pharynx: Path, extra: str = "") -> Path:
    p = tmp / "case.toml"
    p.write_text(f'case = "palate"\n[palate]\nsource = "polyline"\nvelum_file = "{velum.name}"\n'
                 f'pharynx_file = "{pharynx.name}"\n{extra}\n'
                 "[mesh]\nsize_min_m = 8e-4\nsize_max_m = 1.5e-3\n")
    return p


@pytest.mark.parametrize("problem", ["open", "self-intersecting", "no attachment", "crossing",
                                     "empty mask", "two objects"])
def test_cli_bad_geometry_exits_2_and_writes_nothing(tmp_path: Path, problem: str) -> None:
    import matplotlib.image as mpimg

    velum, pharynx = tmp_path / "velum.csv", tmp_path / "pharynx.csv"
    write_contour_csv(velum, default_velum())
    wall = default_pharynx()
    lines = velum.read_text().splitlines()
    data = [ln for ln in lines if ln and not ln.startswith("#")]
    extra = ""
    if problem == "open":
        velum.write_text("\n".join(data[:-1]) + "\n")
    elif problem == "self-intersecting":
        rows = [r.split(",") for r in data[1:]]
        rows[5][:2], rows[60][:2] = rows[60][:2], rows[5][:2]  # swap two vertices, not labels
        velum.write_text("\n".join([data[0], *(",".join(r) for r in rows)]) + "\n")
    elif problem == "no attachment":
        velum.write_text("\n".join(data).replace("attached", "other") + "\n")
    elif problem == "crossing":
        wall = wall + np.array([[-0.012], [0.0]])
    elif problem in ("empty mask", "two objects"):
        img = np.zeros((40, 60))
        if problem == "two objects":
            img[5:15, 5:15] = img[25:35, 30:50] = 1.0
        mpimg.imsave(tmp_path / "mask.png", img, cmap="gray", vmin=0, vmax=1)
        extra = ('source = "mask"\nvelum_file = "mask.png"\npixel_size_mm = 0.5\n'
                 "attachment_points_mm = [[1, 1], [2, 2]]\n")
    lines_p = ["x_mm,y_mm"] + [f"{x * 1e3:.6f},{y * 1e3:.6f}" for x, y in wall.T]
    pharynx.write_text("\n".join(lines_p) + "\n")
    cfg = _palate_toml(tmp_path, velum, pharynx)
    if extra:
        text = cfg.read_text().replace('source = "polyline"\nvelum_file = "velum.csv"\n', extra)
        cfg.write_text(text)
    out = tmp_path / "out"
    r = runner.invoke(app, ["run", str(cfg), "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert "error" in r.output
    assert not out.exists()
    expected = {"open": "open", "self-intersecting": "intersects itself",
                "no attachment": "attached", "crossing": "crosses",
                "empty mask": "no velum pixels", "two objects": "separate objects"}[problem]
    assert expected in r.output.replace("\n", " ")


def test_mask_of_the_default_velum_gives_the_same_narrowing(tmp_path: Path) -> None:
    """The default velum rasterised at 0.1 mm per pixel with the hard palate as a grey band,
    extracted, smoothed and meshed: the narrowing at Table 1 matches the polyline's within
    2.5 % of the narrowing (measured 2.1 % on this mesh, 1.9 % on one twice as fine: the
    pixel contour's own error, not the mesh's)."""
    import matplotlib.image as mpimg

    v = default_velum()
    a = 0.1e-3
    x0, y0 = v.points_m.min(axis=1) - 3e-3
    nx, ny = (np.ptp(v.points_m, axis=1) / a).astype(int) + 60
    cols, rows = np.meshgrid(np.arange(nx), np.arange(ny))
    xc, yc = x0 + cols * a, y0 + (ny - 1 - rows) * a
    inside = points_in_polygon(np.vstack([xc.ravel(), yc.ravel()]), v.points_m).reshape(ny, nx)
    root = v.run_points("attached")
    t = root[:, -1] - root[:, 0]
    nrm = np.array([t[1], -t[0]]) / np.hypot(*t)  # pointing out of the root face
    rel = np.stack([xc - root[0, 0], yc - root[1, 0]])
    along = (rel[0] * t[0] + rel[1] * t[1]) / np.hypot(*t)
    out = rel[0] * nrm[0] + rel[1] * nrm[1]
    palate = (~inside) & (along > -1e-3) & (along < np.hypot(*t) + 1e-3) & (out > 0) & (out < 2e-3)
    img = np.where(inside, 1.0, np.where(palate, 0.5, 0.0))
    mpimg.imsave(tmp_path / "velum.png", img, cmap="gray", vmin=0, vmax=1)
    pharynx = tmp_path / "pharynx.csv"  # in the image frame: origin at the bottom-left pixel
    shifted = default_pharynx() - np.array([[x0], [y0]])
    pharynx.write_text("x_mm,y_mm\n" + "\n".join(
        f"{x * 1e3:.6f},{y * 1e3:.6f}" for x, y in shifted.T) + "\n")
    common = {"mesh": {"size_min_m": 6e-4, "size_max_m": 1.2e-3}}
    mask_cfg = config_from_dict({"case": "palate", **common, "palate": {
        "source": "mask", "velum_file": str(tmp_path / "velum.png"),
        "pharynx_file": str(pharynx), "pixel_size_mm": 0.1, "attachment_level": 128}})
    ref = af.build_case(config_from_dict({"case": "palate", **common})).solve()
    sol = af.build_case(mask_cfg).solve()
    narrowing = [1 - s.constriction_height_m / s.constriction_height_rest_m for s in (ref, sol)]
    assert sol.constriction_height_rest_m == pytest.approx(8.5e-3)
    assert narrowing[1] == pytest.approx(narrowing[0], rel=0.025)
