"""The displacement nodes of a solid's boundaries, in order along them (P2 meshes).

:class:`BoundaryChain` orders the nodes of one open boundary from its upstream end (the fluid
grid of a curved wall); :func:`boundary_loop` walks the whole boundary of a solid (for the
deformed contour of the outputs). Vertices and mid-edge nodes alternate.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._types import FloatArray
from .base import Solid


class BoundaryChain:
    """The displacement nodes of an open boundary, in order along it.

    Attributes
    ----------
    points_m : (2, n) array
        Node positions (vertices and mid-edge nodes alternate), from the upstream end.
    dofs_x, dofs_y : (n,) int arrays
        Their displacement dofs.
    sigma_m : (n,) array
        Arclength along the chain (sum of chords node to node, m).
    facets : (nf,) int array
        Boundary facets in chain order; facet ``k`` holds nodes ``2k, 2k+1, 2k+2``.
    """

    def __init__(self, solid: Solid, boundary: str,
                 upstream_point_m: Sequence[float] | FloatArray) -> None:
        mesh = solid.mesh
        facets = np.asarray((mesh.boundaries or {})[boundary])
        b = solid.basis_u
        if not b.facet_dofs.size:
            raise ValueError("BoundaryChain needs a quadratic (P2) displacement basis")
        adj: dict[int, list[tuple[int, int]]] = {}
        for f in facets.tolist():
            v0, v1 = int(mesh.facets[0, f]), int(mesh.facets[1, f])
            adj.setdefault(v0, []).append((f, v1))
            adj.setdefault(v1, []).append((f, v0))
        ends = [v for v, lst in adj.items() if len(lst) == 1]
        if len(ends) != 2 or any(len(lst) > 2 for lst in adj.values()):
            raise ValueError(f"boundary {boundary!r} must be one open curve (found "
                             f"{len(ends)} ends)")
        up = np.asarray(upstream_point_m, dtype=float)
        pv = mesh.p
        ends.sort(key=lambda v: float(np.hypot(*(pv[:, v] - up))))
        order_v = [ends[0]]
        order_f: list[int] = []
        prev_f = -1
        while len(order_f) < facets.size:
            v = order_v[-1]
            f, w = next((f, w) for f, w in adj[v] if f != prev_f)
            order_f.append(f)
            order_v.append(w)
            prev_f = f
        nodes_x, nodes_y = [], []
        for k, f in enumerate(order_f):
            v = order_v[k]
            nodes_x += [int(b.nodal_dofs[0, v]), int(b.facet_dofs[0, f])]
            nodes_y += [int(b.nodal_dofs[1, v]), int(b.facet_dofs[1, f])]
        nodes_x.append(int(b.nodal_dofs[0, order_v[-1]]))
        nodes_y.append(int(b.nodal_dofs[1, order_v[-1]]))
        self.dofs_x = np.array(nodes_x)
        self.dofs_y = np.array(nodes_y)
        self.points_m: FloatArray = b.doflocs[:, self.dofs_x].copy()
        self.sigma_m: FloatArray = np.concatenate(
            [[0.0], np.cumsum(np.hypot(*np.diff(self.points_m, axis=1)))])
        self.facets = np.array(order_f)


def boundary_loop(solid: Solid) -> tuple[FloatArray, np.ndarray, np.ndarray, list[str]]:
    """All boundary displacement nodes in order around the solid (vertices and mid-edge nodes).

    Returns ``(points (2, k), dofs_x, dofs_y, labels)``; ``labels[j]`` names the facet that
    starts at node ``j`` (its boundary).
    """
    mesh = solid.mesh
    b = solid.basis_u
    name_of: dict[int, str] = {}
    for name, facets in (mesh.boundaries or {}).items():
        for f in np.asarray(facets).tolist():
            name_of[int(f)] = name
    adj: dict[int, list[tuple[int, int]]] = {}
    for f in name_of:
        v0, v1 = int(mesh.facets[0, f]), int(mesh.facets[1, f])
        adj.setdefault(v0, []).append((f, v1))
        adj.setdefault(v1, []).append((f, v0))
    start = min(adj)
    v, prev = start, -1
    dx: list[int] = []
    dy: list[int] = []
    labels: list[str] = []
    for _ in range(len(name_of)):
        f, w = next((f, w) for f, w in adj[v] if f != prev)
        dx += [int(b.nodal_dofs[0, v]), int(b.facet_dofs[0, f])]
        dy += [int(b.nodal_dofs[1, v]), int(b.facet_dofs[1, f])]
        labels += [name_of[f], name_of[f]]
        prev, v = f, w
        if v == start:
            break
    pts = b.doflocs[:, np.array(dx)]
    x, y = pts
    if float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) < 0:  # counter-clockwise
        order = np.r_[0, np.arange(len(dx) - 1, 0, -1)]
        shifted = [labels[(j - 1) % len(labels)] for j in order]
        return (pts[:, order], np.array(dx)[order], np.array(dy)[order], shifted)
    return pts, np.array(dx), np.array(dy), labels
