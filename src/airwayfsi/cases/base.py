"""What every case shares: the :class:`Case` a builder returns, and configuration → objects.

A case is a meshed, assembled geometry ready to be solved many times: ``build_case(config)``
(:mod:`airwayfsi.cases`) meshes it, assembles and factorises the solid once, builds the wall
on the fluid grid (and its compliance operator when it pays) and returns a :class:`Case`;
:meth:`Case.solve`, :meth:`Case.sweep` and :meth:`Case.trace` reuse all of it. A case adds its
own summary entries and files through four hooks (:meth:`Case.report`,
:meth:`Case.sweep_report`, :meth:`Case.files`, :meth:`Case.sweep_files`), which return data,
never write.

:func:`make_fluid`, :func:`coupling_settings` and :func:`make_cache` turn configuration
sections into the objects of the lower layers; every case and the command line use them.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import skfem

from .._types import FloatArray
from ..cache import OperatorCache, default_cache_dir
from ..config import Config, CouplingConfig, FluidConfig, MeshConfig
from ..coupling import (
    Branch,
    ClinicalPcrit,
    CoupledSolution,
    CouplingSettings,
    PassivePcrit,
    Relaxation,
    SolidWall,
    SweepPoint,
    SweepResult,
    WallProblem,
    clinical_pcrit,
    make_relaxation,
    passive_pcrit,
    solve_coupled,
    sweep,
    trace_branch,
)
from ..coupling.contact import contact_solid_state
from ..coupling.walls import LinearFEWall
from ..errors import ConfigError
from ..fluid import RNSP, Bernoulli, FluidModel
from ..io.results import ExtraFiles
from ..solid import Solid, SolidState, small_deformation_check
from ..solid.hyperelastic import HyperelasticMaterial, HyperelasticSolid


def make_fluid(f: FluidConfig) -> FluidModel:
    """The fluid model named in a ``[fluid]`` section."""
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
                    newton_tol=f.rnsp_newton_tolerance, reversed_flow=f.rnsp_reversed_flow)
    raise ValueError(f"fluid.model: unknown model {f.model!r}")


def make_hyperelastic_solid(config: Config, mesh: skfem.Mesh,
                            clamped: Sequence[str]) -> HyperelasticSolid:
    """The ``[material]`` section's large-deformation solid on a mesh."""
    m = config.material
    model: Literal["neo-hookean", "mooney-rivlin", "svk"]
    if m.model == "neo-hookean":
        model = "neo-hookean"
    elif m.model == "mooney-rivlin":
        model = "mooney-rivlin"
    elif m.model == "svk":
        model = "svk"
    else:
        raise ValueError(f"material.model: {m.model!r} is not a hyperelastic model")
    element: Literal["taylor-hood", "p2"] = "p2" if m.element == "p2" else "taylor-hood"
    material = HyperelasticMaterial(model, m.youngs_modulus_Pa, m.poisson_ratio,
                                    m.mooney_rivlin_fraction)
    return HyperelasticSolid(mesh, material, clamped, element)


def coupling_settings(c: CouplingConfig) -> CouplingSettings:
    """Tolerances and iteration limit of a ``[coupling]`` section."""
    return CouplingSettings(tolerance_displacement=c.tolerance_displacement,
                            tolerance_flow_rate=c.tolerance_flow_rate,
                            max_iterations=c.max_iterations,
                            gap_keep_fraction=c.gap_keep_fraction,
                            closure_gap_fraction=c.closure_gap_fraction,
                            contact=c.contact)


def make_cache(c: CouplingConfig) -> OperatorCache | None:
    """The operator cache of a ``[coupling]`` section (None when disabled)."""
    if not c.cache or c.operator == "direct":
        return None
    return OperatorCache(Path(c.cache_dir) if c.cache_dir else default_cache_dir())


def check_mesh_budget(estimate: float, mesh: MeshConfig) -> None:
    """Refuse (:class:`~airwayfsi.errors.ConfigError`, before meshing) a mesh whose estimated
    triangle count exceeds ``mesh.max_elements``."""
    if estimate > mesh.max_elements:
        raise ConfigError(
            f"mesh: size_min_m = {mesh.size_min_m:g} m and size_max_m = {mesh.size_max_m:g} m "
            f"(refine_distance_m = {mesh.refine_distance_m:g} m, corner_size_m = "
            f"{mesh.corner_size_m:g} m, corner_grading = {mesh.corner_grading:g}) would make about "
            f"{estimate:.3g} triangles, above mesh.max_elements = {mesh.max_elements}; coarsen "
            "the mesh, or raise mesh.max_elements (memory and time grow with it)")


