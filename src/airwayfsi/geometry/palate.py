r"""The soft palate (velum) case: a labelled velum contour facing the posterior pharyngeal wall.

Coordinates (mm in files, m in the code): x posterior (towards the pharyngeal wall), y up, the
origin at the posterior end of the hard palate, whose plane is ``y = 0``. The velum hangs from
it posteriorly-downward; inspiratory flow runs from the nasopharynx (upstream, near the root)
down to the oropharynx (downstream, past the tip) between the velum's posterior surface and the
posterior pharyngeal wall.

The default velum (model-defaults §2, :func:`default_velum`) is a synthetic, smooth, tapered
flap:

* midline: a circular arc from the origin, its tangent turning from −18° (below the
  hard-palate plane) at the root to −78° at ``σ_c``, radius of curvature 31 mm, continued
  straight to the tip's apex: 35 mm long; the chord from the root to the apex hangs 50°
  below the plane, i.e. 130° from the hard palate (the velar angle);
* thickness ``t(σ) = 7 + 2 cos(π σ / σ_c)`` mm along the midline arclength σ: 9 mm at the
  root, 5 mm at ``σ_c = L − 2.5 mm``, with zero slope at both ends;
* a rounded uvula tip: a half circle of radius 2.5 mm centred on the midline at ``σ_c``, so
  the midline (with the tip) is 35 mm long;
* the root face is the straight cut normal to the midline at the root (attached); the
  posterior (upper) surface from the root to the start of the tip is the airway surface; the
  tip and the anterior (oral) surface are the other faces.

The default posterior pharyngeal wall (:func:`default_pharynx`) follows the airway surface at
a distance ``g(σ)`` that falls from 16 mm at the root to the minimum hc = 8.5 mm at
σ = 22 mm and rises to 11.5 mm at the start of the tip (quadratic on each side); it is
continued straight along its end tangents by 10 mm upstream (the nasopharynx) and 15 mm
downstream (the oropharynx). With Bernoulli flow the suction (p < ps) then acts over the
distal part of the velum, where the gap is below ``c·hc``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._types import FloatArray
from .channel import CurvedChannel
from .contour import LabelledContour, validate_contour


@dataclass(frozen=True)
class DefaultVelum:
    """Parameters of the synthetic velum (mm, degrees); see the module docstring."""

    length_mm: float = 35.0
    root_thickness_mm: float = 9.0
    tip_thickness_mm: float = 5.0
    root_angle_deg: float = -18.0
    tip_angle_deg: float = -78.0
    gap_root_mm: float = 16.0
    gap_min_mm: float = 8.5
    gap_min_at_mm: float = 22.0
    gap_tip_mm: float = 11.5
    upstream_extension_mm: float = 10.0
    downstream_extension_mm: float = 15.0

    @property
    def tip_radius_mm(self) -> float:
        """Radius of the rounded tip (half the tip thickness)."""
        return 0.5 * self.tip_thickness_mm

    @property
    def taper_length_mm(self) -> float:
        """σ_c: midline length from the root to the centre of the tip's half circle."""
        return self.length_mm - self.tip_radius_mm

    def midline(self, sigma_mm: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Midline points (2, k) and tangent angles (rad) at arclength σ (mm) ≤ σ_c."""
        th0 = math.radians(self.root_angle_deg)
        th1 = math.radians(self.tip_angle_deg)
        kappa = (th1 - th0) / self.taper_length_mm  # constant curvature (negative: clockwise)
        th = th0 + kappa * sigma_mm
        x = (np.sin(th) - math.sin(th0)) / kappa
        y = -(np.cos(th) - math.cos(th0)) / kappa
        return np.vstack([x, y]), th

    def thickness(self, sigma_mm: FloatArray) -> FloatArray:
        """t(σ) (mm): 9 at the root to 5 at σ_c, cosine taper."""
        tr, tt = self.root_thickness_mm, self.tip_thickness_mm
        return 0.5 * (tr + tt) + 0.5 * (tr - tt) * np.cos(np.pi * sigma_mm / self.taper_length_mm)

    def gap(self, sigma_mm: FloatArray) -> FloatArray:
        """Distance g(σ) (mm) of the default pharyngeal wall from the airway surface."""
        s0, sc = self.gap_min_at_mm, self.taper_length_mm
        up = self.gap_min_mm + (self.gap_root_mm - self.gap_min_mm) * ((s0 - sigma_mm) / s0) ** 2
        down = self.gap_min_mm + (self.gap_tip_mm - self.gap_min_mm) * (
            (sigma_mm - s0) / (sc - s0)) ** 2
        return np.where(sigma_mm <= s0, up, down)


def _surface(v: DefaultVelum, sigma: FloatArray, side: float) -> FloatArray:
    c, th = v.midline(sigma)
    n = np.vstack([-np.sin(th), np.cos(th)])  # left normal: the posterior-superior side
    return np.asarray(c + side * 0.5 * v.thickness(sigma) * n)


def default_velum(v: DefaultVelum | None = None, spacing_mm: float = 0.5) -> LabelledContour:
    """The synthetic velum contour (m), counter-clockwise, labelled; see the module docstring."""
    v = v or DefaultVelum()
    sc = v.taper_length_mm
    k = max(8, int(math.ceil(sc / spacing_mm)))
    sig = np.linspace(0.0, sc, k + 1)
    post = _surface(v, sig, +1.0)  # root → tip start
    ant = _surface(v, sig[::-1], -1.0)  # tip start → root
    c, th = v.midline(np.array([sc]))
    r = v.tip_radius_mm
    kt = max(6, int(math.ceil(math.pi * r / spacing_mm)))
    ang = th[0] + np.pi / 2 - np.linspace(0.0, np.pi, kt + 1)[1:-1]  # left normal → right normal
    tip = c + r * np.vstack([np.cos(ang), np.sin(ang)])
    kr = max(4, int(math.ceil(v.root_thickness_mm / spacing_mm)))
    root = ant[:, -1:] + (post[:, :1] - ant[:, -1:]) * np.linspace(0, 1, kr + 1)[1:-1]
    # clockwise order: posterior surface, tip, anterior surface, root face
    pts = np.hstack([post, tip, ant, root])
    labels = (["airway"] * (post.shape[1] - 1) + ["other"] * (tip.shape[1] + 1)
              + ["other"] * (ant.shape[1] - 1) + ["attached"] * (root.shape[1] + 1))
    return validate_contour(pts * 1e-3, labels, "default velum")


def default_pharynx(v: DefaultVelum | None = None, spacing_mm: float = 0.5) -> FloatArray:
    """The default posterior pharyngeal wall (m), an open polyline from top to bottom."""
    v = v or DefaultVelum()
    sc = v.taper_length_mm
    k = max(8, int(math.ceil(sc / spacing_mm)))
    sig = np.linspace(0.0, sc, k + 1)
    c, th = v.midline(sig)
    n = np.vstack([-np.sin(th), np.cos(th)])
    wall = c + (0.5 * v.thickness(sig) + v.gap(sig)) * n
    t0 = wall[:, 1] - wall[:, 0]
    t1 = wall[:, -1] - wall[:, -2]
    t0 /= np.hypot(*t0)
    t1 /= np.hypot(*t1)
    ku = max(2, int(math.ceil(v.upstream_extension_mm / spacing_mm)))
    kd = max(2, int(math.ceil(v.downstream_extension_mm / spacing_mm)))
    up = wall[:, :1] - t0[:, None] * np.linspace(v.upstream_extension_mm, 0, ku + 1)[None, :-1]
    down = wall[:, -1:] + t1[:, None] * np.linspace(0, v.downstream_extension_mm, kd + 1)[None, 1:]
    return np.hstack([up, wall, down]) * 1e-3


@dataclass(frozen=True)
class PalateGeometry:
    """The velum and the pharyngeal wall as meshed (m).

    Attributes
    ----------
    contour : LabelledContour
        Smoothed, resampled, counter-clockwise velum contour.
    raw_contour : LabelledContour
        The contour as read (validated, counter-clockwise).
    pharynx_m : (2, m) array
        The posterior pharyngeal wall, after placement.
    translation_m : (2,) array
        How far the pharyngeal wall was moved to give the configured gap.
    upstream_point_m : (2,) array
        The airway surface's end nearer to it is the inlet.
    channel : CurvedChannel
        The channel on the resampled airway surface (before meshing).
    width_m : float
        Span width.
    source : str
        Where the velum came from.
    notes : list of str
        What validation fixed or assumed.
    """

    contour: LabelledContour
    raw_contour: LabelledContour
    pharynx_m: FloatArray
    translation_m: FloatArray
    upstream_point_m: FloatArray
    channel: CurvedChannel
    width_m: float
    source: str
    notes: list[str] = field(default_factory=list)


DATA_DIR = Path(__file__).resolve().parent.parent / "data"
DEFAULT_VELUM_FILE = "palate_velum.csv"
DEFAULT_PHARYNX_FILE = "palate_pharynx.csv"
