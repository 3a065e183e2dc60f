"""The soft-palate geometry pipeline: contours, masks, the curved channel, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from airwayfsi.errors import GeometryError
from airwayfsi.geometry.channel import check_no_crossing, curved_channel, place_opposite_wall
from airwayfsi.geometry.contour import (
    contour_from_mask,
    marching_squares,
    smooth_and_resample,
    validate_contour,
)
from airwayfsi.geometry.palate import (
    DATA_DIR,
    DEFAULT_PHARYNX_FILE,
    DEFAULT_VELUM_FILE,
    DefaultVelum,
    default_pharynx,
    default_velum,
)
from airwayfsi.geometry.polygon import closest_points, perimeter, signed_area
from airwayfsi.io.inputs import read_contour, read_polyline

# --------------------------------------------------------------------------- masks


def ellipse_image(a_px: float, b_px: float, shape: tuple[int, int] = (200, 260),
                  centre: tuple[float, float] = (100.3, 130.7), angle: float = 0.3) -> np.ndarray:
    """A binary ellipse (semi-axes in pixels), pixel centres inside → 255."""
    r, c = np.mgrid[: shape[0], : shape[1]]
    x, y = c - centre[1], r - centre[0]
    u = np.cos(angle) * x + np.sin(angle) * y
    v = -np.sin(angle) * x + np.cos(angle) * y
    return np.where((u / a_px) ** 2 + (v / b_px) ** 2 <= 1.0, 255, 0)


def ellipse_perimeter(a: float, b: float) -> float:
    """Ramanujan's second approximation (relative error < 1e-9 here)."""
    h = ((a - b) / (a + b)) ** 2
    return float(np.pi * (a + b) * (1 + 3 * h / (10 + np.sqrt(4 - 3 * h))))


def mask_contour(img: np.ndarray, px_mm: float, a_px: float, b_px: float):  # noqa: ANN201
    """The labelled contour of an ellipse image centred as in :func:`ellipse_image`."""
    h = img.shape[0]
    cx, cy = 130.7 * px_mm, (h - 1 - 100.3) * px_mm
    att = [[cx - 0.9 * a_px * px_mm, cy - 5 * px_mm], [cx - 0.9 * a_px * px_mm, cy + 5 * px_mm]]
    air = [[cx, cy - b_px * px_mm], [cx + a_px * px_mm, cy]]
    return contour_from_mask(img, px_mm, attachment_points_mm=att, airway_points_mm=air)


@pytest.mark.parametrize(("a_px", "b_px"), [(40, 40), (60, 30), (12, 12)])
def test_mask_contour_area_and_perimeter(a_px: float, b_px: float) -> None:
    """Disk/ellipse masks at 0.1 mm per pixel: the marching-squares polygon's area is within
    0.05·P·a of the exact one (a twentieth of a one-pixel band around the perimeter P), its
    perimeter 4–7 % too long (the known excess of 8-direction chains); after the default
    1-pixel smoothing the area is within 0.1·P·a (the attachment's ends are corners, not
    smoothed across) and the perimeter within 0.42 % (measured 0.41 %, 0.30 % and 0.03 %)."""
    px = 0.1
    a = px * 1e-3
    raw = mask_contour(ellipse_image(a_px, b_px), px, a_px, b_px)
    area = np.pi * a_px * b_px * a**2
    perim = ellipse_perimeter(a_px, b_px) * a
    assert abs(signed_area(raw.points_m) - area) <= 0.05 * perim * a
    assert 0.04 < perimeter(raw.points_m) / perim - 1 < 0.07
    smooth = smooth_and_resample(raw, 0.5 * a, smoothing_m=a, corner_angle_deg=None)
    assert abs(signed_area(smooth.points_m) - area) <= 0.1 * perim * a
    assert abs(perimeter(smooth.points_m) / perim - 1) < 4.2e-3
    labels = {lab for lab, _, _ in smooth.runs()}
    assert labels == {"attached", "airway", "other"}


def test_marching_squares_square_and_saddle() -> None:
    """A 3×3 square gives the 12-vertex polygon through the edge midpoints (area 9 − 4·1/8);
    two diagonal pixels are two separate loops (4-connected foreground)."""
    img = np.zeros((5, 5), dtype=bool)
    img[1:4, 1:4] = True
    (loop,) = marching_squares(img)
    assert loop.shape[1] == 12
    assert abs(abs(signed_area(loop)) - (9 - 0.5)) < 1e-12
    diag = np.zeros((4, 4), dtype=bool)
    diag[1, 1] = diag[2, 2] = True
    assert len(marching_squares(diag)) == 2


