"""Geometry of the cases (pure: coordinate arrays and dataclasses) and their meshes.

================  ==================================================================
:mod:`.polygon`   areas, intersections, point location, closest points, thickness
:mod:`.contour`   labelled closed contours: validation, smoothing, masks → contours
:mod:`.channel`   the curved channel between a wall and a rigid opposite wall
:mod:`.invitro`   the in-vitro cylinder in its pipe (closed form), solid or a latex ring
:mod:`.palate`    the default velum and pharyngeal wall (synthetic), the palate geometry
:mod:`.mesh`      gmsh (and structured rings): curved quadratic triangles, named boundaries
================  ==================================================================

Reading and writing the geometry files is :mod:`airwayfsi.io.inputs`.
"""

from .invitro import InVitroGeometry, InVitroShellGeometry
from .mesh import (
    mesh_contour,
    mesh_invitro,
    mesh_ring,
    mesh_ring_graded,
    mesh_ring_structured,
    ring_angles_graded,
)

__all__ = ["InVitroGeometry", "InVitroShellGeometry", "mesh_contour", "mesh_invitro",
           "mesh_ring", "mesh_ring_graded", "mesh_ring_structured", "ring_angles_graded"]
