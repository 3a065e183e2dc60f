r"""A curved 2D channel between a deformable wall and a rigid opposite wall.

The fluid models work on a channel ``h(s)`` along a streamwise coordinate ``s``. For a curved
channel (the velum facing the posterior pharyngeal wall) they are defined on the stations
``w_i`` of the deformable wall (the finite-element nodes of its wetted surface, ordered from
upstream to downstream):

* ``q_i`` is the point of the opposite wall (a polyline) closest to ``w_i``, and the **gap** is
  the distance ``h_i = |q_i − w_i|``. The gap segment ``w_i q_i`` is normal to the opposite wall;
  where the walls are parallel (at the constriction, a minimum of the distance) it is normal to
  both walls and to the centreline, so ``h`` equals the gap measured along the centreline normal.
  Where the walls make an angle α it is shorter than that by a relative ``≈ α²/4`` (a wedge).
* the **centreline** passes through the midpoints ``m_i = (w_i + q_i)/2`` of the gap segments,
  and ``s_i`` is the arclength of the polyline through them, from the first station.
* the **gap change** when the wall point moves by ``u`` is, to first order (small
  deformations), ``d_i = u(w_i)·e_i`` with ``e_i = (q_i − w_i)/h_i``: the distance to a rigid
  wall changes along its gradient. It is linear in ``u``.

:func:`curved_channel` checks that the construction is meaningful: the closest points are not
the ends of the opposite polyline (it must extend past the wetted surface), the centreline does
not fold back, and, given the solid's contour, the gap segments run through the air (the
opposite wall is on the airway side of the surface and does not cross the solid).
:func:`place_opposite_wall` translates the opposite wall so the minimum gap is a given value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from ..errors import GeometryError
from .polygon import closest_points, points_in_polygon, segment_intersections


@dataclass(frozen=True)
class CurvedChannel:
    """Gap and streamwise coordinate of a curved channel (see the module docstring).

    Attributes
    ----------
    wall_points_m : (2, n) array
        Stations ``w_i`` on the deformable wall (m), upstream first.
    opposite_points_m : (2, n) array
        Closest points ``q_i`` on the opposite wall (m).
    direction : (2, n) array
        Unit vectors ``e_i`` from ``w_i`` to ``q_i``.
    gap_m : (n,) array
        ``h_i`` (m).
    centreline_m : (2, n) array
        ``m_i`` (m).
    s_m : (n,) array
        Arclength of the centreline (m), ``s_0 = 0``, strictly increasing.
    """

    wall_points_m: FloatArray
    opposite_points_m: FloatArray
    direction: FloatArray
    gap_m: FloatArray
    centreline_m: FloatArray
    s_m: FloatArray

    @property
    def constriction_index(self) -> int:
        """Station of the minimum gap."""
        return int(np.argmin(self.gap_m))


def check_no_crossing(opposite: FloatArray, polygon: FloatArray, source: str) -> None:
    """Raise :class:`GeometryError` if the opposite wall touches or crosses the solid's contour
    or lies inside it."""
    p1 = np.roll(polygon, -1, axis=1)
    i, j = segment_intersections(opposite[:, :-1], opposite[:, 1:], polygon, p1)
    if i.size:
        x, y = opposite[:, i[0]] * 1e3
        raise GeometryError(f"{source}: the pharyngeal wall crosses the velum contour (its "
                            f"segment {int(i[0])} from ({x:.4g}, {y:.4g}) mm meets contour edge "
                            f"{int(j[0])})")
    if np.any(points_in_polygon(opposite, polygon)):
        raise GeometryError(f"{source}: the pharyngeal wall lies inside the velum")


def curved_channel(wall_points: FloatArray, opposite: FloatArray,
                   polygon: FloatArray | None = None, source: str = "channel") -> CurvedChannel:
    """Build the channel on the stations ``wall_points`` (2, n), upstream first.

    Parameters
    ----------
    wall_points : (2, n) array
        Stations on the deformable wall (m).
    opposite : (2, m) array
        The rigid opposite wall, an open polyline (m).
    polygon : (2, k) array, optional
        The solid's closed contour (m), to check that the gap segments run through the air.
    source : str
        Named in error messages.
    """
    w = np.asarray(wall_points, dtype=float)
    if w.ndim != 2 or w.shape[0] != 2 or w.shape[1] < 3:
        raise GeometryError(f"{source}: a channel needs at least 3 stations")
    q, h, seg, t = closest_points(w, opposite)
    last = opposite.shape[1] - 2
    at_end = ((seg == 0) & (t <= 0.0)) | ((seg == last) & (t >= 1.0))
    if np.any(at_end):
        i = int(np.argmax(at_end))
        raise GeometryError(
            f"{source}: the pharyngeal wall is too short: the point of it closest to the wall "
            f"station {i} ({w[0, i] * 1e3:.4g}, {w[1, i] * 1e3:.4g}) mm is its end point; extend "
            "it beyond the airway surface at both ends")
    if np.any(h <= 0):
        i = int(np.argmin(h))
        raise GeometryError(f"{source}: the pharyngeal wall touches the wall at station {i}")
    e = (q - w) / h
    if polygon is not None:
        frac = np.linspace(0.02, 1.0, 25)
        samples = w[:, :, None] + e[:, :, None] * (h[None, :, None] * frac[None, None, :])
        inside = points_in_polygon(samples.reshape(2, -1), polygon).reshape(w.shape[1], -1)
        if np.any(inside):
            i = int(np.argmax(inside.any(axis=1)))
            raise GeometryError(
                f"{source}: the gap from the airway surface at ({w[0, i] * 1e3:.4g}, "
                f"{w[1, i] * 1e3:.4g}) mm to the pharyngeal wall runs through the velum: the wall "
                "must face the airway surface")
    m = 0.5 * (w + q)
    dm = np.diff(m, axis=1)
    ds = np.hypot(*dm)
    if np.any(ds <= 1e-12 * max(float(np.max(h)), 1e-300)):
        i = int(np.argmin(ds))
        raise GeometryError(f"{source}: centreline points {i} and {i + 1} coincide")
    folds = np.sum(dm[:, 1:] * dm[:, :-1], axis=0) <= 0
    if np.any(folds):
        i = int(np.argmax(folds)) + 1
        raise GeometryError(
            f"{source}: the channel centreline folds back at station {i} "
            f"({m[0, i] * 1e3:.4g}, {m[1, i] * 1e3:.4g}) mm: the pharyngeal wall is too curved "
            "or too close for a gap h(s) to be defined there")
    s = np.concatenate([[0.0], np.cumsum(ds)])
    return CurvedChannel(w, q, e, h, m, s)


def place_opposite_wall(wall_points: FloatArray, opposite: FloatArray, gap_m: float,
                        tol_m: float = 1e-13, max_iter: int = 50) -> tuple[FloatArray, FloatArray]:
    """Translate the opposite wall so that ``min_i dist(w_i, wall) = gap_m``.

    The translation is along the gap direction ``e`` at the initial minimum, by secant steps.

    Returns
    -------
    (moved wall (2, m), translation (2,)) in m.
    """
    if not gap_m > 0:
        raise GeometryError(f"the gap at rest must be > 0, got {gap_m!r}")
    q, h, _, _ = closest_points(wall_points, opposite)
    i = int(np.argmin(h))
    if h[i] <= 0:
        raise GeometryError("the pharyngeal wall touches the velum")
    e = (q[:, i] - wall_points[:, i]) / h[i]

    def g(tau: float) -> float:
        return float(np.min(closest_points(wall_points, opposite + tau * e[:, None])[1])) - gap_m

    t0, f0 = 0.0, float(h[i]) - gap_m
    t1 = -f0
    f1 = g(t1)
    for _ in range(max_iter):
        if abs(f1) <= tol_m:
            break
        if f1 == f0:
            raise GeometryError("cannot place the pharyngeal wall at the requested gap")
        t0, t1, f0 = t1, t1 - f1 * (t1 - t0) / (f1 - f0), f1
        f1 = g(t1)
    else:
        raise GeometryError(f"placing the pharyngeal wall did not converge (gap error {f1:.3g} m)")
    return opposite + t1 * e[:, None], t1 * e
