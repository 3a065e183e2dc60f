"""Plane polygons and polylines (arrays of shape (2, n), m): areas, lengths, intersections,
point location, closest points and the local thickness.

Pure functions of coordinate arrays; no file I/O. A closed polygon does not repeat its first
vertex; an open polyline is a chain of ``n − 1`` segments.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._types import FloatArray


def signed_area(points: FloatArray) -> float:
    """Signed area of the closed polygon ``points`` (2, n): > 0 if counter-clockwise."""
    x, y = points
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def perimeter(points: FloatArray) -> float:
    """Length of the closed polygon ``points`` (2, n)."""
    return float(np.sum(np.hypot(*(np.roll(points, -1, axis=1) - points))))


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """z-component of the cross product of 2D vectors (2, ...) (broadcasting)."""
    return np.asarray(a[0] * b[1] - a[1] * b[0])


def segment_intersections(p0: FloatArray, p1: FloatArray, q0: FloatArray, q1: FloatArray,
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``(i, j)`` of segments ``p0[:, i]–p1[:, i]`` and ``q0[:, j]–q1[:, j]`` that
    intersect or touch (closed segments; collinear overlaps count)."""
    ii: list[np.ndarray] = []
    jj: list[np.ndarray] = []
    chunk = max(1, 2_000_000 // max(q0.shape[1], 1))
    for start in range(0, p0.shape[1], chunk):
        a = p0[:, start:start + chunk, None]
        b = p1[:, start:start + chunk, None]
        c = q0[:, None, :]
        d = q1[:, None, :]
        r, s = b - a, d - c
        d1 = cross(r, c - a)
        d2 = cross(r, d - a)
        d3 = cross(s, a - c)
        d4 = cross(s, b - c)
        scale = np.maximum(np.hypot(*r) * np.hypot(*s), 1e-300)
        eps = 1e-12 * scale
        proper = (((d1 > eps) & (d2 < -eps)) | ((d1 < -eps) & (d2 > eps))) & (
            ((d3 > eps) & (d4 < -eps)) | ((d3 < -eps) & (d4 > eps)))

        def on(p: Any, q0_: Any, q1_: Any, dist: Any, eps: Any = eps) -> Any:
            return (np.abs(dist) <= eps) & (np.minimum(q0_[0], q1_[0]) - 1e-12 <= p[0]) & (
                p[0] <= np.maximum(q0_[0], q1_[0]) + 1e-12) & (
                np.minimum(q0_[1], q1_[1]) - 1e-12 <= p[1]) & (
                p[1] <= np.maximum(q0_[1], q1_[1]) + 1e-12)

        touch = on(c, a, b, d1) | on(d, a, b, d2) | on(a, c, d, d3) | on(b, c, d, d4)
        i, j = np.nonzero(proper | touch)
        ii.append(i + start)
        jj.append(j)
    return np.concatenate(ii), np.concatenate(jj)


def self_intersection(points: FloatArray) -> tuple[int, int] | None:
    """First pair of non-adjacent edges of the closed polygon that intersect, or None."""
    n = points.shape[1]
    p1 = np.roll(points, -1, axis=1)
    i, j = segment_intersections(points, p1, points, p1)
    gap = (j - i) % n
    bad = (i < j) & (gap != 1) & (gap != n - 1)
    if not np.any(bad):
        return None
    k = int(np.argmax(bad))
    return int(i[k]), int(j[k])


def points_in_polygon(x: FloatArray, polygon: FloatArray) -> np.ndarray:
    """Even-odd test: which points ``x`` (2, k) lie inside the closed polygon (2, n)."""
    px, py = polygon
    qx, qy = np.roll(px, -1), np.roll(py, -1)
    X, Y = x[0][:, None], x[1][:, None]
    crosses = (py[None, :] > Y) != (qy[None, :] > Y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = px[None, :] + (Y - py[None, :]) * (qx - px)[None, :] / (qy - py)[None, :]
    return np.asarray(np.sum(crosses & (xi > X), axis=1) % 2 == 1)


def closest_points(points: FloatArray, polyline: FloatArray,
                   ) -> tuple[FloatArray, FloatArray, np.ndarray, FloatArray]:
    """Closest points of an open polyline (2, m) to each of ``points`` (2, k).

    Returns ``(q, dist, segment, t)``: the closest points (2, k), their distances (k,), the
    segment index (k,) and the parameter ``t ∈ [0, 1]`` along that segment.
    """
    a = polyline[:, :-1]
    ab = np.diff(polyline, axis=1)
    ll = np.maximum(np.sum(ab * ab, axis=0), 1e-300)
    px = points[0][:, None] - a[0][None, :]
    py = points[1][:, None] - a[1][None, :]
    t = np.clip((px * ab[0] + py * ab[1]) / ll, 0.0, 1.0)
    dx = px - t * ab[0]
    dy = py - t * ab[1]
    d2 = dx * dx + dy * dy
    j = np.argmin(d2, axis=1)
    k = np.arange(points.shape[1])
    tj = t[k, j]
    q = a[:, j] + tj * ab[:, j]
    return q, np.sqrt(d2[k, j]), j, tj


def signed_distances(points: FloatArray, polyline: FloatArray, side: float = 1.0
                     ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Signed distances (k,) of ``points`` (2, k) to an open polyline (2, m): positive on the
    ``side`` of its direction (+1 left, −1 right), negative across it. Also returns the
    closest points (2, k) and their parameter ``t ∈ [0, 1]`` along their segments (k,)."""
    q, dist, seg, t = closest_points(points, polyline)
    tangent = np.diff(polyline, axis=1)[:, seg]
    r = points - q
    cross = tangent[0] * r[1] - tangent[1] * r[0]
    return np.asarray(np.where(cross * side < 0, -dist, dist)), q, t


def local_thickness(polygon: FloatArray) -> FloatArray:
    """Local thickness (m) at each vertex of a counter-clockwise polygon (2, n).

    The diameter ``2r`` of the largest disk inside the polygon that touches it at the vertex
    (shrinking ball: ``r = min_y |y − x|² / (2 (y − x)·n)`` over the other vertices ``y`` on the
    inner side of the inward normal ``n``).
    """
    t = np.roll(polygon, -1, axis=1) - np.roll(polygon, 1, axis=1)
    t /= np.hypot(*t)
    inward = np.vstack([-t[1], t[0]])  # left of a counter-clockwise tangent
    dx = polygon[0][None, :] - polygon[0][:, None]
    dy = polygon[1][None, :] - polygon[1][:, None]
    dn = dx * inward[0][:, None] + dy * inward[1][:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(dn > 1e-12 * np.sqrt(dx * dx + dy * dy), (dx * dx + dy * dy) / (2 * dn),
                     np.inf)
    return np.asarray(2.0 * np.min(r, axis=1))
