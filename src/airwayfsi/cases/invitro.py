"""The in-vitro case (``case = "invitro"``): a cylinder resting on the lower wall of a rigid
pipe, its upper half wetted, its lower half clamped in a rigid cradle (model-defaults §1).

Pipeline: :class:`~airwayfsi.geometry.InVitroGeometry` → gmsh mesh refined at the cylinder's
top (:func:`~airwayfsi.geometry.mesh_invitro`) → Taylor–Hood solid clamped on ``clamped`` →
the wall on the wetted nodes with ``|x| ≤ fluid_extent·R``, under the flat upper wall at
``H0 = 2R + hc``: :class:`~airwayfsi.coupling.exact_wall.ExactFEWall` (``wall.geometry =
"exact"``, the default) or the first-order :class:`~airwayfsi.coupling.FEWall`
(``"linearised"``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .._types import FloatArray
from ..config import Config
from ..coupling import FEWall
from ..coupling.exact_wall import ExactFEWall, FlatWall
from ..coupling.hyperelastic_wall import HyperelasticWall
from ..geometry import InVitroGeometry, mesh_invitro
from ..geometry.mesh import estimate_triangles
from ..solid import ElasticMaterial, LinearElasticSolid
from ..solid.hyperelastic import HyperelasticSolid
from .base import (
    Case,
    SolidWall,
    check_mesh_budget,
    make_cache,
    make_fluid,
    make_hyperelastic_solid,
)


@dataclass
class InVitroCase(Case):
    """The in-vitro case; ``geometry`` is an :class:`~airwayfsi.geometry.InVitroGeometry`."""

    geometry: InVitroGeometry

    def thickness(self) -> tuple[FloatArray, FloatArray]:
        """The cylinder's outline and its local thickness, the diameter 2R (m)."""
        r = self.geometry.radius_m
        th = np.linspace(0.0, 2.0 * np.pi, 181)[:-1]
        outline = np.vstack([r * np.cos(th), r * (1.0 + np.sin(th))])
        return outline, np.full(th.size, 2.0 * r)

    @classmethod
    def reusable_keys(cls, config: Config) -> frozenset[str]:
        """For a linear solid without the wall shear: every fluid key but ``apply_wall_shear``
        (the builder reads only the tissue pressure, which :meth:`reconfigured` gives the wall),
        and Young's modulus with a compliance operator (``coupling.operator`` not
        ``"direct"``). None for a large-deformation solid, whose wall starts each solve from
        its last, or with the wall shear, whose compliance the wall builds on first use."""
        if config.material.model != "linear" or config.fluid.apply_wall_shear:
            return frozenset()  # a large-deformation wall warm-starts from its last solve;
            # the wall shear's compliance is built on first use, on the solid
        return cls._linear_keys(config)

    def _reconfigure_wall(self, wall: SolidWall, config: Config) -> None:
        """The tissue pressure, as the builder sets it."""
        if isinstance(wall, FEWall | ExactFEWall):
            wall.tissue_pressure_Pa = config.fluid.tissue_pressure_Pa or 0.0


def build_invitro(config: Config) -> InVitroCase:
    """Mesh the cylinder, assemble the solid and the wall under the flat upper wall."""
    g = config.geometry
    geometry = InVitroGeometry(radius_m=g.radius_m, gap_m=g.gap_m, width_m=g.width_m)
    m = config.mesh
    th = np.linspace(0.0, 2.0 * np.pi, 181)[:-1]
    disk = np.vstack([g.radius_m * np.cos(th), g.radius_m * (1.0 + np.sin(th))])
    corners = [(-g.radius_m, g.radius_m), (g.radius_m, g.radius_m)]
    check_mesh_budget(estimate_triangles(disk, m.size_min_m, m.size_max_m,
                                         (0.0, 2.0 * g.radius_m), m.refine_distance_m,
                                         corner_points_m=corners, corner_size_m=m.corner_size_m,
                                         corner_grading=m.corner_grading), m)
    t0 = time.perf_counter()
    mesh = mesh_invitro(geometry, m.size_min_m, m.size_max_m, m.refine_distance_m,
                        m.corner_size_m, m.corner_grading)
    t1 = time.perf_counter()
    xf = config.mesh.fluid_extent * geometry.radius_m
    operator: Literal["auto", "direct"] = (
        "direct" if config.coupling.operator == "direct" else "auto")
    wall: FEWall | ExactFEWall | HyperelasticWall
    solid: LinearElasticSolid | HyperelasticSolid
    if config.material.model != "linear":
        solid = make_hyperelastic_solid(config, mesh, ["clamped"])
        t2 = time.perf_counter()
        wall = HyperelasticWall(solid, "wetted", (-geometry.radius_m, geometry.radius_m),
                                FlatWall(geometry.channel_height_m), geometry.width_m,
                                geometry.channel_height_m, (-xf, xf),
                                load_steps=config.material.load_steps)
        wall.tissue_pressure_Pa = config.fluid.tissue_pressure_Pa or 0.0
        case = InVitroCase(config, geometry, mesh, solid, wall, make_fluid(config.fluid),
                           {"mesh": t1 - t0, "assemble": t2 - t1}, cache=None)
        case.prepare()
        return case
    material = ElasticMaterial(config.material.youngs_modulus_Pa, config.material.poisson_ratio)
    solid = LinearElasticSolid(mesh, material, clamped=["clamped"],
                               element=config.material.element, lazy=True)
    t2 = time.perf_counter()
    if config.wall.geometry == "exact":
        wall = ExactFEWall(solid, "wetted", (-geometry.radius_m, geometry.radius_m),
                           FlatWall(geometry.channel_height_m), geometry.width_m,
                           geometry.channel_height_m, (-xf, xf), operator=operator)
    else:
        wall = FEWall(solid, "wetted", geometry.channel_height_m, geometry.wall_slope,
                      (-xf, xf), geometry.width_m, geometry.channel_height_m, operator,
                      shear=config.fluid.apply_wall_shear)
    wall.tissue_pressure_Pa = config.fluid.tissue_pressure_Pa or 0.0
    case = InVitroCase(config, geometry, mesh, solid, wall, make_fluid(config.fluid),
                       {"mesh": t1 - t0, "assemble": t2 - t1}, cache=make_cache(config.coupling))
    case.prepare()
    return case
