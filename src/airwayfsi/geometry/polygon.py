"""Plane polygons and polylines (arrays of shape (2, n), m): areas, lengths, intersections,
point location, closest points and the local thickness.

Pure functions of coordinate arrays; no file I/O. A closed polygon does not repeat its first
vertex; an open polyline is a chain of ``n − 1`` segments.

The predicates and searches (segment intersections, simplicity, point in polygon, the nearest
segment of many points) are shapely's (GEOS: exact predicates, R-trees); the nearest segment of
a few points to a short polyline is a pairwise NumPy search (:data:`PAIRWISE_LIMIT`: there
shapely's cost is making its geometry objects); the signed area and the perimeter stay
one-line NumPy formulas (shapely's area has no sign), and the local thickness (a
shrinking-ball radius per vertex) has no shapely equivalent.
"""

from __future__ import annotations

import numpy as np
import shapely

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


def _segments(p0: FloatArray, p1: FloatArray) -> np.ndarray:
    """Shapely line strings of the segments ``p0[:, i]–p1[:, i]`` (2, n each)."""
    coords = np.stack([np.asarray(p0, dtype=float).T, np.asarray(p1, dtype=float).T], axis=1)
    return np.asarray(shapely.linestrings(coords))


def segment_intersections(p0: FloatArray, p1: FloatArray, q0: FloatArray, q1: FloatArray,
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``(i, j)`` of segments ``p0[:, i]–p1[:, i]`` and ``q0[:, j]–q1[:, j]`` that
    intersect or touch (closed segments; collinear overlaps count), sorted by ``i`` then ``j``.

    Shapely's exact predicate ``intersects`` on the candidates of an R-tree of the ``q``
    segments (no tolerance: a shared end point touches, a gap of one ulp does not).
    """
    if p0.shape[1] == 0 or q0.shape[1] == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    tree = shapely.STRtree(_segments(q0, q1))
    i, j = tree.query(_segments(p0, p1), predicate="intersects")
    order = np.lexsort((j, i))
    return np.asarray(i[order], dtype=np.int64), np.asarray(j[order], dtype=np.int64)


def self_intersection(points: FloatArray) -> tuple[int, int] | None:
    """First pair ``(i, j)``, ``i < j``, of non-adjacent edges of the closed polygon (2, n) that
    intersect or touch, or None (shapely: a simple ring has none)."""
    n = points.shape[1]
    if shapely.is_simple(shapely.linearrings(np.asarray(points, dtype=float).T)):
        return None
    p1 = np.roll(points, -1, axis=1)
    i, j = segment_intersections(points, p1, points, p1)
    gap = (j - i) % n
    bad = (i < j) & (gap != 1) & (gap != n - 1)
    if not np.any(bad):
        return None  # only adjacent edges overlap (a spike), as before
    k = int(np.argmax(bad))
    return int(i[k]), int(j[k])


def points_in_polygon(x: FloatArray, polygon: FloatArray) -> np.ndarray:
    """Which points ``x`` (2, k) lie strictly inside the simple closed polygon (2, n)
    (shapely's ``contains_xy``; points on the boundary are outside)."""
    poly = shapely.polygons(np.asarray(polygon, dtype=float).T)
    shapely.prepare(poly)
    return np.asarray(shapely.contains_xy(poly, x[0], x[1]), dtype=bool)


#: Largest ``points × segments`` for which :func:`closest_points` compares every pair with
#: NumPy instead of querying shapely's R-tree. Below it the pairwise search is the faster one
#: (a coupled solve asks for the gaps of ~150 stations to a ~120-segment wall thousands of
#: times: 0.15 ms against shapely's 2.6 ms a call, whose cost is building the geometry
#: objects); above it the R-tree's O(k log m) wins.
PAIRWISE_LIMIT = 1_000_000

#: The pairwise search's implementation: ``"numba"`` (:mod:`._numba_polygon`, one point at a
#: time: 35 µs against NumPy's 100–110 µs for 150 stations and 120 segments, measured once,
#: benchmarks/RESULTS.md §12) or ``"numpy"`` (the reference the tests compare it with; the
#: same segments).
PAIRWISE_BACKEND = "numba"


def closest_points(points: FloatArray, polyline: FloatArray,
                   ) -> tuple[FloatArray, FloatArray, np.ndarray, FloatArray]:
    """Closest points of an open polyline (2, m) to each of ``points`` (2, k).

    Returns ``(q, dist, segment, t)``: the closest points (2, k), their distances (k,), the
    segment index (k,) and the parameter ``t ∈ [0, 1]`` along that segment (of equally near
    segments the first). The nearest segment is found by comparing every pair when
    ``k·(m − 1) ≤`` :data:`PAIRWISE_LIMIT`, otherwise by shapely's R-tree query; the foot
    point on it is evaluated here so that ``q`` lies exactly on that segment.
    """
    pts = np.asarray(points, dtype=float)
    a = polyline[:, :-1]
    ab = np.diff(polyline, axis=1)
    k = pts.shape[1]
    if k == 0:
        return np.zeros((2, 0)), np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0)
    ll = np.maximum(np.sum(ab * ab, axis=0), 1e-300)
    if k * a.shape[1] <= PAIRWISE_LIMIT:
        j = (_nearest_segments_numba(pts, a, ab, ll) if PAIRWISE_BACKEND == "numba"
             else _nearest_segments_pairwise(pts, a, ab, ll))
    else:
        j = _nearest_segments_rtree(pts, polyline)
    aj, abj = a[:, j], ab[:, j]
    t = np.clip(np.sum((pts - aj) * abj, axis=0) / ll[j], 0.0, 1.0)
    q = aj + t * abj
    return q, np.hypot(*(pts - q)), j, t


def _nearest_segments_pairwise(pts: FloatArray, a: FloatArray, ab: FloatArray,
                               ll: FloatArray) -> np.ndarray:
    """Index (k,) of the segment ``a + t·ab`` nearest to each point (2, k), every pair
    compared: the first segment whose squared distance is within round-off (1e-12 relative)
    of the smallest, so that a point nearest to a shared vertex gets the segment before it,
    as from the R-tree (whose exact distances are equal there)."""
    dx = pts[0][:, None] - a[0][None, :]  # (k, m)
    dy = pts[1][:, None] - a[1][None, :]
    t = np.clip((dx * ab[0] + dy * ab[1]) / ll, 0.0, 1.0)
    rx = dx - t * ab[0]
    ry = dy - t * ab[1]
    d2 = rx * rx + ry * ry
    near = d2 <= np.min(d2, axis=1, keepdims=True) * (1.0 + 1e-12)
    return np.asarray(np.argmax(near, axis=1), dtype=np.int64)


def _nearest_segments_numba(pts: FloatArray, a: FloatArray, ab: FloatArray,
                            ll: FloatArray) -> np.ndarray:
    """:func:`_nearest_segments_pairwise` by the numba kernel (:mod:`._numba_polygon`)."""
    from . import _numba_polygon

    out = np.empty(pts.shape[1], dtype=np.int64)
    c = np.ascontiguousarray
    _numba_polygon.nearest(c(pts[0], dtype=float), c(pts[1], dtype=float), c(a[0]), c(a[1]),
                           c(ab[0]), c(ab[1]), c(ll), np.empty(a.shape[1]), out)
    return out


def _nearest_segments_rtree(pts: FloatArray, polyline: FloatArray) -> np.ndarray:
    """Index (k,) of the segment nearest to each point (2, k): shapely's R-tree
    ``query_nearest`` (of equally near segments the first)."""
    k = pts.shape[1]
    tree = shapely.STRtree(_segments(polyline[:, :-1], polyline[:, 1:]))
    src, seg = tree.query_nearest(shapely.points(pts.T), all_matches=True)
    order = np.lexsort((seg, src))
    src, seg = src[order], seg[order]
    first = np.ones(src.size, dtype=bool)
    first[1:] = src[1:] != src[:-1]
    j = np.empty(k, dtype=np.int64)
    j[src[first]] = seg[first]
    return j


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
