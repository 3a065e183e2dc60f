"""Meshing a labelled contour with gmsh: curved quadratic triangles with named boundaries.

The contour (:class:`~airwayfsi.geometry.contour.LabelledContour`) is split at its corners and
label changes; each piece becomes a gmsh spline through its vertices, so the 6-node triangles'
mid-edge nodes lie on the curve. The boundary names of the returned ``skfem.MeshTri2`` are the
contour's labels present (``"attached"``, ``"airway"``, ``"other"``), taken from gmsh's physical
groups (no geometric test), so any contour shape is named exactly.
"""

from __future__ import annotations

import numpy as np
import skfem

from .contour import LabelledContour
from .mesh import _GMSH_LOCK, _quadratic_mesh, generate_quadratic, refine_around_point


def mesh_contour(
    contour: LabelledContour,
    size_min_m: float,
    size_max_m: float,
    refine_point_m: tuple[float, float] | None = None,
    refine_distance_m: float = 0.0,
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

    Returns
    -------
    skfem.MeshTri2
        Curved quadratic mesh whose boundaries are named by the contour's labels.
    """
    import gmsh

    if not 0 < size_min_m <= size_max_m:
        raise ValueError(
            f"mesh sizes must satisfy 0 < size_min_m <= size_max_m, got {size_min_m}, {size_max_m}")
    pts = contour.points_m
    n = contour.n
    breaks = sorted(set(contour.corners) | set(contour.label_changes()))
    if not breaks:
        breaks = [0]
    with _GMSH_LOCK:
        gmsh.initialize(interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.model.add("contour")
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
            if refine_point_m is None or refine_distance_m <= 0 or size_min_m == size_max_m:
                gmsh.option.setNumber("Mesh.MeshSizeMin", size_min_m)
                gmsh.option.setNumber("Mesh.MeshSizeMax", size_min_m)
            else:
                centre = geo.addPoint(float(refine_point_m[0]), float(refine_point_m[1]), 0.0)
                geo.synchronize()
                refine_around_point(centre, size_min_m, size_max_m, refine_distance_m)
            generate_quadratic()
            node_tags, coords, _ = gmsh.model.mesh.getNodes()
            etypes, _, enodes = gmsh.model.mesh.getElements(2)
            edges: dict[str, np.ndarray] = {}
            for name, g in groups.items():
                chunks = []
                for c in gmsh.model.getEntitiesForPhysicalGroup(1, g):
                    et, _, en = gmsh.model.mesh.getElements(1, int(c))
                    k = list(et).index(8)  # 3-node line
                    chunks.append(np.asarray(en[k], dtype=np.int64).reshape(-1, 3)[:, :2])
                edges[name] = np.vstack(chunks)
        finally:
            gmsh.finalize()
    k = list(etypes).index(9)  # 6-node triangle
    index = -np.ones(int(node_tags.max()) + 1, dtype=np.int64)
    index[node_tags.astype(np.int64)] = np.arange(node_tags.size)
    nodes = coords.reshape(-1, 3)[:, :2].T.copy()
    tri6 = index[enodes[k].astype(np.int64).reshape(-1, 6).T]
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
            raise RuntimeError(f"gmsh boundary {name!r} does not match the mesh facets")
        boundaries[name] = np.sort(order[pos])
    named = np.concatenate(list(boundaries.values()))
    if named.size != mesh.boundary_facets().size or np.unique(named).size != named.size:
        raise RuntimeError("the named boundaries do not cover the mesh boundary exactly once")
    return mesh.with_boundaries(boundaries)
