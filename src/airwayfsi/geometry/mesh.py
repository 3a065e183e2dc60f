"""Meshing with gmsh: curved quadratic triangles (``skfem.MeshTri2``) with named boundaries.

gmsh is driven through its API (no files). Quadratic (6-node) triangles put the edge mid-nodes
on the true curve, so the P2 geometry is curved. Boundaries are named on the scikit-fem mesh:
``"wetted"`` (upper half of the cylinder, in contact with the air) and ``"clamped"`` (lower half,
in the rigid cradle).
"""

from __future__ import annotations

import threading

import numpy as np
import skfem

from .invitro import InVitroGeometry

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


def refine_around_point(point_tag: int, size_min_m: float, size_max_m: float,
                        refine_distance_m: float) -> None:
    """In the current gmsh model: element size ``size_min_m`` within ``refine_distance_m`` of a
    point, growing linearly to ``size_max_m`` at four times that distance."""
    import gmsh

    fld = gmsh.model.mesh.field
    dist = fld.add("Distance")
    fld.setNumbers(dist, "PointsList", [point_tag])
    thr = fld.add("Threshold")
    fld.setNumber(thr, "InField", dist)
    fld.setNumber(thr, "SizeMin", size_min_m)
    fld.setNumber(thr, "SizeMax", size_max_m)
    fld.setNumber(thr, "DistMin", refine_distance_m)
    fld.setNumber(thr, "DistMax", 4.0 * refine_distance_m)
    fld.setAsBackgroundMesh(thr)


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

    Returns
    -------
    skfem.MeshTri2
        Curved quadratic mesh with boundaries ``"wetted"`` (y ≥ R) and ``"clamped"`` (y < R).
    """
    import gmsh

    if not 0 < size_min_m <= size_max_m:
        raise ValueError(
            f"mesh sizes must satisfy 0 < size_min_m <= size_max_m, got {size_min_m}, {size_max_m}")
    r = geometry.radius_m
    cx, cy = geometry.centre_m
    with _GMSH_LOCK:
        gmsh.initialize(interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.model.add("invitro")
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
            refine_around_point(top, size_min_m, size_max_m, refine_distance_m)
            generate_quadratic()
            tags, coords, _ = gmsh.model.mesh.getNodes()
            etypes, _, enodes = gmsh.model.mesh.getElements(2)
        finally:
            gmsh.finalize()
    k = list(etypes).index(9)  # 6-node triangle
    index = -np.ones(int(tags.max()) + 1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(tags.size)
    nodes = coords.reshape(-1, 3)[:, :2].T.copy()
    tri6 = index[enodes[k].astype(np.int64).reshape(-1, 6).T]
    mesh = _quadratic_mesh(nodes, tri6)
    ymid = cy
    return mesh.with_boundaries(
        {"wetted": lambda x: x[1] >= ymid, "clamped": lambda x: x[1] < ymid})
