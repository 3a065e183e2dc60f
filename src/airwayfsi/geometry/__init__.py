"""Geometry of the cases (pure, closed-form) and their finite-element meshes."""

from .invitro import InVitroGeometry
from .mesh import mesh_invitro

__all__ = ["InVitroGeometry", "mesh_invitro"]
