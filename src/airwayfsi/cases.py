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
from pathlib import Path
from typing import Any, Literal

import numpy as np
import skfem

from .cache import OperatorCache, default_cache_dir
from .config import Config
from .continuation import Branch, LinearWallProblem, trace_branch
from .coupling import (
    CoupledSolution,
    CouplingSettings,
    FEWall,
    Relaxation,
    make_relaxation,
    solve_coupled,
)
from .coupling.curved_wall import CurvedWall
from .fluid import Bernoulli, FluidModel
from .fluid.rnsp_model import RNSP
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
    if f.model == "rnsp":
        return RNSP(density_kg_m3=f.density_kg_m3, viscosity_Pa_s=f.viscosity_Pa_s,
                    n_eta=f.rnsp_n_eta, eta_clustering=f.rnsp_eta_clustering,
                    inlet=f.rnsp_inlet, start_ratio=f.rnsp_start_ratio,
                    downstream=f.rnsp_downstream, n_x=f.rnsp_n_x, backend=f.rnsp_backend,
                    pressure_drop_rtol=f.rnsp_pressure_tolerance,
                    newton_tol=f.rnsp_newton_tolerance)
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
    geometry : InVitroGeometry or PalateGeometry
        Closed-form geometry (in-vitro), or the velum and pharyngeal wall (palate).
    mesh : skfem.MeshTri2
        Curved quadratic mesh with boundaries ``wetted`` and ``clamped`` (in-vitro), or
        ``attached``, ``airway`` and ``other`` (palate).
    solid : LinearElasticSolid
        Factorised solid.
    wall : FEWall or CurvedWall
        The wall on the fluid grid (compliance operator built).
    fluid : FluidModel
        The fluid model.
    setup_seconds : dict
        Wall time of meshing, assembly/factorisation and the compliance operator (s).
    """

    config: Config
    geometry: Any  # InVitroGeometry (invitro) or geometry.palate.PalateGeometry (palate)
    mesh: skfem.Mesh
    solid: LinearElasticSolid
    wall: FEWall | CurvedWall
    fluid: FluidModel
    setup_seconds: dict[str, float] = field(default_factory=dict)

    cache: OperatorCache | None = None

    def relaxation(self) -> Relaxation:
        """A fresh update strategy as configured."""
        c = self.config.coupling
        exact = hasattr(self.fluid, "pressure_jacobian")
        return make_relaxation(c.strategy, c.relaxation, c.iqn_reuse, broyden=not exact)

    def ensure_compliance(self) -> None:
        """Give the wall its compliance matrix: from the cache if there, else built (and stored).

        Does nothing with ``coupling.operator = "direct"``.
        """
        if self.wall.compliance is not None or self.config.coupling.operator == "direct":
            return
        t0 = time.perf_counter()
        key = self.wall.operator_key() if self.cache is not None else ""
        matrix = self.cache.load(key, self.wall.x_m.size) if self.cache is not None else None
        if matrix is None:
            matrix = self.wall.compliance_matrix()
            if self.cache is not None:
                self.cache.store(key, matrix)
        self.wall.set_compliance(matrix)
        self.setup_seconds["compliance"] = time.perf_counter() - t0

    def solve(self, pressure_drop_Pa: float | None = None,
              initial_displacement_m: np.ndarray | None = None) -> CoupledSolution:
        """Coupled steady state at ``pressure_drop_Pa`` (default: the configured Δp)."""
        dp = self.config.fluid.pressure_drop_Pa if pressure_drop_Pa is None else pressure_drop_Pa
        if self.config.coupling.strategy == "newton":
            self.ensure_compliance()
        return solve_coupled(self.wall, self.fluid, dp, self.config.fluid.outlet_pressure_Pa,
                             coupling_settings(self.config), self.relaxation(),
                             initial_displacement_m)

    def sweep(self, pressure_drops_Pa: Sequence[float] | np.ndarray,
              progress: Callable[[SweepPoint], None] | None = None) -> SweepResult:
        """The coupled steady state at each Δp, in order (see :func:`airwayfsi.study.sweep`)."""
        self.prepare_sweep(len(pressure_drops_Pa))
        strategy = self.relaxation()  # one object, so IQN-ILS can reuse earlier points' columns
        return sweep(self.wall, self.fluid, pressure_drops_Pa,
                     self.config.fluid.outlet_pressure_Pa, coupling_settings(self.config),
                     lambda: strategy, progress)

    def prepare_sweep(self, points: int) -> None:
        """Build (or load) the compliance matrix when a sweep of ``points`` Δp values will need
        more sparse solves (≈ 8 per point) than building it costs (one per grid node), or when
        the strategy is Newton."""
        if 8 * points > self.wall.x_m.size or self.config.coupling.strategy == "newton":
            self.ensure_compliance()

    def trace(self, start: CoupledSolution, steps: int = 40, step: float = 0.1,
              stop_below_Pa: float = 0.0) -> Branch:
        """Follow the branch of steady states from ``start`` by pseudo-arclength continuation
        (through folds, where a Δp sweep stalls); see :mod:`airwayfsi.continuation`.

        Scales: the start's largest gap reduction (at least 1 % of the rest gap) and its Δp.
        """
        self.ensure_compliance()
        problem = LinearWallProblem(self.wall, self.fluid, self.config.fluid.outlet_pressure_Pa)
        d_scale = max(float(np.max(np.abs(start.displacement_m))),
                      0.01 * float(np.min(self.wall.h_rest_m)))
        return trace_branch(problem, start.displacement_m, start.pressure_drop_Pa, step, steps,
                            displacement_scale_m=d_scale,
                            pressure_scale_Pa=max(start.pressure_drop_Pa, 1.0),
                            stop_below_Pa=stop_below_Pa)

    def solid_state(self, solution: CoupledSolution) -> SolidState:
        """Full displacement and solid-pressure fields of a converged solution."""
        shear = (solution.fluid.wall_shear_lower_Pa
                 if getattr(self.wall, "applies_shear", False) else None)
        return self.wall.state(solution.fluid.pressure_Pa, shear)

    def report(self, solution: CoupledSolution, state: SolidState) -> dict[str, Any]:
        """Case-specific ``summary.json`` entries of a run (``"warnings"``: messages for the
        user); none for the in-vitro case."""
        return {}

    def sweep_report(self, result: SweepResult) -> dict[str, Any]:
        """Case-specific ``summary.json`` entries of a sweep; none for the in-vitro case."""
        return {}

    def write_outputs(self, directory: Path, solution: CoupledSolution,
                      state: SolidState) -> None:
        """Case-specific files of a run, written into ``directory``; none for the in-vitro case."""

    def write_sweep_outputs(self, directory: Path, result: SweepResult) -> None:
        """Case-specific files of a sweep; none for the in-vitro case."""


def _build_invitro(config: Config) -> Case:
    g = config.geometry
    geometry = InVitroGeometry(radius_m=g.radius_m, gap_m=g.gap_m, width_m=g.width_m)
    t0 = time.perf_counter()
    mesh = mesh_invitro(geometry, config.mesh.size_min_m, config.mesh.size_max_m,
                        config.mesh.refine_distance_m)
    t1 = time.perf_counter()
    material = ElasticMaterial(config.material.youngs_modulus_Pa, config.material.poisson_ratio)
    solid = LinearElasticSolid(mesh, material, clamped=["clamped"],
                               element=config.material.element, lazy=True)
    t2 = time.perf_counter()
    xf = config.mesh.fluid_extent * geometry.radius_m
    operator: Literal["auto", "direct"] = (
        "direct" if config.coupling.operator == "direct" else "auto")
    wall = FEWall(solid, "wetted", geometry.channel_height_m, geometry.wall_slope, (-xf, xf),
                  geometry.width_m, geometry.channel_height_m, operator,
                  shear=config.fluid.apply_wall_shear)
    case = Case(config, geometry, mesh, solid, wall, make_fluid(config),
                {"mesh": t1 - t0, "assemble": t2 - t1}, cache=make_cache(config))
    prepare(case)
    return case


def make_cache(config: Config) -> OperatorCache | None:
    """The operator cache configured in ``config.coupling`` (None when disabled)."""
    c = config.coupling
    if not c.cache or c.operator == "direct":
        return None
    return OperatorCache(Path(c.cache_dir) if c.cache_dir else default_cache_dir())


def prepare(case: Case) -> None:
    """Load or build what the configuration asks for up front.

    ``operator = "compliance"`` (or the Newton strategy) builds the compliance matrix now;
    ``"auto"`` takes it now only if the cache already holds it (a cheap file read), and
    otherwise leaves it to a sweep that needs many solves.
    """
    c = case.config.coupling
    cached = (c.operator == "auto" and case.cache is not None
              and case.cache.path(case.wall.operator_key()).exists())
    if c.operator == "compliance" or c.strategy == "newton" or cached:
        case.ensure_compliance()


def _build_palate(config: Config) -> Case:
    from .palate_case import build_palate_case

    return build_palate_case(config)


_BUILDERS: dict[str, Callable[[Config], Case]] = {"invitro": _build_invitro,
                                                   "palate": _build_palate}


def build_case(config: Config) -> Case:
    """Mesh, assemble and factorise the configured case."""
    try:
        builder = _BUILDERS[config.case]
    except KeyError:
        raise ValueError(f"case: unknown case {config.case!r}; available: "
                         f"{', '.join(sorted(_BUILDERS))}") from None
    return builder(config)