@dataclass
class Case:
    """A meshed, assembled case ready to be solved many times.

    Attributes
    ----------
    config : Config
        The resolved configuration.
    geometry : object
        The case's geometry (:class:`~airwayfsi.geometry.InVitroGeometry`,
        :class:`~airwayfsi.geometry.palate.PalateGeometry`, …).
    mesh : skfem.MeshTri2
        Curved quadratic mesh with named boundaries.
    solid : Solid
        Factorised solid.
    wall : SolidWall
        The wall: a finite-element solid on the fluid grid.
    fluid : FluidModel
        The fluid model.
    setup_seconds : dict
        Wall time of meshing, assembly/factorisation and the compliance operator (s).
    cache : OperatorCache or None
        Where compliance operators are kept between runs.
    """

    config: Config
    geometry: Any
    mesh: skfem.Mesh
    solid: Solid
    wall: SolidWall
    fluid: FluidModel
    setup_seconds: dict[str, float] = field(default_factory=dict)
    cache: OperatorCache | None = None
    #: Where the compliance operator came from (``"not built"``, ``"cache hit"``, ``"built"``
    #: with the reason), for the summary.
    compliance_source: str = "not built"
    #: Messages for the user from the set-up (e.g. an unusable cache), for the summary.
    warnings: list[str] = field(default_factory=list)
    #: ``E_built / E`` of a case :meth:`reconfigured` to another Young's modulus: the factor on
    #: the displacement of the solid (still assembled at ``E_built``); 1 for a case as built.
    displacement_scale: float = 1.0

    # ------------------------------------------------------------------ reuse

    #: The ``[fluid]`` keys every builder leaves to the fluid model and the solve: a built case
    #: takes other values of them without a rebuild (:meth:`reconfigured`).
    _FLUID_ONLY = frozenset(f"fluid.{k}" for k in FluidConfig.model_fields
                            if k not in ("model", "separation_coefficient", "outlet_pressure_Pa",
                                         "tissue_pressure_Pa", "apply_wall_shear"))

    @classmethod
    def reusable_keys(cls, config: Config) -> frozenset[str]:
        """Dotted configuration keys whose values a case built for ``config`` can change
        without being rebuilt (:meth:`reconfigured`): here the fluid keys that only the fluid
        model and the solve read, for a linear solid (a large-deformation wall starts each
        solve from its last: none); a case whose builder reads fewer says more."""
        return cls._FLUID_ONLY if config.material.model == "linear" else frozenset()

    @staticmethod
    def _linear_keys(config: Config, read: tuple[str, ...] = ("apply_wall_shear",)
                     ) -> frozenset[str]:
        """Every fluid key but those the builder reads (``read``), and Young's modulus with a
        compliance operator (``coupling.operator`` not ``"direct"``): the reusable keys of a
        linear wall whose builder reads no other fluid key (:meth:`reusable_keys`)."""
        keys = {f"fluid.{k}" for k in FluidConfig.model_fields if k not in read}
        if config.coupling.operator != "direct":
            keys.add("material.youngs_modulus_Pa")
        return frozenset(keys)

    def reconfigured(self, config: Config) -> Case:
        """This case for ``config``, which differs from :attr:`config` only in
        :meth:`reusable_keys`: the same mesh, solid and operators, a new fluid model, and a
        shallow copy of the wall (this case is left as it is).

        For another Young's modulus ``E`` (a linear elastic solid at the same Poisson ratio,
        whose stiffness is proportional to ``E``) the wall's compliance operator is the built
        one times ``E_built / E`` (it is built first if needed) and :meth:`solid_state` scales
        the displacement by the same factor; the solid pressure does not change.

        Raises ``ValueError`` naming the keys that need a rebuild (:func:`build_case`).
        """
        old, new = flat_config(self.config.model_dump()), flat_config(config.model_dump())
        changed = {k for k in old.keys() | new.keys() if old.get(k) != new.get(k)}
        rebuild = sorted(changed - self.reusable_keys(self.config))
        if rebuild:
            raise ValueError(f"a case reconfigured without a rebuild can change only "
                             f"{', '.join(sorted(self.reusable_keys(self.config)))}; "
                             f"{', '.join(rebuild)} need build_case")
        wall = copy.copy(self.wall)
        self._reconfigure_wall(wall, config)
        scale = 1.0
        e_old, e_new = self.config.material.youngs_modulus_Pa, config.material.youngs_modulus_Pa
        if e_new != e_old:
            self.ensure_compliance()
            compliance = self.wall.compliance
            if compliance is None:
                raise ValueError("another Young's modulus without a rebuild needs the wall's "
                                 "compliance operator (coupling.operator 'auto' or "
                                 "'compliance', a linear solid)")
            scale = e_old / e_new
            wall.set_compliance(compliance * scale)
            if isinstance(wall, LinearFEWall):  # its response to the reference loads too
                wall.scale_reference(scale)
        return dataclasses.replace(
            self, config=config, wall=wall, fluid=make_fluid(config.fluid),
            setup_seconds={}, warnings=list(self.warnings),
            displacement_scale=self.displacement_scale * scale)

    def _reconfigure_wall(self, wall: SolidWall, config: Config) -> None:
        """Give a copy of the wall what :meth:`reconfigured` changes in it beyond the
        compliance (a case whose :meth:`reusable_keys` include keys its wall reads)."""

    # ------------------------------------------------------------------ solving

    def relaxation(self) -> Relaxation:
        """A fresh update strategy as configured (Broyden-corrected Newton when the fluid
        model's Jacobian is only approximate)."""
        c = self.config.coupling
        return make_relaxation(c.strategy, c.relaxation, c.iqn_reuse,
                               broyden=self.fluid.jacobian_kind == "approximate")

    def prepare(self) -> None:
        """Load or build what the configuration asks for up front.

        ``operator = "compliance"`` (or the Newton strategy) builds the compliance matrix now;
        ``"auto"`` takes it now only if the cache already holds it (a cheap file read), and
        otherwise leaves it to a sweep that needs many solves.
        """
        c = self.config.coupling
        if not self.wall.supports_compliance:
            return
        cached = (c.operator == "auto" and self.cache is not None
                  and self.cache.path(self.wall.operator_key()).is_file())
        if c.operator == "compliance" or c.strategy == "newton" or cached:
            self.ensure_compliance()

    def ensure_compliance(self, build: Callable[[], FloatArray] | None = None) -> None:
        """Give the wall its compliance matrix: from the cache if there, else built (and stored)
        by ``build`` (default the wall's :meth:`~airwayfsi.coupling.SolidWall.compliance_matrix`).

        Does nothing with ``coupling.operator = "direct"``. A cache that cannot be used (its
        directory is a file or read-only, an entry is not a file) gives a warning and the run
        goes on without it; ``compliance_source`` says what happened.
        """
        if (not self.wall.supports_compliance or self.wall.compliance is not None
                or self.config.coupling.operator == "direct"):
            return
        t0 = time.perf_counter()
        matrix = None
        reason = "cache disabled"
        if self.cache is not None:
            key = self.wall.operator_key()
            before = len(self.cache.events)
            matrix = self.cache.load(key, self.wall.compliance_shape)
            event = self.cache.events[before] if len(self.cache.events) > before else "miss"
            reason = "cache miss" if event.startswith("miss") else event
        if matrix is None:
            matrix = (self.wall.compliance_matrix if build is None else build)()
            self.compliance_source = f"built ({reason})"
            if self.cache is not None:
                try:
                    self.cache.store(self.wall.operator_key(), matrix)
                except OSError as err:
                    self.warnings.append(
                        f"the operator cache {self.cache.directory} cannot be used "
                        f"({type(err).__name__}: {err.strerror or err}); running without it "
                        "(coupling.cache_dir, or $AIRWAYFSI_CACHE_DIR, chooses another place)")
                    self.cache = None
        else:
            self.compliance_source = "cache hit"
        self.wall.set_compliance(matrix)
        self.setup_seconds["compliance"] = time.perf_counter() - t0

    def setup_report(self) -> dict[str, Any]:
        """The ``compliance_operator`` entry of a summary: its source and the cache used."""
        return {"compliance_operator": {
            "source": self.compliance_source,
            "cache_dir": None if self.cache is None else str(self.cache.directory),
            "events": [] if self.cache is None else list(self.cache.events)}}

    def solve(self, pressure_drop_Pa: float | None = None,
              initial_displacement_m: np.ndarray | None = None) -> CoupledSolution:
        """Coupled steady state at ``pressure_drop_Pa`` (default: the configured Δp)."""
        dp = self.config.fluid.pressure_drop_Pa if pressure_drop_Pa is None else pressure_drop_Pa
        if self.config.coupling.strategy == "newton" or self.config.coupling.contact:
            self.ensure_compliance()
        return solve_coupled(self.wall, self.fluid, dp, self.config.fluid.outlet_pressure_Pa,
                             coupling_settings(self.config.coupling), self.relaxation(),
                             initial_displacement_m)

    def sweep(self, pressure_drops_Pa: Sequence[float] | np.ndarray,
              progress: Callable[[SweepPoint], None] | None = None) -> SweepResult:
        """The coupled steady state at each Δp, in order (see :func:`airwayfsi.coupling.sweep`)."""
        self.prepare_sweep(len(pressure_drops_Pa))
        strategy = self.relaxation()  # one object, so IQN-ILS can reuse earlier points' columns
        return sweep(self.wall, self.fluid, pressure_drops_Pa,
                     self.config.fluid.outlet_pressure_Pa,
                     coupling_settings(self.config.coupling), lambda: strategy, progress)

    def prepare_sweep(self, points: int) -> None:
        """Build (or load) the compliance matrix when a sweep of ``points`` Δp values will need
        more sparse solves (≈ 8 per point) than building it costs
        (:data:`COMPLIANCE_BUILD_SOLVES`), or when the strategy is Newton."""
        if not self.wall.supports_compliance:
            return
        if (8 * points > COMPLIANCE_BUILD_SOLVES or self.config.coupling.strategy == "newton"
                or self.config.coupling.contact):
            self.ensure_compliance()

    def trace(self, start: CoupledSolution, steps: int = 40, step: float = 0.1,
              stop_below_Pa: float = 0.0) -> Branch:
        """Follow the branch of steady states from ``start`` by pseudo-arclength continuation
        (through folds, where a Δp sweep stalls); see :mod:`airwayfsi.coupling.continuation`.

        Scales: the start's largest gap reduction (at least 1 % of the rest gap) and its Δp.
        Needs the wall's Jacobian: a linear solid (``material.model = "linear"``).
        """
        if not self.wall.supports_compliance:
            raise ConfigError(f"continuation needs the wall's Jacobian, which a "
                              f"{self.config.material.model!r} solid does not give; use a "
                              "sweep (each point starts from the last) or material.model = "
                              "'linear'")
        self.ensure_compliance()
        problem = WallProblem(self.wall, self.fluid, self.config.fluid.outlet_pressure_Pa)
        d_scale = max(float(np.max(np.abs(start.state_m))),
                      0.01 * start.constriction_height_rest_m)
        return trace_branch(problem, start.state_m, start.pressure_drop_Pa, step, steps,
                            displacement_scale_m=d_scale,
                            pressure_scale_Pa=max(start.pressure_drop_Pa, 1.0),
                            stop_below_Pa=stop_below_Pa)

    def passive_pcrit(self, lowest_Pa: float = -1e5) -> PassivePcrit:
        """The passive critical closing pressure (Pa, gauge): the uniform intraluminal
        pressure, no flow, at which the lumen closes (the other faces at their reference
        pressure); see :mod:`airwayfsi.coupling.pcrit`. :class:`~airwayfsi.coupling.PcritError`
        names the range searched when it does not close there."""
        self.ensure_compliance()  # the search's wall states take hundreds of solves
        return passive_pcrit(self.wall, lowest_Pa)

    def pcrit(self, downstream_Pa: float | None = None) -> ClinicalPcrit:
        """The clinical critical closing pressure (Pa, gauge): the upstream pressure at which
        the flow ceases, the downstream pressure held (``pcrit.downstream_pressure_Pa``
        unless given), with the Starling fit ``φmax = (P_us − Pcrit)/R_us`` over the
        flow-limited branch; see :mod:`airwayfsi.coupling.clinical_pcrit`. Settings from
        ``[pcrit]``; :class:`~airwayfsi.coupling.PcritError` names the range when the airway
        does not close in it."""
        c = self.config.pcrit
        ps = c.downstream_pressure_Pa if downstream_Pa is None else float(downstream_Pa)
        if self.config.coupling.strategy == "newton" or self.config.coupling.contact:
            self.ensure_compliance()
        else:
            self.prepare_sweep(c.steps + 2 * c.branch_points)
        return clinical_pcrit(self.wall, self.fluid, ps, coupling_settings(self.config.coupling),
                              self.relaxation, start_Pa=c.upstream_start_Pa,
                              highest_Pa=c.upstream_max_Pa, steps=c.steps,
                              branch_points=c.branch_points, xtol_Pa=c.xtol_Pa,
                              limited_below=c.limited_slope)

    def solid_state(self, solution: CoupledSolution) -> SolidState:
        """Full displacement and solid-pressure fields of a converged solution; a closed state's
        contact pressure loads the wetted surface with the fluid's (its wall state is the
        response to both)."""
        state = contact_solid_state(self.wall, solution.fluid, solution.state_m,
                                    solution.contact)
        if self.displacement_scale == 1.0:
            return state
        return replace(state, displacement=state.displacement * self.displacement_scale)

    def station_points_m(self) -> FloatArray | None:
        """The fluid stations' points on the wetted surface at rest (2, n) (m), where the wall
        has them one to one (every wall but the Winkler one), else None."""
        points = getattr(self.wall, "station_points_m", None)
        return None if points is None else np.asarray(points())

    def run_summary(self, solution: CoupledSolution, state: SolidState) -> dict[str, Any]:
        """Every ``summary.json`` entry the case adds to a run: the set-up
        (:meth:`setup_report`), the case's own (:meth:`report`), and all ``warnings``."""
        own = self.report(solution, state)
        return {**self.setup_report(), **own,
                "warnings": [*self.warnings, *own.get("warnings", [])]}

    def sweep_summary(self, result: SweepResult) -> dict[str, Any]:
        """As :meth:`run_summary`, for a sweep."""
        own = self.sweep_report(result)
        return {**self.setup_report(), **own,
                "warnings": [*self.warnings, *own.get("warnings", [])]}

    # ------------------------------------------------------------------ case hooks

    def thickness(self) -> tuple[FloatArray, FloatArray]:
        """Points (2, k) of the body's contour (m) and its local thickness there (m), for the
        small-deformation check; every case provides them."""
        raise NotImplementedError(f"{type(self).__name__} does not give its thickness")

    def deformation_check(self, state: SolidState) -> dict[str, Any]:
        """:func:`~airwayfsi.solid.small_deformation_check` with the ``[validity]`` thresholds:
        |u| against the local thickness and the gap at rest (a warning for a linearised wall
        only), and the largest strain; warnings for the linear solid only (they name the
        large-deformation models), the values for every model."""
        v = self.config.validity
        points, thickness = self.thickness()
        linear = self.config.material.model == "linear"
        off = float("inf")  # a large-deformation solid has no small-deformation threshold
        check = small_deformation_check(
            self.solid, state.displacement, points, thickness,
            self.wall.constriction(np.zeros(self.wall.state_size))[1],
            v.max_displacement_over_thickness if linear else off,
            v.max_displacement_over_gap if linear else off, v.max_strain if linear else off,
            "the linear, small-deformation model is outside its range here; material.model = "
            "'neo-hookean' (or 'mooney-rivlin') models large deformations",
            first_order_gap=self.config.wall.geometry == "linearised")
        check["material_model"] = self.config.material.model
        if not linear:
            for key in ("threshold_displacement_over_thickness",
                        "threshold_displacement_over_gap", "threshold_strain"):
                check[key] = None
        return check

    def report(self, solution: CoupledSolution, state: SolidState) -> dict[str, Any]:
        """Case-specific ``summary.json`` entries of a run: the small-deformation check
        (``small_deformation``) and its ``warnings``; cases add their own."""
        check = self.deformation_check(state)
        return {"small_deformation": {k: v for k, v in check.items() if k != "warnings"},
                "warnings": check["warnings"]}

    def sweep_report(self, result: SweepResult) -> dict[str, Any]:
        """Case-specific ``summary.json`` entries of a sweep: the small-deformation check at the
        largest converged Δp."""
        last = next((p for p in reversed(result.points) if p.solution is not None), None)
        if last is None or last.solution is None:
            return {}
        check = self.deformation_check(self.solid_state(last.solution))
        return {"small_deformation": {"pressure_drop_Pa": last.pressure_drop_Pa,
                                      **{k: v for k, v in check.items() if k != "warnings"}},
                "warnings": [f"at Δp = {last.pressure_drop_Pa:g} Pa: {m}"
                             for m in check["warnings"]]}

    def files(self, solution: CoupledSolution, state: SolidState) -> ExtraFiles | None:
        """Case-specific files of a run (tables and figures); none by default."""
        return None

    def sweep_files(self, result: SweepResult) -> ExtraFiles | None:
        """Case-specific files of a sweep; none by default."""
        return None


def flat_config(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested configuration dump as dotted keys (``{"fluid.pressure_drop_Pa": 600.0}``);
    lists (``surgery``) stay whole."""
    out: dict[str, Any] = {}
    for k, v in data.items():
        if isinstance(v, dict):
            out.update(flat_config(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


#: What building a linear wall's compliance operator costs, in sparse solves of its solid:
#: one refactorisation with the wetted dofs ordered last and a dense inverse of their Schur
#: complement, 0.35–0.50 s against 3.8–10.5 ms a solve on the default in-vitro and palate
#: meshes, exact and first-order walls (47–91 solves' worth, at load ≈ 3). A sweep or search
#: expected to need more solves than this builds it first.
COMPLIANCE_BUILD_SOLVES = 100


#: A case builder: a validated configuration → a prepared :class:`Case`.
CaseBuilder = Callable[[Config], Case]