def test_mask_attachment_by_label() -> None:
    """A grey band of 'hard palate' pixels next to the root marks the attached boundary."""
    img = np.zeros((60, 120), dtype=np.int64)
    img[20:40, 10:100] = 255  # a 90 × 20 pixel flap
    img[15:45, 4:10] = 128  # the hard palate, touching the root face at column 10
    wall = np.array([[-1.0, 26.0], [10.0, 10.0]]) * 1e-3  # a flat wall above the flap (m)
    c = contour_from_mask(img, 0.2, attachment_level=128, opposite_wall_m=wall)
    att = c.run_points("attached")
    assert np.allclose(att[0], att[0].mean(), atol=0.11e-3)  # the vertical root face
    assert abs(np.median(att[0]) - 9.5 * 0.2e-3) < 1e-9
    air = c.run_points("airway")  # the half from the root to the tip facing the wall
    assert np.sum(np.isclose(air[1], (59 - 19.5) * 0.2e-3)) >= 85  # the whole upper face
    assert np.sum(np.isclose(air[1], (59 - 39.5) * 0.2e-3)) <= 2  # none of the lower one


@pytest.mark.parametrize(("image", "message"), [
    (np.zeros((30, 30), dtype=np.int64), "no velum pixels"),
    (np.pad(np.ones((10, 10), dtype=np.int64) * 255, ((2, 2), (2, 30))) +
     np.pad(np.ones((10, 10), dtype=np.int64) * 255, ((2, 2), (30, 2))), "2 separate objects"),
])
def test_mask_without_or_with_several_objects_is_an_error(image: np.ndarray,
                                                          message: str) -> None:
    with pytest.raises(GeometryError, match=message):
        contour_from_mask(image, 0.1, attachment_points_mm=[[0, 0], [1, 1]],
                          airway_points_mm=[[0, 0], [1, 1]])


def test_mask_with_a_hole_or_without_attachment_is_an_error() -> None:
    img = np.zeros((40, 40), dtype=np.int64)
    img[5:35, 5:35] = 255
    img[15:20, 15:20] = 0
    with pytest.raises(GeometryError, match="hole"):
        contour_from_mask(img, 0.1, attachment_points_mm=[[0, 0], [1, 1]])
    img[15:20, 15:20] = 255
    with pytest.raises(GeometryError, match="attachment"):
        contour_from_mask(img, 0.1)


# --------------------------------------------------------------------------- curved channel


def arc(radius: float, angles: np.ndarray) -> np.ndarray:
    return radius * np.vstack([np.cos(angles), np.sin(angles)])


def test_concentric_arcs_give_the_exact_gap() -> None:
    """Stations on an arc of radius R1 facing a polyline on the arc R2 > R1: h = R2 − R1 up to
    the polyline's sagitta R2·Δθ²/8, e radial, s the mid-radius arclength up to the chord
    error of the centreline polyline; a radial move δ of the stations closes the gap by δ."""
    r1, r2 = 0.02, 0.0285
    theta = np.sort(np.random.default_rng(1).uniform(0.3, 2.8, 60))
    theta[0], theta[-1] = 0.3, 2.8
    w = arc(r1, theta[::-1])  # upstream first: decreasing angle
    dth = 0.01
    outer = arc(r2, np.arange(0.0, np.pi + dth / 2, dth))
    ch = curved_channel(w, outer)
    sag = r2 * dth**2 / 8
    assert np.max(np.abs(ch.gap_m - (r2 - r1))) <= sag * 1.0001
    assert np.max(np.abs(ch.direction - w / r1)) <= dth / 2  # chords of the outer polyline
    rm = 0.5 * (r1 + r2)
    s_exact = rm * (theta[-1] - theta[::-1])
    chord_err = rm * np.max(np.diff(theta)) ** 2 / 24 * (theta[-1] - theta[0])
    assert np.max(np.abs(ch.s_m - s_exact)) <= chord_err + 2 * sag
    q, dist, _, _ = closest_points(w * (1 + 1e-4), outer)
    assert np.allclose(ch.gap_m - dist, r1 * 1e-4 * np.ones(w.shape[1]), rtol=0, atol=1e-10)
    # first-order gap change of a radial displacement u = δ e: d = u·e = δ
    assert np.allclose(np.sum(1e-4 * r1 * ch.direction * ch.direction, axis=0), r1 * 1e-4)
    moved, shift = place_opposite_wall(w, outer, 5e-3)
    assert abs(np.min(closest_points(w, moved)[1]) - 5e-3) < 1e-12
    assert np.hypot(*shift) == pytest.approx(r2 - r1 - 5e-3, abs=2 * sag)


def test_channel_errors() -> None:
    """A wall too short to face every station, or one touching a station."""
    w = np.vstack([np.linspace(0, 0.01, 11), np.zeros(11)])
    with pytest.raises(GeometryError, match="too short"):
        curved_channel(w, np.array([[0.002, 0.008], [0.005, 0.005]]))
    with pytest.raises(GeometryError, match="touches"):
        curved_channel(w, np.array([[-0.01, 0.02], [0.0, 0.0]]))


# --------------------------------------------------------------------------- polylines


def write(tmp: Path, name: str, text: str) -> Path:
    p = tmp / name
    p.write_text(text)
    return p


SQUARE = """x_mm,y_mm,boundary
0,0,other
10,0,other
10,10,airway
0,10,attached
0,0,
"""


