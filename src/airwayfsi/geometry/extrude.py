r"""A 2D cross-section mesh extruded along ``z`` into curved quadratic tetrahedra.

A triangle ``(a, b, c)`` of the cross-section (vertex indices ``a < b < c``) between the levels
``z_k`` and ``z_{k+1}`` is a prism, split into three tetrahedra

.. math::

    (a_0, b_0, c_0, c_1), \quad (a_0, b_0, b_1, c_1), \quad (a_0, a_1, b_1, c_1)

(subscript 0: level ``k``, 1: level ``k+1``). Each quadrilateral side face of the prism is cut
by the diagonal from its lower-index vertex at the bottom to its higher-index vertex at the top,
a rule that depends on the face alone, so neighbouring prisms cut their common face alike and
the mesh is conforming.

Quadratic geometry: the midpoint of an edge whose ends project onto the cross-section's edge
``(p, q)`` is the cross-section's (curved, for a :class:`skfem.MeshTri2`) midpoint of that edge
at the mean height; an edge along ``z`` is straight. A cylinder's curved surface is therefore
represented exactly at every geometry node, and every vertex level ``z_k`` holds the
cross-section's P2 nodes (its vertices and edge midpoints) as they are.

Boundaries: each named boundary of the cross-section becomes the side surface swept by its
edges (same name), plus ``"end_lo"`` (``z = z_0``) and ``"end_hi"`` (``z = z_L``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import skfem

from .._types import FloatArray
from ..errors import GeometryError

__all__ = ["extrude_mesh"]


def _pair_lookup(pairs: np.ndarray, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """Sorted keys ``lo·nv + hi`` of vertex pairs (2, n) and the order that sorts them."""
    lo, hi = np.minimum(pairs[0], pairs[1]), np.maximum(pairs[0], pairs[1])
    keys = lo.astype(np.int64) * nv + hi
    order = np.argsort(keys)
    return keys[order], order


def _find_pairs(sorted_keys: np.ndarray, order: np.ndarray, a: np.ndarray, b: np.ndarray,
                nv: int) -> np.ndarray:
    """Indices of the pairs ``(a, b)`` (either order) in the table of :func:`_pair_lookup`."""
    keys = np.minimum(a, b).astype(np.int64) * nv + np.maximum(a, b)
    pos = np.clip(np.searchsorted(sorted_keys, keys), 0, sorted_keys.size - 1)
    if not np.all(sorted_keys[pos] == keys):
        raise GeometryError("extrusion: an edge of the prisms is not an edge of the "
                            "cross-section (the cross-section mesh is not conforming)")
    return order[pos]


def extrude_mesh(section: skfem.MeshTri1, z_levels_m: FloatArray) -> skfem.MeshTet2:
    """Extrude a triangular cross-section mesh along ``z`` (see the module docstring).

    Parameters
    ----------
    section : skfem.MeshTri1 or skfem.MeshTri2
        Cross-section in (x, y) (m) with named boundaries (facet index arrays).
    z_levels_m : (L+1,) array
        Strictly increasing levels (m), ``L ≥ 1``.

    Returns
    -------
    skfem.MeshTet2
        ``3·L·ntriangles`` quadratic tetrahedra; boundaries: the section's names (side
        surfaces), ``"end_lo"`` and ``"end_hi"``.

    Raises
    ------
    GeometryError
        If the levels are not strictly increasing (at least two) or the section has no
        triangles.
    """
    z = np.asarray(z_levels_m, dtype=float)
    if z.ndim != 1 or z.size < 2 or not np.all(np.isfinite(z)) or np.any(np.diff(z) <= 0):
        raise GeometryError(f"extrusion: z_levels_m must be at least two strictly increasing "
                            f"finite levels, got {z!r}")
    if not isinstance(section, skfem.MeshTri1) or section.nelements == 0:
        raise GeometryError("extrusion: the cross-section must be a non-empty triangular mesh")
    nv, n_layers = int(section.nvertices), z.size - 1
    p2 = section.p[:, :nv]
    tri = np.sort(section.t, axis=0)  # a < b < c
    a, b, c = tri
    tets = []
    for k in range(n_layers):
        lo, hi = k * nv, (k + 1) * nv
        tets += [np.vstack([a + lo, b + lo, c + lo, c + hi]),
                 np.vstack([a + lo, b + lo, b + hi, c + hi]),
                 np.vstack([a + lo, a + hi, b + hi, c + hi])]
    t = np.hstack(tets)
    points = np.vstack([np.tile(p2, n_layers + 1), np.repeat(z, nv)])
    d1, d2, d3 = (points[:, t[i]] - points[:, t[0]] for i in (1, 2, 3))
    flip = np.einsum("ij,ij->j", np.cross(d1, d2, axis=0), d3) < 0  # positive orientation
    t[2, flip], t[3, flip] = t[3, flip].copy(), t[2, flip].copy()
    linear = skfem.MeshTet1(np.ascontiguousarray(points), np.ascontiguousarray(t), sort_t=False)
    quad = skfem.MeshTet2.from_mesh(linear)

    # geometry nodes of the edges: the section's (curved) midpoints at the mean height
    edges = quad.edges
    e2 = edges % nv
    ze = 0.5 * (points[2, edges[0]] + points[2, edges[1]])
    mid_xy = 0.5 * (p2[:, e2[0]] + p2[:, e2[1]])
    slanted = e2[0] != e2[1]
    if isinstance(section, skfem.MeshTri2):
        keys, order = _pair_lookup(section.facets, nv)
        f = _find_pairs(keys, order, e2[0, slanted], e2[1, slanted], nv)
        mid_xy[:, slanted] = section.doflocs[:, section.dofs.facet_dofs[0, f]]
    doflocs = quad.doflocs.copy()
    doflocs[:, quad.dofs.edge_dofs[0]] = np.vstack([mid_xy, ze])

    # boundaries: the ends by level, the sides by the section's edge they sweep
    bfacets = quad.boundary_facets()
    fv = quad.facets[:, bfacets]
    fz = points[2, fv]
    lower = np.all(fz == z[0], axis=0)
    upper = np.all(fz == z[-1], axis=0)
    side = ~(lower | upper)
    boundaries: dict[str, np.ndarray] = {"end_lo": bfacets[lower], "end_hi": bfacets[upper]}
    if section.boundaries:
        sv = np.sort(fv[:, side] % nv, axis=0)  # two distinct section vertices per side facet
        pa = sv[0]
        pb = np.where(sv[1] != sv[0], sv[1], sv[2])
        keys, order = _pair_lookup(section.facets, nv)
        f2 = _find_pairs(keys, order, pa, pb, nv)
        owner = -np.ones(section.nfacets, dtype=np.int64)
        names = sorted(section.boundaries)
        for i, name in enumerate(names):
            owner[np.asarray(section.boundaries[name])] = i
        which = owner[f2]
        side_facets = bfacets[side]
        for i, name in enumerate(names):
            boundaries[name] = side_facets[which == i]
    return replace(quad, doflocs=doflocs, _boundaries=boundaries)


def tube_levels(width_m: float, n_strips: int, layers_per_strip: int
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The spanwise levels of the in-vitro tube across a pipe of width ``W``.

    The tube spans ``−W/2 ≤ z ≤ W/2``, cut into ``n_strips`` strips of equal width, each of
    ``layers_per_strip`` (even) layers of elements, so that the strips' edges and their centre
    lines ``z_j`` are vertex levels of the mesh.

    Returns
    -------
    levels : (n_strips·layers_per_strip + 1,) array
        Vertex levels (m).
    edges : (n_strips + 1,) array
        Strip edges (m).
    centres : (n_strips,) array
        Strip centre lines ``z_j`` (m).

    Raises
    ------
    GeometryError
        If ``width_m`` is not > 0, ``n_strips`` < 1 or ``layers_per_strip`` not even and ≥ 2.
    """
    if not (np.isfinite(width_m) and width_m > 0):
        raise GeometryError(f"the tube's length (the pipe's width) must be > 0 m, got "
                            f"{width_m!r}")
    if n_strips < 1 or layers_per_strip < 2 or layers_per_strip % 2:
        raise GeometryError(f"n_strips must be >= 1 and layers_per_strip even and >= 2, got "
                            f"{n_strips} and {layers_per_strip}")
    levels = np.linspace(-0.5 * width_m, 0.5 * width_m, n_strips * layers_per_strip + 1)
    edges = levels[::layers_per_strip].copy()
    centres = levels[layers_per_strip // 2::layers_per_strip].copy()
    return levels, edges, centres
