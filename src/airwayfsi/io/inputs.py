"""Reading (and writing) the input files: channel profiles, contours, polylines and masks.

Formats (all lengths in the files in mm, except the channel profile in m; everything returned
in m):

* channel profile (``airwayfsi fluid``): CSV ``x_m,h_m`` (the gap) or ``x_m,y_lower_m,y_upper_m``
  (both walls), first row the inlet; blank lines and ``#`` lines ignored;
* labelled closed contour (a velum): CSV ``x_mm,y_mm,boundary`` (``boundary`` names the edge
  that starts at the row: ``attached``, ``airway`` or ``other``; the last row repeats the
  first), or JSON ``{"x_mm": [...], "y_mm": [...], "boundary": [...]}`` or with cyclic vertex
  ranges ``{"x_mm", "y_mm", "attached": [first, last], "airway": [first, last]}``;
* open polyline (a pharyngeal wall): CSV ``x_mm,y_mm`` or JSON ``x_mm``/``y_mm``;
* mask: a PNG read as grey levels 0–255 (:func:`read_mask`); the contour is extracted by
  :func:`airwayfsi.geometry.contour.contour_from_mask`.

Every reader raises :class:`~airwayfsi.errors.ProfileError` or
:class:`~airwayfsi.errors.GeometryError` naming the file, line and column; the geometry checks
themselves (closed, labelled, not self-intersecting, sane size) are
:func:`~airwayfsi.geometry.contour.validate_contour` and
:func:`~airwayfsi.geometry.contour.validate_open_polyline`.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._types import FloatArray
from ..errors import GeometryError, ProfileError
from ..geometry.contour import LabelledContour, validate_contour, validate_open_polyline
from ..geometry.palate import (
    DATA_DIR,
    DEFAULT_PHARYNX_FILE,
    DEFAULT_VELUM_FILE,
    DefaultVelum,
    default_pharynx,
    default_velum,
)


def _read_text(path: Path, error: type[ProfileError] | type[GeometryError], what: str) -> str:
    """A file's text (UTF-8), or ``error`` naming the file: unreadable, or not text."""
    try:
        return path.read_text(encoding="utf-8")
    except OSError as err:
        raise error(f"cannot read {what} {path}: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise error(f"cannot read {what} {path}: not UTF-8 text (byte "
                    f"{err.object[err.start]:#04x} at offset {err.start})") from None


# --------------------------------------------------------------------------- channel profiles


@dataclass(frozen=True)
class ChannelProfile:
    """A channel table: stations, gap and, for a two-wall table, both walls (m).

    Attributes
    ----------
    x_m, h_m : (n,) arrays
        Stations (strictly increasing) and gap (> 0).
    y_lower_m, y_upper_m : (n,) arrays or None
        The walls of an ``x_m,y_lower_m,y_upper_m`` table (``h = y_upper − y_lower``); None
        for an ``x_m,h_m`` table.
    """

    x_m: np.ndarray
    h_m: np.ndarray
    y_lower_m: np.ndarray | None = None
    y_upper_m: np.ndarray | None = None

    @property
    def walls_m(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(y_lower_m, y_upper_m)`` of a two-wall table, else None."""
        if self.y_lower_m is None or self.y_upper_m is None:
            return None
        return self.y_lower_m, self.y_upper_m


_GAP_HEADER = ["x_m", "h_m"]
_WALLS_HEADER = ["x_m", "y_lower_m", "y_upper_m"]


def read_channel_profile(path: str | Path) -> ChannelProfile:
    """Read a channel profile CSV: header ``x_m,h_m`` (the gap) or ``x_m,y_lower_m,y_upper_m``
    (both walls), all in m; the first row is the inlet.

    Rows must be numeric, x strictly increasing, the gap > 0, at least 3 rows. Blank lines and
    lines starting with ``#`` are ignored. Raises :class:`ProfileError` naming the line.
    """
    p = Path(path)
    text = _read_text(p, ProfileError, "profile")
    rows = [(i + 1, line) for i, line in enumerate(text.splitlines())
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise ProfileError(f"{p}: empty profile; expected a header 'x_m,h_m' (or "
                           "'x_m,y_lower_m,y_upper_m') and data rows")
    header = [c.strip() for c in rows[0][1].split(",")]
    if header not in (_GAP_HEADER, _WALLS_HEADER):
        raise ProfileError(f"{p} line {rows[0][0]}: header must be 'x_m,h_m' or "
                           f"'x_m,y_lower_m,y_upper_m', got {rows[0][1].strip()!r}")
    walls = header == _WALLS_HEADER
    ncol = len(header)
    names = "x_m, y_lower_m and y_upper_m" if walls else "x_m and h_m"
    xs: list[float] = []
    hs: list[float] = []
    lower: list[float] = []
    upper: list[float] = []
    for lineno, line in rows[1:]:
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != ncol:
            raise ProfileError(f"{p} line {lineno}: expected {ncol} columns "
                               f"({','.join(header)}), got {len(cells)}")
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise ProfileError(f"{p} line {lineno}: {names} must be numbers, got "
                               f"{line.strip()!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise ProfileError(f"{p} line {lineno}: {names} must be finite")
        x = values[0]
        if walls:
            h = values[2] - values[1]
            if h <= 0:
                raise ProfileError(f"{p} line {lineno}: the gap y_upper_m - y_lower_m must be "
                                   f"> 0 (m), got {h!r}")
        else:
            h = values[1]
            if h <= 0:
                raise ProfileError(f"{p} line {lineno}: h_m must be > 0 (m), got {h!r}")
        if xs and x <= xs[-1]:
            raise ProfileError(f"{p} line {lineno}: x_m must be strictly increasing, got {x!r} "
                               f"after {xs[-1]!r}")
        xs.append(x)
        hs.append(h)
        lower.append(values[1])
        upper.append(values[-1])
    if len(xs) < 3:
        raise ProfileError(f"{p}: at least 3 data rows are needed, got {len(xs)}")
    x_arr, h_arr = np.asarray(xs), np.asarray(hs)
    if not walls:
        return ChannelProfile(x_arr, h_arr)
    return ChannelProfile(x_arr, h_arr, np.asarray(lower), np.asarray(upper))


# --------------------------------------------------------------------------- contours


def _expand_ranges(n: int, ranges: dict[str, Any], source: str) -> list[str]:
    labels = ["other"] * n
    for lab in ("attached", "airway"):
        if lab not in ranges:
            continue
        r = ranges[lab]
        if not (isinstance(r, list | tuple) and len(r) == 2 and all(isinstance(v, int)
                                                                     for v in r)):
            raise GeometryError(f"{source}: {lab!r} must be [first_vertex, last_vertex], got {r!r}")
        first, last = r
        if not (0 <= first < n and 0 <= last < n) or first == last:
            raise GeometryError(f"{source}: {lab!r} = {r!r}: vertex indices must be distinct and "
                                f"in [0, {n - 1}]")
        k = first
        while k != last:
            if labels[k] != "other":
                raise GeometryError(f"{source}: the 'attached' and 'airway' ranges overlap at "
                                    f"edge {k}")
            labels[k] = lab
            k = (k + 1) % n
    return labels


def _close(xy: FloatArray, labels: list[str] | None, source: str) -> tuple[FloatArray,
                                                                           list[str] | None]:
    if xy.shape[1] < 2:
        raise GeometryError(f"{source}: too few points ({xy.shape[1]})")
    extent = float(np.max(np.ptp(xy, axis=1)))
    gap = float(np.hypot(*(xy[:, -1] - xy[:, 0])))
    if gap > 1e-6 * max(extent, 1e-300):
        raise GeometryError(
            f"{source}: the contour is open: its last point ({xy[0, -1]:.6g}, {xy[1, -1]:.6g}) mm "
            f"is {gap:.4g} mm from its first ({xy[0, 0]:.6g}, {xy[1, 0]:.6g}) mm; repeat the first "
            "point at the end to close it")
    return xy[:, :-1], (labels[:-1] if labels is not None else None)


def _read_csv(path: Path, want_labels: bool) -> tuple[FloatArray, list[str] | None]:
    text = _read_text(path, GeometryError, "file")
    rows = [(i + 1, r) for i, r in enumerate(csv.reader(text.splitlines()))
            if r and "".join(r).strip() and not r[0].lstrip().startswith("#")]
    if not rows:
        raise GeometryError(f"{path}: empty file; expected a header 'x_mm,y_mm"
                            f"{',boundary' if want_labels else ''}'")
    header = [c.strip() for c in rows[0][1]]
    ok = header[:2] == ["x_mm", "y_mm"] and (
        len(header) == 2 or (want_labels and len(header) == 3 and header[2] == "boundary"))
    if not ok:
        raise GeometryError(f"{path} line {rows[0][0]}: header must be 'x_mm,y_mm"
                            f"{'[,boundary]' if want_labels else ''}', got {','.join(header)!r}")
    has_labels = len(header) == 3
    xs, ys, labs = [], [], []
    for lineno, row in rows[1:]:
        cells = [c.strip() for c in row]
        if len(cells) != len(header):
            raise GeometryError(f"{path} line {lineno}: expected {len(header)} columns, "
                                f"got {len(cells)}")
        try:
            x, y = float(cells[0]), float(cells[1])
        except ValueError:
            raise GeometryError(f"{path} line {lineno}: x_mm and y_mm must be numbers, got "
                                f"{','.join(cells)!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise GeometryError(f"{path} line {lineno}: coordinates must be finite")
        xs.append(x)
        ys.append(y)
        if has_labels:
            labs.append(cells[2])
    return np.array([xs, ys], dtype=float), (labs if has_labels else None)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(_read_text(path, GeometryError, "file"))
    except json.JSONDecodeError as err:
        raise GeometryError(f"{path}: invalid JSON: {err}") from None
    if not isinstance(data, dict) or "x_mm" not in data or "y_mm" not in data:
        raise GeometryError(f"{path}: expected a JSON object with arrays 'x_mm' and 'y_mm'")
    return data


def _json_xy(data: dict[str, Any], path: Path) -> FloatArray:
    try:
        xy = np.array([data["x_mm"], data["y_mm"]], dtype=float)
    except (TypeError, ValueError):
        raise GeometryError(f"{path}: 'x_mm' and 'y_mm' must be arrays of numbers of one "
                            "length") from None
    if xy.ndim != 2 or not np.all(np.isfinite(xy)):
        raise GeometryError(f"{path}: 'x_mm' and 'y_mm' must be finite arrays of one length")
    return xy


def read_contour(path: str | Path) -> LabelledContour:
    """Read and validate a labelled closed polyline (CSV or JSON, mm); returns metres.

    See the module docstring for the formats.
    """
    p = Path(path)
    source = str(p)
    labels: list[str] | None
    if p.suffix.lower() == ".json":
        data = _read_json(p)
        xy = _json_xy(data, p)
        if "boundary" in data:
            labels = [str(v) for v in data["boundary"]]
            if len(labels) != xy.shape[1]:
                raise GeometryError(f"{p}: 'boundary' has {len(labels)} entries for "
                                    f"{xy.shape[1]} points")
            xy, labels = _close(xy, labels, source)
        else:
            xy, _ = _close(xy, None, source)
            labels = _expand_ranges(xy.shape[1], data, source)
    else:
        xy, labels = _read_csv(p, want_labels=True)
        if labels is None:
            raise GeometryError(f"{p}: a velum contour needs the column 'boundary' (attached, "
                                "airway or other for the edge starting at each row)")
        xy, labels = _close(xy, labels, source)
    assert labels is not None
    return validate_contour(xy * 1e-3, labels, source)


def read_polyline(path: str | Path) -> FloatArray:
    """Read and validate an open polyline (CSV ``x_mm,y_mm`` or JSON ``x_mm``/``y_mm``); m."""
    p = Path(path)
    if p.suffix.lower() == ".json":
        xy = _json_xy(_read_json(p), p)
    else:
        xy, _ = _read_csv(p, want_labels=False)
    return validate_open_polyline(xy * 1e-3, str(p))


def write_contour_csv(path: str | Path, contour: LabelledContour, header: str = "") -> None:
    """Write a contour as CSV ``x_mm,y_mm,boundary`` (closed: the first row repeated)."""
    pts = contour.points_m * 1e3
    lines = [f"# {line}" for line in header.splitlines()] + ["x_mm,y_mm,boundary"]
    for i in range(contour.n + 1):
        k = i % contour.n
        lab = contour.labels[k] if i < contour.n else contour.labels[0]
        lines.append(f"{pts[0, k]:.6f},{pts[1, k]:.6f},{lab}")
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_polyline_csv(path: str | Path, points_m: FloatArray, header: str = "") -> None:
    """Write an open polyline as CSV ``x_mm,y_mm``."""
    pts = points_m * 1e3
    lines = [f"# {line}" for line in header.splitlines()] + ["x_mm,y_mm"]
    lines += [f"{x:.6f},{y:.6f}" for x, y in pts.T]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


# --------------------------------------------------------------------------- masks


def read_mask(path: str | Path) -> np.ndarray:
    """A PNG as an integer grey-level image 0–255 (colour images are averaged)."""
    import matplotlib.image as mpimg

    p = Path(path)
    try:
        img = np.asarray(mpimg.imread(p))
    except (OSError, ValueError, SyntaxError) as err:
        raise GeometryError(f"cannot read image {p}: {err}") from None
    if img.ndim == 3:
        img = img[..., :3].mean(axis=2)
    if img.dtype.kind == "f":
        img = img * 255.0
    return np.rint(img).astype(np.int64)


# --------------------------------------------------------------------------- packaged data


def write_default_palate_data(directory: str | Path = DATA_DIR) -> tuple[Path, Path]:
    """(Re)generate the packaged default velum and pharyngeal wall CSV files.

    Run ``python -c "from airwayfsi.io.inputs import write_default_palate_data as w; w()"``
    after changing :class:`DefaultVelum`; ``tests/test_palate_geometry.py`` checks the shipped
    files match.
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    v = DefaultVelum()
    header = ("Default velum of airwayfsi (synthetic; model-defaults §2), generated by\n"
              "airwayfsi.io.inputs.write_default_palate_data. mm; x posterior, y up,\n"
              "origin at the posterior end of the hard palate. 'boundary' names the edge\n"
              "from each row to the next.\n"
              f"{v}")
    pv, pp = d / DEFAULT_VELUM_FILE, d / DEFAULT_PHARYNX_FILE
    write_contour_csv(pv, default_velum(v), header)
    write_polyline_csv(pp, default_pharynx(v),
                       "Default posterior pharyngeal wall of airwayfsi (synthetic), top to "
                       "bottom, mm.\n" + f"{v}")
    return pv, pp


#: The example channel profiles shipped with the package (``airwayfsi init channel|walls``).
EXAMPLE_PROFILES = {"channel": "channel.csv", "walls": "walls.csv"}


def _example_profile_text(kind: str) -> str:
    """The example profile ``kind`` ("channel": ``x_m,h_m``; "walls":
    ``x_m,y_lower_m,y_upper_m``): a slender Gaussian bump, height 0.5 h0 and e-folding length
    2.5 h0 (h0 = 2 mm) on the lower wall of a straight duct, from −10 h0 to 20 h0 (301 rows)."""
    h0 = 2e-3
    x = np.linspace(-10 * h0, 20 * h0, 301)
    y_lower = 0.5 * h0 * np.exp(-((x / (2.5 * h0)) ** 2))
    what = {"channel": "gap", "walls": "both walls"}[kind]
    head = (f"# airwayfsi channel profile ({what}): a slender Gaussian bump on the lower wall of "
            "a straight duct\n# (h0 = 2 mm; bump height 0.5 h0, e-folding length 2.5 h0; x from "
            "-10 h0 to 20 h0; the\n# RNS/P notes' section 5.4 case), generated by "
            "airwayfsi.io.inputs.write_example_profiles.\n")
    if kind == "channel":
        rows = [f"{a:.17g},{h0 - b:.17g}" for a, b in zip(x, y_lower, strict=True)]
        return head + "x_m,h_m\n" + "\n".join(rows) + "\n"
    rows = [f"{a:.17g},{b:.17g},{h0:.17g}" for a, b in zip(x, y_lower, strict=True)]
    return head + "x_m,y_lower_m,y_upper_m\n" + "\n".join(rows) + "\n"


def example_profile(kind: str) -> str:
    """The text of a packaged example profile (``"channel"`` or ``"walls"``)."""
    if kind not in EXAMPLE_PROFILES:
        raise ProfileError(f"unknown example profile {kind!r}; available: "
                           f"{', '.join(EXAMPLE_PROFILES)}")
    return (DATA_DIR / EXAMPLE_PROFILES[kind]).read_text(encoding="utf-8")


def write_example_profiles(directory: str | Path = DATA_DIR) -> list[Path]:
    """(Re)generate the packaged example profiles; ``tests/test_readme.py`` checks the shipped
    files match."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    out = []
    for kind, name in EXAMPLE_PROFILES.items():
        (d / name).write_text(_example_profile_text(kind), encoding="utf-8")
        out.append(d / name)
    return out
