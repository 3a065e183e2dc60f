"""Plane polygon helpers (geometry.polygon), on cases whose answers are known by hand."""

from __future__ import annotations

import numpy as np

from airwayfsi.geometry.polygon import (
    closest_points,
    perimeter,
    points_in_polygon,
    segment_intersections,
    self_intersection,
    signed_area,
)

SQUARE = np.array([[0.0, 1.0, 1.0, 0.0], [0.0, 0.0, 1.0, 1.0]])  # counter-clockwise


def test_area_and_perimeter_of_the_unit_square() -> None:
    assert signed_area(SQUARE) == 1.0 and signed_area(SQUARE[:, ::-1]) == -1.0
    assert perimeter(SQUARE) == 4.0


def test_segment_intersections_cross_touch_overlap_and_miss() -> None:
    """Crossing, touching at an end point and collinear overlap count; a parallel segment one
    micron away does not. Pairs come sorted by the first index."""
    p0 = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 2.0]])
    p1 = np.array([[2.0, 2.0, 2.0], [2.0, 1.0, 2.0]])
    q0 = np.array([[0.0, 2.0, 1.0, 0.0], [2.0, 1.0, 2.0, 1.0 + 1e-6]])
    q1 = np.array([[2.0, 3.0, 3.0, 2.0], [0.0, 1.0, 2.0, 1.0 + 1e-6]])
    i, j = segment_intersections(p0, p1, q0, q1)
    # p0 (diagonal) crosses q0 (anti-diagonal) and q3, touches q2 at (2, 2); p1 (y = 1)
    # crosses q0, touches q1 at its end, misses q3 (1e-6 above); p2 (y = 2) touches q0 at
    # (0, 2) and overlaps q2
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 0), (0, 2), (0, 3), (1, 0),
                                                              (1, 1), (2, 0), (2, 2)]


def test_self_intersection_names_the_crossing_edges() -> None:
    assert self_intersection(SQUARE) is None
    bow_tie = np.array([[0.0, 1.0, 1.0, 0.0], [0.0, 1.0, 0.0, 1.0]])
    assert self_intersection(bow_tie) == (0, 2)
    touching = np.array([[0.0, 2.0, 2.0, 1.0, 1.5, 1.0, 0.0],  # vertex 5 lies on edge 0
                         [0.0, 0.0, 2.0, 2.0, 1.0, 0.0, 2.0]])
    assert self_intersection(touching) == (0, 4)


def test_points_in_polygon_of_a_concave_polygon() -> None:
    ell = np.array([[0.0, 2.0, 2.0, 1.0, 1.0, 0.0], [0.0, 0.0, 1.0, 1.0, 2.0, 2.0]])
    pts = np.array([[0.5, 1.5, 1.5, 0.5, -0.1], [0.5, 0.5, 1.5, 1.5, 0.5]])
    assert points_in_polygon(pts, ell).tolist() == [True, True, False, True, False]


def test_closest_points_on_a_polyline() -> None:
    """Feet on a segment, at an interior vertex (the first of the two segments meeting there,
    t = 1) and past the end (t = 0 on the first segment)."""
    line = np.array([[0.0, 1.0, 1.0], [0.0, 0.0, 1.0]])
    pts = np.array([[0.5, 2.0, 1.5, -1.0], [0.5, 0.5, -0.5, 0.0]])
    q, d, seg, t = closest_points(pts, line)
    assert np.allclose(q, [[0.5, 1.0, 1.0, 0.0], [0.0, 0.5, 0.0, 0.0]])
    assert np.allclose(d, [0.5, 1.0, np.hypot(0.5, 0.5), 1.0])
    assert seg.tolist() == [0, 1, 0, 0]
    assert np.allclose(t, [0.5, 0.5, 1.0, 0.0])


def test_the_pairwise_and_r_tree_searches_find_the_same_closest_points() -> None:
    """Both nearest-segment searches of ``closest_points`` (pairwise NumPy below
    ``PAIRWISE_LIMIT``, shapely's R-tree above): the same segments, feet and distances on a
    wavy polyline, for random points and for points placed exactly on its vertices (two
    equally near segments: the first, t = 1)."""
    from airwayfsi.geometry import polygon

    rng = np.random.default_rng(7)
    x = np.linspace(0.0, 1.0, 60)
    line = np.vstack([x, 0.1 * np.sin(9 * x)])
    pts = np.hstack([rng.uniform(-0.2, 1.2, (2, 300)), line[:, 1:-1] + [[0.0], [0.05]],
                     line[:, 5:40]])
    limit = polygon.PAIRWISE_LIMIT
    try:
        polygon.PAIRWISE_LIMIT = 0
        rtree = closest_points(pts, line)
        polygon.PAIRWISE_LIMIT = pts.shape[1] * line.shape[1]
        pairwise = closest_points(pts, line)
    finally:
        polygon.PAIRWISE_LIMIT = limit
    assert np.array_equal(rtree[2], pairwise[2])
    for a, b in zip(rtree, pairwise, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)
    on_vertex = pairwise[1][-35:]
    assert np.all(on_vertex == 0.0)


def test_the_numba_and_numpy_pairwise_searches_find_the_same_segments() -> None:
    """The compiled pairwise search (:mod:`airwayfsi.geometry._numba_polygon`: bounding boxes
    passed over, each point started from the last one's segment) against the NumPy one it
    replaces: the same segment for random points, for ordered stations near the wall, and for
    points exactly on its vertices (two equally near segments: the first)."""
    from airwayfsi.geometry import polygon

    rng = np.random.default_rng(11)
    x = np.linspace(0.0, 1.0, 121)
    line = np.vstack([x, 0.1 * np.sin(9 * x)])
    s = np.linspace(-0.1, 1.1, 150)
    sets = [rng.uniform(-0.2, 1.2, (2, 300)), np.vstack([s, 0.1 * np.sin(9 * s) + 0.01]),
            line[:, ::-1].copy(), line[:, 1:-1] + [[0.0], [0.05]]]
    a, ab = line[:, :-1], np.diff(line, axis=1)
    ll = np.maximum(np.sum(ab * ab, axis=0), 1e-300)
    for pts in sets:
        np.testing.assert_array_equal(polygon._nearest_segments_numba(pts, a, ab, ll),
                                      polygon._nearest_segments_pairwise(pts, a, ab, ll))
    # a closed-ish wall folded back on itself (many overlapping bounding boxes)
    t = np.linspace(0.0, 2 * np.pi, 90)
    fold = np.vstack([np.cos(t) * (1 + 0.3 * np.cos(5 * t)), np.sin(t)])
    a, ab = fold[:, :-1], np.diff(fold, axis=1)
    ll = np.maximum(np.sum(ab * ab, axis=0), 1e-300)
    pts = rng.uniform(-1.5, 1.5, (2, 400))
    np.testing.assert_array_equal(polygon._nearest_segments_numba(pts, a, ab, ll),
                                  polygon._nearest_segments_pairwise(pts, a, ab, ll))
