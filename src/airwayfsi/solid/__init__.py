"""Finite-element wall: plane-strain linear elasticity (scikit-fem)."""

from airwayfsi.solid.elasticity import (
    ElasticMaterial,
    ElementKind,
    LinearElasticSolid,
    SolidState,
    lame_parameters,
)

__all__ = [
    "ElasticMaterial",
    "ElementKind",
    "LinearElasticSolid",
    "SolidState",
    "lame_parameters",
]
