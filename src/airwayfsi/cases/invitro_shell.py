"""The in-vitro case as built (``case = "invitro-shell"``): a latex ring around a water core.

The paper models its water-filled latex cylinder as one nearly incompressible solid
(:mod:`.invitro`). Here the cylinder is what it is: a latex ring of thickness ``t``
(``shell.thickness_m``, an unsourced assumption of 0.3 mm by default) whose core of water is
incompressible, so the core's area is conserved and its pressure is the Lagrange multiplier of
that constraint (:class:`~airwayfsi.solid.FilledCavitySolid`), on top of the pressure it was
sealed at (``shell.pre_pressure_Pa``, which inflates the ring first).

Pipeline: :class:`~airwayfsi.geometry.InVitroShellGeometry` → gmsh ring refined at its top
(:func:`~airwayfsi.geometry.mesh_ring`, ≥ 2 elements across the wall) → Taylor–Hood latex
with the outer lower half clamped (resting in its cradle on the lower wall, as the solid
cylinder of :mod:`.invitro`) → the water core → :class:`~airwayfsi.coupling.exact_wall.
ExactFEWall` on the wetted nodes with ``|x| ≤ fluid_extent·R`` under the flat upper wall at
``H0 = 2R + hc``, the pre-pressure its load at rest on the cavity.

With a large-deformation ``material.model`` the latex is that hyperelastic solid
(:func:`~airwayfsi.cases.base.make_hyperelastic_solid`) and the water holds the area of the
deformed cavity (:class:`~airwayfsi.solid.hyperelastic_cavity.HyperelasticCavity`, the ring
first inflated by the pre-pressure and sealed), on a
:class:`~airwayfsi.coupling.hyperelastic_wall.HyperelasticWall`; the linear ring holds the
linearised area change.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import skfem

from .._types import FloatArray
from ..config import Config
from ..coupling import CoupledSolution
from ..coupling.exact_wall import ExactFEWall, FlatWall
from ..coupling.hyperelastic_wall import HyperelasticWall
from ..geometry import InVitroShellGeometry, mesh_ring, mesh_ring_graded
from ..solid import ElasticMaterial, FilledCavitySolid, LinearElasticSolid, SolidState
from ..solid.hyperelastic import HyperelasticSolid
from ..solid.hyperelastic_cavity import HyperelasticCavity
from .base import Case, check_mesh_budget, make_cache, make_fluid, make_hyperelastic_solid


@dataclass
class InVitroShellCase(Case):
    """The in-vitro shell case; ``geometry`` is an :class:`~airwayfsi.geometry.
    InVitroShellGeometry` and ``solid`` a :class:`~airwayfsi.solid.FilledCavitySolid`."""

    geometry: InVitroShellGeometry

    @classmethod
    def reusable_keys(cls, config: Config) -> frozenset[str]:
        """For the linear ring: every fluid key the builder does not read (all but
        ``tissue_pressure_Pa`` and ``apply_wall_shear``, which this case refuses) and
        Young's modulus with a compliance operator (``coupling.operator`` not ``"direct"``):
        the bordered system's displacement scales with 1/E and the water's pressure does not,
        so the compliance and the pre-pressure's response scale together. None for a
        large-deformation ring, whose wall starts each solve from its last."""
        if config.material.model != "linear":
            return frozenset()
        return cls._linear_keys(config, ("apply_wall_shear", "tissue_pressure_Pa"))

    def thickness(self) -> tuple[FloatArray, FloatArray]:
        """The ring's outer circle and its local thickness, the wall's ``t`` (m)."""
        r = self.geometry.radius_m
        th = np.linspace(0.0, 2.0 * np.pi, 181)[:-1]
        outline = np.vstack([r * np.cos(th), r * (1.0 + np.sin(th))])
        return outline, np.full(th.size, self.geometry.thickness_m)

    def water_core(self, state: SolidState) -> dict[str, Any]:
        """The water core of a solid state: its pressure (Pa, the pre-pressure plus the area
        constraint's multiplier), its area at rest (m²), the linearised area change
        ``∮u·n ds`` the constraint holds (m²; zero to round-off apart from the pre-pressure's
        inflation) and the area of the deformed P2 cavity (m², which differs from the
        linearised one at second order in |u|/R). A large-deformation ring holds the deformed
        area itself (to ``area_rtol``) and has no linearised entry."""
        solid = self.solid
        p0 = self.config.shell.pre_pressure_Pa
        cavity = getattr(self.wall, "cavity", None)
        if isinstance(cavity, HyperelasticCavity):
            deformed = cavity.area(state.displacement)
            return {"pressure_Pa": p0 + float(state.cavity_pressure_Pa or 0.0),
                    "pre_pressure_Pa": p0,
                    "area_rest_m2": cavity.area_rest_m2,
                    "area_sealed_m2": cavity.area_sealed_m2,
                    "deformed_area_m2": deformed,
                    "deformed_area_change_relative":
                        (deformed - cavity.area_sealed_m2) / cavity.area_sealed_m2}
        assert isinstance(solid, FilledCavitySolid)
        c = linear_core(solid, state, p0, self.displacement_scale, solid.cavity_area)
        return {"pressure_Pa": c.pressure_Pa, "pre_pressure_Pa": p0,
                "area_rest_m2": c.rest, "area_sealed_m2": c.sealed,
                "linearised_area_change_after_sealing_m2": c.change_after_sealing,
                "deformed_area_m2": c.deformed,
                "deformed_area_change_relative": c.deformed_change_relative}

    def report(self, solution: CoupledSolution, state: SolidState) -> dict[str, Any]:
        """The in-vitro entries plus ``water_core`` (:meth:`water_core`)."""
        return {**super().report(solution, state), "water_core": self.water_core(state)}


@dataclass(frozen=True)
class LinearCore:
    """The water core of a linear ring or tube in a solid state (:func:`linear_core`): its
    pressure (Pa), its area (m², 2D) or volume (m³, 3D) at rest and when sealed, the
    linearised change after sealing (zero to round-off), the deformed P2 core's measure and
    its relative change from the sealed one."""

    pressure_Pa: float
    rest: float
    sealed: float
    change_after_sealing: float
    deformed: float
    deformed_change_relative: float


def linear_core(solid: FilledCavitySolid, state: SolidState, pre_pressure_Pa: float,
                displacement_scale: float,
                measure: Callable[[np.ndarray | None], float]) -> LinearCore:
    """:class:`LinearCore` of ``state``: the water's pressure is the pre-pressure plus the
    constraint's multiplier; the sealed measure the rest one plus ``p₀ s`` (the built solid's
    compliance ``s`` times ``displacement_scale``, for a case reconfigured to another E);
    ``measure`` is :meth:`~airwayfsi.solid.FilledCavitySolid.cavity_area` (2D) or
    :meth:`~airwayfsi.solid.FilledCavitySolid.cavity_volume` (3D)."""
    rest = measure(None)
    sealed = pre_pressure_Pa * solid.area_compliance_m2_Pa * displacement_scale
    deformed = measure(state.displacement)
    return LinearCore(pre_pressure_Pa + float(state.cavity_pressure_Pa or 0.0), rest,
                      rest + sealed, solid.area_change(state.displacement) - sealed, deformed,
                      (deformed - rest - sealed) / rest)


def ring_section_mesh(config: Config, geometry: InVitroShellGeometry,
                      elements_per_triangle: float = 1.0) -> skfem.MeshTri2:
    """The latex ring's mesh as configured (``shell.mesh``: graded polar grid or gmsh),
    boundaries ``wetted``, ``clamped`` and ``cavity``; ``mesh.max_elements`` checked for
    ``elements_per_triangle`` elements per triangle (3 per layer of the extruded 3D tube)
    before gmsh meshes, after the (cheap) graded grid is built."""
    m = config.mesh
    if config.shell.mesh == "graded":
        t = geometry.thickness_m
        n_across = max(2, int(np.ceil(t / m.size_max_m - 1e-9)))
        mesh = mesh_ring_graded(geometry, n_across, m.size_min_m,
                                max(m.size_min_m, config.shell.cell_aspect * t / n_across),
                                m.refine_distance_m)
        check_mesh_budget(mesh.nelements * elements_per_triangle, m)
        return mesh
    ring_area = np.pi * (geometry.radius_m**2 - geometry.inner_radius_m**2)
    # an upper bound away from the graded corners: the ring in triangles of size_min_m
    triangles = ring_area / (np.sqrt(3.0) / 4.0 * m.size_min_m**2)
    check_mesh_budget(triangles * elements_per_triangle, m)
    return mesh_ring(geometry, m.size_min_m, m.size_max_m, m.refine_distance_m,
                     m.corner_size_m, m.corner_grading)


def build_invitro_shell(config: Config) -> InVitroShellCase:
    """Mesh the ring, assemble the latex, seal the core and build the exact-geometry wall."""
    g = config.geometry
    geometry = InVitroShellGeometry(radius_m=g.radius_m, gap_m=g.gap_m, width_m=g.width_m,
                                    thickness_m=config.shell.thickness_m)
    m = config.mesh
    t0 = time.perf_counter()
    mesh = ring_section_mesh(config, geometry)
    t1 = time.perf_counter()
    xf = m.fluid_extent * geometry.radius_m
    p0 = config.shell.pre_pressure_Pa
    solid: FilledCavitySolid | HyperelasticSolid
    wall: ExactFEWall | HyperelasticWall
    if config.material.model != "linear":
        solid = make_hyperelastic_solid(config, mesh, ["clamped"])
        cavity = HyperelasticCavity(solid, "cavity", p0, load_steps=config.material.load_steps)
        t2 = time.perf_counter()
        wall = HyperelasticWall(solid, "wetted", (-geometry.radius_m, geometry.radius_m),
                                FlatWall(geometry.channel_height_m), geometry.width_m,
                                geometry.channel_height_m, (-xf, xf),
                                load_steps=config.material.load_steps, cavity=cavity)
    else:
        material = ElasticMaterial(config.material.youngs_modulus_Pa,
                                   config.material.poisson_ratio)
        base = LinearElasticSolid(mesh, material, clamped=["clamped"],
                                  element=config.material.element, lazy=True)
        solid = FilledCavitySolid(base, "cavity")
        t2 = time.perf_counter()
        operator: Literal["auto", "direct"] = (
            "direct" if config.coupling.operator == "direct" else "auto")
        wall = ExactFEWall(solid, "wetted", (-geometry.radius_m, geometry.radius_m),
                           FlatWall(geometry.channel_height_m), geometry.width_m,
                           geometry.channel_height_m, (-xf, xf), reference_pressure_Pa=p0,
                           reference_boundaries=["cavity"] if p0 != 0.0 else [],
                           operator=operator)
    case = InVitroShellCase(config, geometry, mesh, solid, wall, make_fluid(config.fluid),
                            {"mesh": t1 - t0, "assemble": t2 - t1},
                            cache=make_cache(config.coupling) if wall.supports_compliance
                            else None)
    case.prepare()
    return case
