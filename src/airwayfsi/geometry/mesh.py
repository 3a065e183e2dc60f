"""Meshing with gmsh: curved quadratic triangles (``skfem.MeshTri2``) with named boundaries.

gmsh is driven through its API (no files). Quadratic (6-node) triangles put the edge mid-nodes
on the true curve, so the P2 geometry is curved.

* :func:`mesh_invitro`: the in-vitro cylinder's cross-section, boundaries ``"wetted"`` (upper
  half, in contact with the air) and ``"clamped"`` (lower half, in the rigid cradle);
* :func:`mesh_ring`: the in-vitro cylinder as a latex ring around its water core, boundaries
  ``"wetted"`` and ``"clamped"`` on the outer circle (as the disk's) and ``"cavity"`` (the
  inner circle, wetted by the water);
* :func:`mesh_ring_structured`: the same ring (same boundaries) as a structured polar grid,
  without gmsh: ``n_across`` cells through the wall, ``n_around`` around, each split into two
  triangles, every mid-node at its polar midpoint (on the circles for the arcs);
* :func:`mesh_contour`: the inside of a labelled contour
  (:class:`~airwayfsi.geometry.contour.LabelledContour`), split at its corners and label
  changes, each piece a gmsh spline through its vertices; the boundary names are the contour's
  labels present (``"attached"``, ``"airway"``, ``"other"``), taken from gmsh's physical groups
  (no geometric test), so any contour shape is named exactly.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np
import skfem

from .._types import FloatArray
from ..errors import AirwayFSIError, GeometryError, MeshError
from .contour import LabelledContour
from .invitro import InVitroGeometry, InVitroShellGeometry
from .polygon import points_in_polygon

_GMSH_LOCK = threading.Lock()  # gmsh keeps global state


def _quadratic_mesh(nodes: np.ndarray, tri6: np.ndarray) -> skfem.MeshTri2:
    """Build a MeshTri2 from gmsh nodes (2, N) and 6-node triangles (6, nt).

    The vertices become the linear mesh; the gmsh mid-edge nodes (order: edges 0–1, 1–2, 2–0)
    are then written into the P2 geometry dofs of the matching facets.
    """
    vert_ids = np.unique(tri6[:3])
    remap = -np.ones(nodes.shape[1], dtype=np.int64)
    remap[vert_ids] = np.arange(vert_ids.size)
    t = remap[tri6[:3]]
    p = nodes[:, vert_ids]
    # orient counter-clockwise
    d1 = p[:, t[1]] - p[:, t[0]]
    d2 = p[:, t[2]] - p[:, t[0]]
    flip = (d1[0] * d2[1] - d1[1] * d2[0]) < 0
    tri6 = tri6.copy()
    if np.any(flip):
        t[1, flip], t[2, flip] = t[2, flip].copy(), t[1, flip].copy()
        # edges 0-1 <-> 0-2 swap, 1-2 stays
        tri6[3, flip], tri6[5, flip] = tri6[5, flip].copy(), tri6[3, flip].copy()
    m1 = skfem.MeshTri1(np.ascontiguousarray(p), np.ascontiguousarray(t))
    m2 = skfem.MeshTri2.from_mesh(m1)
    mid = {}
    for (a, b), k in (((0, 1), 3), ((1, 2), 4), ((2, 0), 5)):
        va, vb = t[a], t[b]
        lo, hi = np.minimum(va, vb), np.maximum(va, vb)
        for i in range(t.shape[1]):
            mid[(int(lo[i]), int(hi[i]))] = int(tri6[k, i])
    doflocs = m2.doflocs.copy()
    facets = m2.facets
    fdofs = m2.dofs.facet_dofs[0]
    for f in range(facets.shape[1]):
        a, b = int(facets[0, f]), int(facets[1, f])
        key = (min(a, b), max(a, b))
        doflocs[:, fdofs[f]] = nodes[:, mid[key]]
    return skfem.MeshTri2(np.ascontiguousarray(doflocs), np.ascontiguousarray(m2.t), sort_t=False)


@contextmanager
def _gmsh_model(name: str, size_min_m: float, size_max_m: float) -> Iterator[None]:
    """A fresh gmsh model (under the lock: gmsh keeps global state), finalized on exit."""
    import gmsh

    if not 0 < size_min_m <= size_max_m:
        raise ValueError(
            f"mesh sizes must satisfy 0 < size_min_m <= size_max_m, got {size_min_m}, {size_max_m}")
    with _GMSH_LOCK:
        gmsh.initialize(interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.model.add(name)
            yield
        except AirwayFSIError:
            raise
        except Exception as err:  # gmsh reports its failures as a plain Exception
            raise MeshError(f"gmsh could not mesh the {name} geometry: {err}") from err
        finally:
            gmsh.finalize()


def _read_triangles6() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The current gmsh model's 2D mesh: nodes (2, N) in m, 6-node triangles (6, nt) as
    indices into the nodes, and the map from gmsh node tags to those indices."""
    import gmsh

    tags, coords, _ = gmsh.model.mesh.getNodes()
    etypes, _, enodes = gmsh.model.mesh.getElements(2)
    k = list(etypes).index(9)  # 6-node triangle
    index = -np.ones(int(tags.max()) + 1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(tags.size)
    nodes = coords.reshape(-1, 3)[:, :2].T.copy()
    tri6 = index[np.asarray(enodes[k], dtype=np.int64).reshape(-1, 6).T]
    return nodes, tri6, index


def size_field(distance_m: FloatArray, size_min_m: float, size_max_m: float,
               refine_distance_m: float) -> FloatArray:
    """The element size (m) of :func:`refine_around_point` at a distance (m) from the point:
    ``size_min_m`` up to ``refine_distance_m``, growing linearly to ``size_max_m`` at four
    times that distance."""
    if refine_distance_m <= 0:
        return np.full_like(np.asarray(distance_m, dtype=float), size_min_m)
    t = np.clip((np.asarray(distance_m) - refine_distance_m) / (3.0 * refine_distance_m), 0, 1)
    return np.asarray(size_min_m + t * (size_max_m - size_min_m))


def estimate_triangles(polygon_m: FloatArray, size_min_m: float, size_max_m: float,
                       refine_point_m: tuple[float, float] | None = None,
                       refine_distance_m: float = 0.0, samples: int = 100,
                       corner_points_m: Sequence[tuple[float, float]] = (),
                       corner_size_m: float = 0.0, corner_grading: float = 0.4) -> float:
    """About how many triangles gmsh makes in a polygon (2, n) for a size field, before meshing.

    ``N ≈ ∫ dA / (√3/4 s(x)²)``: the domain's area in units of the equilateral triangle of the
    local size ``s`` (:func:`size_field`, or ``size_min_m`` everywhere without a refinement
    point), by the midpoint rule on a ``samples × samples`` grid over the bounding box, and on
    a second grid as fine over the square of half-side ``4·refine_distance_m`` around the
    refinement point (so a zone smaller than the first grid's cells still counts). A grading
    towards boundary points (:func:`corner_size_field`) adds, per point, the count of a
    half-disk graded from ``corner_size_m`` to the local size ``s`` at ``r_s = s/grading``:
    ``π/(2·√3/4) (r₀²/h₀² + 2 ln(r_s/r₀)/g²)`` with ``r₀ = h₀/g`` (the grid, whose cells are
    coarser than the graded zone, counts it at the size ``s``). gmsh's counts are 0.93–1.15
    times it on the in-vitro and velum meshes (``tests/test_mesh_budget.py``; below 1 where a
    slow grading reaches beyond the domain).
    """
    tri = np.sqrt(3.0) / 4.0
    lo = polygon_m.min(axis=1)
    hi = polygon_m.max(axis=1)

    def cells(a: FloatArray, b: FloatArray) -> tuple[FloatArray, float]:
        hx, hy = (b - a) / samples
        xs = a[0] + hx * (np.arange(samples) + 0.5)
        ys = a[1] + hy * (np.arange(samples) + 0.5)
        gx, gy = np.meshgrid(xs, ys)
        pts = np.vstack([gx.ravel(), gy.ravel()])
        return pts[:, points_in_polygon(pts, polygon_m)], float(hx * hy)

    def local_size(p: FloatArray) -> FloatArray:
        if refine_point_m is None:
            return np.full(p.shape[1], size_min_m)
        c = np.asarray(refine_point_m, dtype=float)
        return size_field(np.hypot(p[0] - c[0], p[1] - c[1]), size_min_m, size_max_m,
                          refine_distance_m)

    def graded(point: tuple[float, float]) -> float:
        s = float(local_size(np.asarray(point, dtype=float).reshape(2, 1))[0])
        h0 = min(corner_size_m, s)
        r0, rs = h0 / corner_grading, s / corner_grading
        return float(np.pi / (2 * tri) * (1.0 / corner_grading**2
                                           + 2.0 * np.log(rs / r0) / corner_grading**2))

    extra = sum(graded(c) for c in corner_points_m) if corner_size_m > 0 else 0.0
    pts, area = cells(lo, hi)
    if refine_point_m is None:
        return float(pts.shape[1] * area / (tri * size_min_m**2)) + extra
    centre = np.asarray(refine_point_m, dtype=float)
    half = 4.0 * refine_distance_m

    def count(p: FloatArray, a: float) -> float:
        return float(np.sum(a / (tri * local_size(p) ** 2)))

    zone_lo, zone_hi = np.maximum(lo, centre - half), np.minimum(hi, centre + half)
    if half <= 0 or np.any(zone_hi <= zone_lo):
        return count(pts, area) + extra
    outside = np.any((pts < zone_lo[:, None]) | (pts > zone_hi[:, None]), axis=0)
    fine, fine_area = cells(zone_lo, zone_hi)
    return count(pts[:, outside], area) + count(fine, fine_area) + extra


def corner_size_field(distance_m: FloatArray, corner_size_m: float, grading: float,
                      size_max_m: float) -> FloatArray:
    """The element size (m) of :func:`grade_towards_points` at a distance (m) from the nearest
    graded point: ``h(r) = min(size_max_m, max(corner_size_m, grading·r))``, a geometric grading
    towards a corner where the displacement behaves like ``r^½`` (a clamped boundary meeting a
    loaded one)."""
    d = np.asarray(distance_m, dtype=float)
    return np.asarray(np.minimum(size_max_m, np.maximum(corner_size_m, grading * d)))


def _threshold(point_tags: Sequence[int], size_min_m: float, size_max_m: float,
               dist_min_m: float, dist_max_m: float) -> int:
    """A gmsh Threshold field on the distance to points: ``size_min_m`` up to ``dist_min_m``,
    linear to ``size_max_m`` at ``dist_max_m``."""
    import gmsh

    fld = gmsh.model.mesh.field
    dist = fld.add("Distance")
    fld.setNumbers(dist, "PointsList", list(point_tags))
    thr = fld.add("Threshold")
    fld.setNumber(thr, "InField", dist)
    fld.setNumber(thr, "SizeMin", size_min_m)
    fld.setNumber(thr, "SizeMax", size_max_m)
    fld.setNumber(thr, "DistMin", dist_min_m)
    fld.setNumber(thr, "DistMax", dist_max_m)
    return int(thr)


def refine_around_point(point_tag: int, size_min_m: float, size_max_m: float,
                        refine_distance_m: float) -> int:
    """In the current gmsh model: a size field of ``size_min_m`` within ``refine_distance_m`` of
    a point, growing linearly to ``size_max_m`` at four times that distance (its tag)."""
    return _threshold([point_tag], size_min_m, size_max_m, refine_distance_m,
                      4.0 * refine_distance_m)


def grade_towards_points(point_tags: Sequence[int], corner_size_m: float, grading: float,
                         size_max_m: float) -> int:
    """In the current gmsh model: the size field of :func:`corner_size_field` (its tag)."""
    return _threshold(point_tags, corner_size_m, size_max_m, corner_size_m / grading,
                      size_max_m / grading)


def set_background(fields: Sequence[int]) -> None:
    """The smallest of the size fields is the mesh size."""
    import gmsh

    fld = gmsh.model.mesh.field
    if len(fields) == 1:
        fld.setAsBackgroundMesh(fields[0])
        return
    low = fld.add("Min")
    fld.setNumbers(low, "FieldsList", list(fields))
    fld.setAsBackgroundMesh(low)


def generate_quadratic() -> None:
    """Mesh the current gmsh model in 2D (Frontal-Delaunay, sizes from the background field
    only) and raise it to order 2 (6-node triangles with mid-nodes on the curves)."""
    import gmsh

    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.model.mesh.generate(2)
    gmsh.model.mesh.setOrder(2)


def mesh_invitro(
    geometry: InVitroGeometry,
    size_min_m: float = 2.0e-4,
    size_max_m: float = 1.5e-3,
    refine_distance_m: float = 3.0e-3,
    corner_size_m: float = 0.0,
    corner_grading: float = 0.4,
) -> skfem.MeshTri2:
    """Mesh the cylinder's cross-section (a disk) with quadratic triangles.

    Parameters
    ----------
    geometry : InVitroGeometry
        Radius and position of the cylinder.
    size_min_m : float
        Element size (m) at the top of the cylinder, where the gap is narrowest.
    size_max_m : float
        Element size (m) away from it.
    refine_distance_m : float
        Distance (m) from the top over which the size stays ``size_min_m``; it then grows
        linearly to ``size_max_m`` at ``4 × refine_distance_m``.
    corner_size_m, corner_grading : float
        Grading towards the two clamp–wetted junctions (±R, R) from the centre
        (:func:`corner_size_field`); ``corner_size_m = 0``: none.

    Returns
    -------
    skfem.MeshTri2
        Curved quadratic mesh with boundaries ``"wetted"`` (y ≥ R) and ``"clamped"`` (y < R).
    """
    import gmsh

    r = geometry.radius_m
    cx, cy = geometry.centre_m
    with _gmsh_model("invitro", size_min_m, size_max_m):
        geo = gmsh.model.geo
        c = geo.addPoint(cx, cy, 0)
        pts = [geo.addPoint(cx + r * np.cos(a), cy + r * np.sin(a), 0)
               for a in (0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi)]
        top = pts[1]
        arcs = [geo.addCircleArc(pts[i], c, pts[(i + 1) % 4]) for i in range(4)]
        loop = geo.addCurveLoop(arcs)
        surf = geo.addPlaneSurface([loop])
        geo.synchronize()
        gmsh.model.addPhysicalGroup(1, arcs[:2], name="wetted")
        gmsh.model.addPhysicalGroup(1, arcs[2:], name="clamped")
        gmsh.model.addPhysicalGroup(2, [surf], name="solid")
        fields = [refine_around_point(top, size_min_m, size_max_m, refine_distance_m)]
        if corner_size_m > 0:
            fields.append(grade_towards_points([pts[0], pts[2]], corner_size_m, corner_grading,
                                               size_max_m))
        set_background(fields)
        generate_quadratic()
        nodes, tri6, _ = _read_triangles6()
    mesh = _quadratic_mesh(nodes, tri6)
    ymid = cy
    return mesh.with_boundaries(
        {"wetted": lambda x: x[1] >= ymid, "clamped": lambda x: x[1] < ymid})



#: Fewest elements across the ring's wall that :func:`mesh_ring` accepts.
MIN_ELEMENTS_ACROSS = 2


def mesh_ring(
    geometry: InVitroShellGeometry,
    size_min_m: float,
    size_max_m: float,
    refine_distance_m: float = 3.0e-3,
    corner_size_m: float = 0.0,
    corner_grading: float = 0.4,
) -> skfem.MeshTri2:
    """Mesh the latex ring ``R − t ≤ |x − c| ≤ R`` (c the centre) with quadratic triangles.

    Parameters
    ----------
    geometry : InVitroShellGeometry
        Outer radius R, thickness t and position of the ring.
    size_min_m, size_max_m : float
        Element size (m) at the top of the ring (the constriction) and away from it; both at
        most ``t / 2`` (two elements across the wall).
    refine_distance_m : float
        Distance (m) from the top kept at ``size_min_m``; the size grows linearly to
        ``size_max_m`` at four times it.
    corner_size_m, corner_grading : float
        Grading towards the clamp–wetted junctions (±R, R) from the centre, as for
        :func:`mesh_invitro`; ``corner_size_m = 0``: none.

    Returns
    -------
    skfem.MeshTri2
        Curved quadratic mesh (mid-nodes on both circles) with boundaries ``"wetted"`` (outer
        circle, y ≥ R), ``"clamped"`` (outer circle, y < R) and ``"cavity"`` (inner circle).

    Raises
    ------
    GeometryError
        If ``size_max_m`` or ``size_min_m`` exceeds ``t / MIN_ELEMENTS_ACROSS``: fewer than two
        elements across the wall do not resolve its bending.
    """
    import gmsh

    r, t = geometry.radius_m, geometry.thickness_m
    ri = geometry.inner_radius_m
    limit = t / MIN_ELEMENTS_ACROSS
    for name, size in (("size_max_m", size_max_m), ("size_min_m", size_min_m)):
        if size > limit * (1.0 + 1e-12):
            raise GeometryError(
                f"mesh {name} = {size:g} m is too coarse for a ring of thickness {t:g} m: at "
                f"least {MIN_ELEMENTS_ACROSS} elements across the wall need {name} <= "
                f"{limit:g} m")
    cx, cy = geometry.centre_m
    with _gmsh_model("ring", size_min_m, size_max_m):
        geo = gmsh.model.geo
        c = geo.addPoint(cx, cy, 0)
        angles = (0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi)
        outer = [geo.addPoint(cx + r * np.cos(a), cy + r * np.sin(a), 0) for a in angles]
        inner = [geo.addPoint(cx + ri * np.cos(a), cy + ri * np.sin(a), 0) for a in angles]
        arcs_o = [geo.addCircleArc(outer[i], c, outer[(i + 1) % 4]) for i in range(4)]
        arcs_i = [geo.addCircleArc(inner[i], c, inner[(i + 1) % 4]) for i in range(4)]
        surf = geo.addPlaneSurface([geo.addCurveLoop(arcs_o), geo.addCurveLoop(arcs_i)])
        geo.synchronize()
        gmsh.model.addPhysicalGroup(1, arcs_o[:2], name="wetted")
        gmsh.model.addPhysicalGroup(1, arcs_o[2:], name="clamped")
        gmsh.model.addPhysicalGroup(1, arcs_i, name="cavity")
        gmsh.model.addPhysicalGroup(2, [surf], name="solid")
        fields = [refine_around_point(outer[1], size_min_m, size_max_m, refine_distance_m)]
        if corner_size_m > 0:
            fields.append(grade_towards_points([outer[0], outer[2]], corner_size_m,
                                               corner_grading, size_max_m))
        set_background(fields)
        generate_quadratic()
        nodes, tri6, _ = _read_triangles6()
    mesh = _quadratic_mesh(nodes, tri6)
    r_mid = geometry.mid_radius_m

    def radius(x: FloatArray) -> FloatArray:
        return np.asarray(np.hypot(x[0] - cx, x[1] - cy))

    return mesh.with_boundaries({
        "wetted": lambda x: (radius(x) > r_mid) & (x[1] >= cy),
        "clamped": lambda x: (radius(x) > r_mid) & (x[1] < cy),
        "cavity": lambda x: radius(x) < r_mid})


def mesh_ring_structured(geometry: InVitroShellGeometry, n_across: int,
                         n_around: int) -> skfem.MeshTri2:
    r"""Mesh the latex ring ``R − t ≤ |x − c| ≤ R`` with a structured polar grid (no gmsh).

    The cells are the images of ``[r_i, r_{i+1}] × [θ_j, θ_{j+1}]`` under the polar map
    ``x = c + r (cos θ, sin θ)``, with ``r_i = R − t + i t / n_across`` and
    ``θ_j = 2π j / n_around``, each split into two quadratic triangles along the same diagonal.
    Every edge's mid-node is the image of the polar midpoint of its ends, so the arcs' mid-nodes
    lie on their circles (the P2 geometry of both circles is the circle's quadratic
    interpolant). The mesh is invariant under rotations by ``2π / n_around`` about the centre:
    an axisymmetric load keeps an axisymmetric response (to round-off), which a thin ring's
    buckling analysis needs (a perfect ring's pre-buckling path).

    Parameters
    ----------
    geometry : InVitroShellGeometry
        Outer radius R, thickness t and centre of the ring.
    n_across : int
        Cells through the wall, at least :data:`MIN_ELEMENTS_ACROSS`.
    n_around : int
        Cells around the ring, at least 8 and a multiple of 4 (the top, bottom and sides of the
        outer circle are vertices: the ends of ``"wetted"`` and ``"clamped"``, and the point
        supports of a free ring).

    Returns
    -------
    skfem.MeshTri2
        ``2 n_across n_around`` curved triangles with the boundaries of :func:`mesh_ring`:
        ``"wetted"`` (outer circle, y ≥ centre), ``"clamped"`` (outer circle, y < centre) and
        ``"cavity"`` (inner circle).

    Raises
    ------
    GeometryError
        If ``n_across`` or ``n_around`` is out of range.
    """
    if not (isinstance(n_across, int) and n_across >= MIN_ELEMENTS_ACROSS):
        raise GeometryError(f"n_across must be an integer >= {MIN_ELEMENTS_ACROSS} (cells "
                            f"through the wall), got {n_across!r}")
    if not (isinstance(n_around, int) and n_around >= 8 and n_around % 4 == 0):
        raise GeometryError(f"n_around must be an integer >= 8 and a multiple of 4, got "
                            f"{n_around!r}")
    return _polar_ring(geometry, n_across, 2.0 * np.pi * np.arange(n_around) / n_around)


def ring_angles_graded(radius_m: float, size_top_m: float, size_far_m: float,
                       refine_distance_m: float) -> FloatArray:
    r"""Angles (rad, increasing in [0, 2π)) of a polar ring grid graded towards its top.

    Along the upper half the cell length (arc length at radius ``radius_m``) is
    ``size_top_m`` within ``refine_distance_m`` of the top (θ = π/2) and grows linearly with
    the arc distance to ``size_far_m`` at four times it, as the size field of
    :func:`mesh_ring`; the lower half (the clamped cradle) has cells of ``size_far_m``. Each
    quarter's cells are scaled to fill it exactly, so 0, π/2, π and 3π/2 are grid angles (the
    ends of ``"wetted"`` and ``"clamped"``), and the grid is symmetric about the vertical.
    """
    if not 0 < size_top_m <= size_far_m:
        raise GeometryError(f"the ring's cell lengths must satisfy 0 < top ({size_top_m!r} m) "
                            f"<= far ({size_far_m!r} m)")
    quarter = 0.5 * np.pi * radius_m

    def size(s: float) -> float:
        if s <= refine_distance_m:
            return size_top_m
        f = min((s - refine_distance_m) / (3.0 * refine_distance_m), 1.0)
        return size_top_m + f * (size_far_m - size_top_m)

    s = [0.0]
    while s[-1] < quarter:
        s.append(s[-1] + size(s[-1]))
    if len(s) > 2 and (s[-1] - quarter) > 0.5 * (s[-1] - s[-2]):
        s.pop()  # the last cell would be less than half its length: merge it
    arc = np.asarray(s) * (quarter / s[-1])  # from the top (0) to the side (quarter)
    upper_right = 0.5 * np.pi - arc / radius_m  # π/2 down to 0
    n_low = max(2, int(np.ceil(quarter / size_far_m)))
    lower = np.pi + 0.5 * np.pi * np.arange(2 * n_low) / n_low  # π .. 2π (excluded)
    theta = np.concatenate([upper_right[::-1], (np.pi - upper_right[::-1])[::-1][1:], lower[1:]])
    return np.asarray(np.sort(np.unique(np.round(theta, 15))))


def mesh_ring_graded(geometry: InVitroShellGeometry, n_across: int, size_top_m: float,
                     size_far_m: float, refine_distance_m: float) -> skfem.MeshTri2:
    """Mesh the latex ring with a structured polar grid graded towards its top (no gmsh).

    ``n_across`` cells through the wall; the angles of :func:`ring_angles_graded` around (cell
    length ``size_top_m`` at the constriction, ``size_far_m`` far from it, which may be many
    times the wall's thickness: the cells are stretched along the ring, where the solution
    varies slowly, instead of isotropic triangles of the wall's half-thickness everywhere;
    ``size_far_m`` is capped where a cell's curved diagonal would bow by more than 0.2 of the
    radial cell size, ``R·sqrt(1.6 t / (n_across R))``).
    Otherwise as :func:`mesh_ring_structured` (the same boundaries, mid-nodes on the circles).
    """
    if not (isinstance(n_across, int) and n_across >= MIN_ELEMENTS_ACROSS):
        raise GeometryError(f"n_across must be an integer >= {MIN_ELEMENTS_ACROSS} (cells "
                            f"through the wall), got {n_across!r}")
    # a cell's diagonal follows the polar map, so it bows by its sagitta R Δθ²/8; beyond about a
    # quarter of the radial cell size the isoparametric map of the long cells is near-singular
    # (it failed at 0.4 of it, at 2.4 mm cells through a 0.3 mm wall): keep it to 0.2
    r = geometry.radius_m
    far = min(size_far_m, r * np.sqrt(1.6 * geometry.thickness_m / (n_across * r)))
    theta = ring_angles_graded(r, min(size_top_m, far), far, refine_distance_m)
    return _polar_ring(geometry, n_across, theta)


def _polar_ring(geometry: InVitroShellGeometry, n_across: int,
                theta: FloatArray) -> skfem.MeshTri2:
    """The polar grid of ``n_across`` radial cells and the angles ``theta`` (rad, increasing in
    [0, 2π)), each cell split into two quadratic triangles, mid-nodes at the polar midpoints."""
    n_around = int(theta.size)
    cx, cy = geometry.centre_m
    r_in, t = geometry.inner_radius_m, geometry.thickness_m
    radii = r_in + t * np.arange(n_across + 1) / n_across
    rr, tt = np.meshgrid(radii, theta, indexing="ij")  # vertex (i, j) -> i * n_around + j
    p = np.vstack([cx + (rr * np.cos(tt)).ravel(), cy + (rr * np.sin(tt)).ravel()])
    ii, jj = np.meshgrid(np.arange(n_across), np.arange(n_around), indexing="ij")
    i, j = ii.ravel(), jj.ravel()
    j1 = (j + 1) % n_around
    v00, v10 = i * n_around + j, (i + 1) * n_around + j
    v01, v11 = i * n_around + j1, (i + 1) * n_around + j1
    cells = np.hstack([np.vstack([v00, v10, v11]), np.vstack([v00, v11, v01])])
    m2 = skfem.MeshTri2.from_mesh(skfem.MeshTri1(p, cells.astype(np.int64)))
    # polar midpoint of each edge: mean radius, mean direction of the ends
    a, b = m2.facets
    r_v, th_v = rr.ravel(), tt.ravel()
    r_mid = 0.5 * (r_v[a] + r_v[b])
    direction = np.vstack([np.cos(th_v[a]) + np.cos(th_v[b]), np.sin(th_v[a]) + np.sin(th_v[b])])
    direction /= np.hypot(direction[0], direction[1])
    doflocs = m2.doflocs.copy()
    doflocs[:, m2.dofs.facet_dofs[0]] = np.array([[cx], [cy]]) + r_mid * direction
    mesh = skfem.MeshTri2(np.ascontiguousarray(doflocs), np.ascontiguousarray(m2.t),
                          sort_t=False)
    r_mid_wall = geometry.mid_radius_m

    def radius(x: FloatArray) -> FloatArray:
        return np.asarray(np.hypot(x[0] - cx, x[1] - cy))

    return mesh.with_boundaries({
        "wetted": lambda x: (radius(x) > r_mid_wall) & (x[1] >= cy),
        "clamped": lambda x: (radius(x) > r_mid_wall) & (x[1] < cy),
        "cavity": lambda x: radius(x) < r_mid_wall})


def mesh_contour(
    contour: LabelledContour,
    size_min_m: float,
    size_max_m: float,
    refine_point_m: tuple[float, float] | None = None,
    refine_distance_m: float = 0.0,
    corner_points_m: Sequence[tuple[float, float]] = (),
    corner_size_m: float = 0.0,
    corner_grading: float = 0.4,
) -> skfem.MeshTri2:
    """Mesh the inside of a counter-clockwise contour with quadratic triangles.

    Parameters
    ----------
    contour : LabelledContour
        Closed, validated contour (m); edges labelled.
    size_min_m, size_max_m : float
        Element size (m) within ``refine_distance_m`` of ``refine_point_m``, and far from it;
        it grows linearly up to ``4 × refine_distance_m``. Without a refinement point the size
        is ``size_min_m`` everywhere.
    refine_point_m : (float, float), optional
        Where the mesh is finest (e.g. the constriction).
    refine_distance_m : float
        Radius (m) kept at ``size_min_m``.
    corner_points_m : sequence of (float, float)
        Points (m) to grade towards (:func:`corner_size_field`), e.g. where a clamped boundary
        meets a loaded one; each must be a vertex of the contour.
    corner_size_m, corner_grading : float
        The grading's finest size (m) and rate (-); ``corner_size_m = 0``: none.

    Returns
    -------
    skfem.MeshTri2
        Curved quadratic mesh whose boundaries are named by the contour's labels.
    """
    import gmsh

    pts = contour.points_m
    n = contour.n
    breaks = sorted(set(contour.corners) | set(contour.label_changes()))
    if not breaks:
        breaks = [0]
    with _gmsh_model("contour", size_min_m, size_max_m):
        geo = gmsh.model.geo
        tags = [geo.addPoint(float(pts[0, i]), float(pts[1, i]), 0.0) for i in range(n)]
        curves: dict[str, list[int]] = {}
        loop: list[int] = []
        for a, b in zip(breaks, breaks[1:] + [breaks[0] + n], strict=True):
            idx = [tags[k % n] for k in range(a, b + 1)]
            c = geo.addLine(idx[0], idx[1]) if len(idx) == 2 else geo.addSpline(idx)
            loop.append(c)
            curves.setdefault(contour.labels[a % n], []).append(c)
        surf = geo.addPlaneSurface([geo.addCurveLoop(loop)])
        geo.synchronize()
        groups = {name: gmsh.model.addPhysicalGroup(1, cs, name=name)
                  for name, cs in curves.items()}
        gmsh.model.addPhysicalGroup(2, [surf], name="solid")
        uniform = refine_point_m is None or refine_distance_m <= 0 or size_min_m == size_max_m
        fields = []
        if not uniform:
            assert refine_point_m is not None
            centre = geo.addPoint(float(refine_point_m[0]), float(refine_point_m[1]), 0.0)
            geo.synchronize()
            fields.append(refine_around_point(centre, size_min_m, size_max_m, refine_distance_m))
        graded = [tags[int(np.argmin(np.hypot(pts[0] - c[0], pts[1] - c[1])))]
                  for c in corner_points_m] if corner_size_m > 0 else []
        if graded:
            fields.append(grade_towards_points(graded, corner_size_m, corner_grading,
                                               size_min_m if uniform else size_max_m))
        if fields:
            set_background(fields)
        else:
            gmsh.option.setNumber("Mesh.MeshSizeMin", size_min_m)
            gmsh.option.setNumber("Mesh.MeshSizeMax", size_min_m)
        generate_quadratic()
        nodes, tri6, index = _read_triangles6()
        edges: dict[str, np.ndarray] = {}
        for name, g in groups.items():
            chunks = []
            for c in gmsh.model.getEntitiesForPhysicalGroup(1, g):
                et, _, en = gmsh.model.mesh.getElements(1, int(c))
                k = list(et).index(8)  # 3-node line
                chunks.append(np.asarray(en[k], dtype=np.int64).reshape(-1, 3)[:, :2])
            edges[name] = np.vstack(chunks)
    mesh = _quadratic_mesh(nodes, tri6)
    # _quadratic_mesh numbers the vertices in increasing gmsh-node order
    vert_ids = np.unique(tri6[:3])
    remap = -np.ones(nodes.shape[1], dtype=np.int64)
    remap[vert_ids] = np.arange(vert_ids.size)
    nv = mesh.nvertices
    f = np.sort(mesh.facets, axis=0)
    codes = f[0].astype(np.int64) * nv + f[1]
    order = np.argsort(codes)
    boundaries: dict[str, np.ndarray] = {}
    for name, e in edges.items():
        v = np.sort(remap[index[e]].T, axis=0)
        want = v[0] * nv + v[1]
        pos = np.searchsorted(codes[order], want)
        if np.any(pos >= codes.size) or np.any(codes[order][np.minimum(pos, codes.size - 1)]
                                               != want):
            raise MeshError(f"gmsh boundary {name!r} does not match the mesh facets")
        boundaries[name] = np.sort(order[pos])
    named = np.concatenate(list(boundaries.values()))
    if named.size != mesh.boundary_facets().size or np.unique(named).size != named.size:
        raise MeshError("the named boundaries do not cover the mesh boundary exactly once")
    return mesh.with_boundaries(boundaries)
