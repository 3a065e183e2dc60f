r"""The elastic flag of the Turek–Hron benchmarks (CSM tests), meshed with gmsh.

Turek & Hron (2006): a flag of length 0.35 m and thickness 0.02 m attached to a rigid
cylinder of radius 0.05 m centred at (0.2, 0.2) m. Its corners on the cylinder are at
``x = 0.2 + sqrt(0.05² − 0.01²) = 0.24899`` m, so the flag is the rectangle
:math:`[0.24899, 0.6] \times [0.19, 0.21]` m, clamped on its left end. The reference point
A = (0.6, 0.2) m (mid-point of the free end) is always a mesh vertex.

The benchmark's clamped end is, strictly, the arc of the cylinder between the two corners
(it bulges 1 mm into the flag at mid-thickness). :func:`mesh_turek_hron_flag` meshes the
straight end by default and the arc with ``curved_clamp=True``.

gmsh is driven exactly as in :mod:`.mesh` (one fresh, quiet model under the module's lock,
finalized on exit; 6-node triangles read into a :class:`skfem.MeshTri2`). Pure: no files.
"""

from __future__ import annotations

import math

import numpy as np
import skfem

from .mesh import _gmsh_model, _quadratic_mesh, _read_triangles6, generate_quadratic

__all__ = [
    "CYLINDER_CENTRE_M",
    "CYLINDER_RADIUS_M",
    "FLAG_X_M",
    "FLAG_Y_M",
    "POINT_A_M",
    "mesh_turek_hron_flag",
]

#: x-range of the flag (m): from the cylinder to the free end.
FLAG_X_M = (0.24899, 0.6)
#: y-range of the flag (m).
FLAG_Y_M = (0.19, 0.21)
#: Centre and radius of the rigid cylinder the flag is attached to (m).
CYLINDER_CENTRE_M = (0.2, 0.2)
CYLINDER_RADIUS_M = 0.05
#: The benchmark's reference point A (m), the middle of the free end.
POINT_A_M = (0.6, 0.2)


def mesh_turek_hron_flag(size_m: float = 5.0e-3, structured: bool = True,
                         curved_clamp: bool = False) -> skfem.MeshTri2:
    """Mesh the Turek–Hron flag with quadratic triangles.

    Parameters
    ----------
    size_m
        Element size (m), ``0 < size_m <= 0.02``. Structured: the flag is divided into
        ``round(0.35 / size_m)`` by ``2 ceil(0.01 / size_m)`` quadrilaterals (an even number
        across, so that A is a vertex), each split into two triangles (alternating
        diagonals); unstructured: gmsh's Frontal-Delaunay with that size everywhere.
    structured
        Transfinite (structured) mesh, whose refinements are self-similar (clean convergence
        orders); otherwise unstructured.
    curved_clamp
        Clamp the flag along the cylinder's arc (radius 0.05 m about (0.2, 0.2) m) instead of
        the straight segment ``x = 0.24899`` m; the P2 geometry nodes then lie on the arc.

    Returns
    -------
    skfem.MeshTri2
        Boundaries ``"clamped"`` (the end on the cylinder), ``"bottom"`` (y = 0.19 m),
        ``"top"`` (y = 0.21 m) and ``"tip"`` (x = 0.6 m, the free end); coordinates in m.

    Raises
    ------
    ValueError
        If ``size_m`` is outside ``(0, 0.02]``.
    airwayfsi.errors.MeshError
        If gmsh fails.
    """
    import gmsh

    size = float(size_m)
    if not (math.isfinite(size) and 0.0 < size <= 0.02):
        raise ValueError(f"size_m must satisfy 0 < size_m <= 0.02 (m), got {size_m!r}")
    (x0, x1), (y0, y1) = FLAG_X_M, FLAG_Y_M
    ya = POINT_A_M[1]
    nx = max(1, round((x1 - x0) / size))
    ny_half = max(1, math.ceil(0.5 * (y1 - y0) / size))
    with _gmsh_model("turek-hron flag", size, size):
        geo = gmsh.model.geo
        p_bl, p_br = geo.addPoint(x0, y0, 0.0), geo.addPoint(x1, y0, 0.0)
        p_a = geo.addPoint(x1, ya, 0.0)
        p_tr, p_tl = geo.addPoint(x1, y1, 0.0), geo.addPoint(x0, y1, 0.0)
        bottom = geo.addLine(p_bl, p_br)
        tip_low, tip_high = geo.addLine(p_br, p_a), geo.addLine(p_a, p_tr)
        top = geo.addLine(p_tr, p_tl)
        if curved_clamp:
            centre = geo.addPoint(*CYLINDER_CENTRE_M, 0.0)
            clamp = geo.addCircleArc(p_tl, centre, p_bl)
        else:
            clamp = geo.addLine(p_tl, p_bl)
        surf = geo.addPlaneSurface([geo.addCurveLoop([bottom, tip_low, tip_high, top, clamp])])
        if structured:
            geo.mesh.setTransfiniteCurve(bottom, nx + 1)
            geo.mesh.setTransfiniteCurve(top, nx + 1)
            geo.mesh.setTransfiniteCurve(tip_low, ny_half + 1)
            geo.mesh.setTransfiniteCurve(tip_high, ny_half + 1)
            geo.mesh.setTransfiniteCurve(clamp, 2 * ny_half + 1)
            geo.mesh.setTransfiniteSurface(surf, "Alternate", [p_bl, p_br, p_tr, p_tl])
        geo.synchronize()
        gmsh.model.addPhysicalGroup(2, [surf], name="flag")
        gmsh.option.setNumber("Mesh.MeshSizeMin", size)
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        generate_quadratic()
        nodes, tri6, _ = _read_triangles6()
    mesh = _quadratic_mesh(nodes, tri6)
    tol = 1e-6 * size
    cx, cy = CYLINDER_CENTRE_M

    def on_clamp(x: np.ndarray) -> np.ndarray:
        if curved_clamp:  # facet midpoints (chords) lie inside the arc by the sagitta
            return np.asarray(np.hypot(x[0] - cx, x[1] - cy) < CYLINDER_RADIUS_M + 0.01 * size)
        return np.asarray(x[0] < x0 + tol)

    return mesh.with_boundaries({
        "clamped": on_clamp,
        "bottom": lambda x: np.abs(x[1] - y0) < tol,
        "top": lambda x: np.abs(x[1] - y1) < tol,
        "tip": lambda x: x[0] > x1 - tol,
    })
