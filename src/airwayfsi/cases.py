"""Ready-made cases: a validated :class:`~airwayfsi.config.Config` → the objects that solve it.

``build_case(config)`` meshes the geometry, assembles and factorises the solid once, builds the
wall's compliance operator once and returns a :class:`Case` whose :meth:`Case.solve` and
:meth:`Case.sweep` reuse all of it. A new geometry is a new builder registered in ``_BUILDERS``;
the fluid models, the solid and the coupling are not edited.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import skfem

from .config import Config
from .coupling import (
    CoupledSolution,
    CouplingSettings,
    FEWall,
    Relaxation,
    make_relaxation,
    solve_coupled,
)
from .fluid import Bernoulli, FluidModel
from .geometry import InVitroGeometry, mesh_invitro
from .solid import ElasticMaterial, LinearElasticSolid, SolidState
from .study import SweepPoint, SweepResult, sweep


def make_fluid(config: Config) -> FluidModel:
    """The fluid model named in ``config.fluid``."""
    f = config.fluid
    if f.model == "bernoulli":
        return Bernoulli(separation_coefficient=f.separation_coefficient,
                         density_kg_m3=f.density_kg_m3, viscosity_Pa_s=f.viscosity_Pa_s,
                         viscous_loss=f.viscous_loss)
    raise ValueError(f"fluid.model: unknown model {f.model!r}")


def coupling_settings(config: Config) -> CouplingSettings:
    """Tolerances and iteration limit from ``config.coupling``."""
    c = config.coupling
    return CouplingSettings(tolerance_displacement=c.tolerance_displacement,
                            tolerance_flow_rate=c.tolerance_flow_rate,
                            max_iterations=c.max_iterations)


@dataclass
class Case:
    """A meshed, assembled case ready to be solved many times.

    Attributes
    ----------
    config : Config
        The resolved configuration.
    geometry : InVitroGeometry
        Closed-form geometry.
    mesh : skfem.MeshTri2
        Curved quadratic mesh with boundaries ``wetted`` and ``clamped``.
    solid : LinearElasticSolid
        Factorised solid.
    wall : FEWall
        The wall on the fluid grid (compliance operator built).
    fluid : FluidModel
        The fluid model.
    setup_seconds : dict
        Wall time of meshing, assembly/factorisation and the compliance operator (s).
    """

    config: Config
    geometry: InVitroGeometry
    mesh: skfem.Mesh
    solid: LinearElasticSolid
    wall: FEWall
    fluid: FluidModel
    setup_seconds: dict[str, float] = field(default_factory=dict)

    def relaxation(self) -> Relaxation:
        """A fresh relaxation strategy as configured."""
        return make_relaxation(self.config.coupling.strategy, self.config.coupling.relaxation)

    def solve(self, pressure_drop_Pa: float | None = None,
              initial_displacement_m: np.ndarray | None = None) -> CoupledSolution:
        """Coupled steady state at ``pressure_drop_Pa`` (default: the configured Δp)."""
        dp = self.config.fluid.pressure_drop_Pa if pressure_drop_Pa is None else pressure_drop_Pa
        return solve_coupled(self.wall, self.fluid, dp, self.config.fluid.outlet_pressure_Pa,
                             coupling_settings(self.config), self.relaxation(),
                             initial_displacement_m)

    def sweep(self, pressure_drops_Pa: Sequence[float] | np.ndarray,
              progress: Callable[[SweepPoint], None] | None = None) -> SweepResult:
        """The coupled steady state at each Δp, in order (see :func:`airwayfsi.study.sweep`)."""
        self.wall.use_compliance(expected_solves=8 * len(pressure_drops_Pa))
        return sweep(self.wall, self.fluid, pressure_drops_Pa,
                     self.config.fluid.outlet_pressure_Pa, coupling_settings(self.config),
                     self.relaxation, progress)

    def solid_state(self, solution: CoupledSolution) -> SolidState:
        """Full displacement and solid-pressure fields of a converged solution."""
        return self.wall.state(solution.fluid.pressure_Pa)


def _build_invitro(config: Config) -> Case:
    g = config.geometry
    geometry = InVitroGeometry(radius_m=g.radius_m, gap_m=g.gap_m, width_m=g.width_m)
    t0 = time.perf_counter()
    mesh = mesh_invitro(geometry, config.mesh.size_min_m, config.mesh.size_max_m,
                        config.mesh.refine_distance_m)
    t1 = time.perf_counter()
    material = ElasticMaterial(config.material.youngs_modulus_Pa, config.material.poisson_ratio)
    solid = LinearElasticSolid(mesh, material, clamped=["clamped"],
                               element=config.material.element)
    t2 = time.perf_counter()
    xf = config.mesh.fluid_extent * geometry.radius_m
    wall = FEWall(solid, "wetted", geometry.channel_height_m, geometry.wall_slope, (-xf, xf),
                  geometry.width_m, geometry.channel_height_m, config.coupling.operator)
    t3 = time.perf_counter()
    return Case(config, geometry, mesh, solid, wall, make_fluid(config),
                {"mesh": t1 - t0, "assemble_factorise": t2 - t1, "compliance": t3 - t2})


_BUILDERS: dict[str, Callable[[Config], Case]] = {"invitro": _build_invitro}


def build_case(config: Config) -> Case:
    """Mesh, assemble and factorise the configured case."""
    try:
        builder = _BUILDERS[config.case]
    except KeyError:
        raise ValueError(f"case: unknown case {config.case!r}; available: "
                         f"{', '.join(sorted(_BUILDERS))}") from None
    return builder(config)