def test_polyline_reader_orients_and_labels(tmp_path: Path) -> None:
    c = read_contour(write(tmp_path, "sq.csv", SQUARE))
    assert c.n == 4 and signed_area(c.points_m) == pytest.approx(1e-4)
    assert c.labels == ("other", "other", "airway", "attached")
    cw = SQUARE.splitlines()
    rows = [cw[0]] + ["0,0,attached", "0,10,airway", "10,10,other", "10,0,other", "0,0,"]
    r = read_contour(write(tmp_path, "cw.csv", "\n".join(rows)))
    assert signed_area(r.points_m) > 0 and "clockwise" in r.notes[0]
    assert sorted(r.runs()) == sorted(c.runs()) or {lab for lab, _, _ in r.runs()} == {
        "attached", "airway", "other"}
    js = write(tmp_path, "sq.json", '{"x_mm": [0, 10, 10, 0, 0], "y_mm": [0, 0, 10, 10, 0], '
               '"airway": [2, 3], "attached": [3, 0]}')
    assert read_contour(js).labels == c.labels


@pytest.mark.parametrize(("text", "message"), [
    (SQUARE.replace("0,0,\n", ""), "open"),
    ("x_mm,y_mm,boundary\n0,0,other\n10,10,airway\n10,0,attached\n0,10,other\n0,0,\n",
     "intersects itself"),
    (SQUARE.replace("attached", "other"), "no edge is labelled 'attached'"),
    (SQUARE.replace("airway", "other"), "no edge is labelled 'airway'"),
    (SQUARE.replace("10,0,other", "10,0,attached"), "separate runs"),
    ("x_mm,y_mm,boundary\n0,0,other\n0.01,0,airway\n0.01,0.01,attached\n0,0.01,other\n0,0,\n",
     "millimetres"),
    (SQUARE.replace("airway", "wet"), "unknown boundary label"),
    ("x_mm,y_mm\n0,0\n1,0\n", "boundary"),
    (SQUARE.replace("10,10,airway", "10,abc,airway"), "must be numbers"),
])
def test_bad_polylines_are_clear_errors(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(GeometryError, match=message):
        read_contour(write(tmp_path, "bad.csv", text))


def test_bad_pharynx_polyline(tmp_path: Path) -> None:
    with pytest.raises(GeometryError, match="at least 2"):
        read_polyline(write(tmp_path, "p.csv", "x_mm,y_mm\n1,2\n"))
    with pytest.raises(GeometryError, match="intersects itself"):
        read_polyline(write(tmp_path, "p.csv", "x_mm,y_mm\n0,0\n10,10\n10,0\n0,10\n"))


def test_wall_crossing_the_velum_is_an_error() -> None:
    v = default_velum()
    crossing = np.array([[0.0, 0.03], [-0.02, -0.005]])
    with pytest.raises(GeometryError, match="crosses the velum"):
        check_no_crossing(crossing, v.points_m, "test")
    inside_air = v.run_points("airway")
    behind = np.vstack([inside_air[0] - 0.02, inside_air[1] - 0.02])  # anterior of the velum
    with pytest.raises(GeometryError):
        curved_channel(inside_air[:, ::-1], behind[:, ::-1], v.points_m)


# --------------------------------------------------------------------------- default velum


def test_default_velum_dimensions() -> None:
    """35 mm along the midline, 9 mm thick at the root, 5 mm at the tip, chord at 130° from
    the hard-palate plane, and the packaged files are the generator's output."""
    v = DefaultVelum()
    c = default_velum(v)
    root = c.run_points("attached")
    assert np.hypot(*(root[:, -1] - root[:, 0])) == pytest.approx(9e-3, rel=1e-9)
    sc = v.taper_length_mm
    mid, th = v.midline(np.array([0.0, sc]))
    apex = mid[:, 1] + v.tip_radius_mm * np.array([np.cos(th[1]), np.sin(th[1])])
    chord = np.degrees(np.arctan2(apex[1], apex[0]))
    assert 180 + chord == pytest.approx(130.0, abs=1.5)  # angle from the anterior palate plane
    assert v.thickness(np.array([0.0, sc])) == pytest.approx([9.0, 5.0])
    shipped = read_contour(DATA_DIR / DEFAULT_VELUM_FILE)
    assert shipped.labels == c.labels
    assert np.max(np.abs(shipped.points_m - c.points_m)) < 1e-9
    assert np.max(np.abs(read_polyline(DATA_DIR / DEFAULT_PHARYNX_FILE)
                         - default_pharynx(v))) < 1e-9
    r = smooth_and_resample(shipped, 2e-4)
    air = r.run_points("airway")[:, ::-1]
    ch = curved_channel(air, default_pharynx(v), r.points_m)
    assert ch.gap_m.min() == pytest.approx(8.5e-3, rel=0.01)


def test_validate_contour_rejects_too_few_vertices() -> None:
    with pytest.raises(GeometryError, match="at least 4"):
        validate_contour(np.array([[0, 0.01, 0], [0, 0, 0.01]]), ["attached", "airway", "other"],
                         "tri")
