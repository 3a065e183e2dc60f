"""The in-vitro case in 3D (``case = "invitro-3d"``): the cylinder as a tube spanning the pipe.

The paper's cylinder (radius R, resting on the lower wall, gap hc under the flat upper wall at
``H0 = 2R + hc``) extruded across the pipe's width ``W = geometry.width_m`` (25 mm by default,
the square pipe of model-defaults §1), ``−W/2 ≤ z ≤ W/2``. **Assumed supports**: the lower half
of the tube (y < R) lies clamped in its cradle as in 2D, and the tube is clamped on both end
faces, where it meets the pipe's side walls ("fixed at its two ends"). Linear Taylor–Hood
tetrahedra (:class:`~airwayfsi.solid.linear3d.LinearElasticSolid3D`) on the 2D cross-section
mesh (``[mesh]``, coarser by default: :data:`~airwayfsi.config.INVITRO3D_DEFAULTS`) extruded
in ``tube3d.n_strips × tube3d.layers_per_strip`` layers.

The fluid is ``n_strips`` spanwise strips of the configured 1D model at the common Δp
(:mod:`airwayfsi.coupling.strips`), each with the first-order gap of its centre line; the flow
rate is the sum of the strips'. :meth:`Tube3DCase.solve` returns a
:class:`~airwayfsi.coupling.CoupledSolution` for the summary and the plots: the profile of the
strip with the narrowest gap (at mid-span) and the total flow rates; every strip's result is in
``strips.csv`` and the summary's ``tube3d`` entry. :meth:`Tube3DCase.sweep` solves each Δp
from the last converged state; continuation and the Pcrit searches are refused.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from .._types import FloatArray
from ..config import Config
from ..coupling import CoupledSolution, SolidWall, SweepPoint, SweepResult
from ..coupling.strips import StripSolution, StripWall, rigid_strip_flows, solve_strips
from ..errors import ConfigError, CouplingError, FluidModelError
from ..geometry import InVitroGeometry, InVitroShellGeometry, mesh_invitro
from ..geometry.extrude import extrude_mesh, tube_levels
from ..geometry.mesh import estimate_triangles
from ..io.results import ExtraFiles
from ..solid import ElasticMaterial, FilledCavitySolid, SolidState
from ..solid.linear3d import LinearElasticSolid3D
from .base import Case, check_mesh_budget, coupling_settings, make_cache, make_fluid
from .invitro_shell import linear_core, ring_section_mesh

#: The end faces and the cradle: the tube's clamped boundaries.
CLAMPED = ("clamped", "end_lo", "end_hi")


@dataclass
class Tube3DCase(Case):
    """The 3D in-vitro tube; ``wall`` is a :class:`~airwayfsi.coupling.strips.StripWall`."""

    geometry: InVitroGeometry
    #: The strips' last steady state (for :meth:`solid_state`, :meth:`report`, :meth:`files`).
    last: StripSolution | None = None

    @property
    def strips(self) -> StripWall:
        """The wall, typed."""
        assert isinstance(self.wall, StripWall)
        return self.wall

    @classmethod
    def reusable_keys(cls, config: Config) -> frozenset[str]:
        """Every fluid key (the builder reads only the tissue pressure, which
        :meth:`reconfigured` gives the wall) and Young's modulus with a compliance operator
        (``coupling.operator`` not ``"direct"``): a study over them reuses the tube's mesh,
        factorisation and operator instead of its set-up of several seconds."""
        return cls._linear_keys(config)

    def reconfigured(self, config: Config) -> Tube3DCase:
        """:meth:`Case.reconfigured`, without the last strips' solution (of the other
        configuration)."""
        case = super().reconfigured(config)
        assert isinstance(case, Tube3DCase)
        case.last = None
        return case

    def _reconfigure_wall(self, wall: SolidWall, config: Config) -> None:
        """The tissue pressure, as the builder sets it."""
        if isinstance(wall, StripWall):
            wall.tissue_pressure_Pa = config.fluid.tissue_pressure_Pa or 0.0

    def thickness(self) -> tuple[FloatArray, FloatArray]:
        """The cross-section's outline and its thickness (m): the diameter 2R, or the latex
        wall's ``t`` for the shell."""
        r = self.geometry.radius_m
        th = np.linspace(0.0, 2.0 * np.pi, 181)[:-1]
        t = (self.config.shell.thickness_m if self.config.tube3d.body == "shell"
             else 2.0 * r)
        return np.vstack([r * np.cos(th), r * (1.0 + np.sin(th))]), np.full(th.size, t)

    def water_core(self, state: SolidState) -> dict[str, Any]:
        """The shell's water core in a solid state: its pressure (Pa, the pre-pressure plus
        the volume constraint's multiplier), its volume at rest and when sealed (m³), the
        linearised volume change after sealing that the constraint holds (m³, zero to
        round-off) and the relative change of the deformed P2 core's volume (second order in
        |u|/R, the linear model's own error). Empty for the solid tube."""
        solid = self.solid
        if not isinstance(solid, FilledCavitySolid):
            return {}
        p0 = self.config.shell.pre_pressure_Pa
        c = linear_core(solid, state, p0, self.displacement_scale, solid.cavity_volume)
        return {"pressure_Pa": c.pressure_Pa, "pre_pressure_Pa": p0,
                "volume_rest_m3": c.rest, "volume_sealed_m3": c.sealed,
                "linearised_volume_change_after_sealing_m3": c.change_after_sealing,
                "deformed_volume_m3": c.deformed,
                "deformed_volume_change_relative": c.deformed_change_relative}

    def solve_strips(self, pressure_drop_Pa: float | None = None,
                     initial_state_m: np.ndarray | None = None) -> StripSolution:
        """The strips' coupled steady state at Δp (default the configured one), from rest or
        from a stacked strip state (``CoupledSolution.state_m`` of an earlier solve)."""
        dp = self.config.fluid.pressure_drop_Pa if pressure_drop_Pa is None else pressure_drop_Pa
        if self.config.coupling.strategy == "newton":
            self.ensure_compliance()
        self.last = solve_strips(self.strips, self.fluid, dp, self.config.fluid.outlet_pressure_Pa,
                                 coupling_settings(self.config.coupling), self.relaxation(),
                                 initial_state_m)
        return self.last

    def solve(self, pressure_drop_Pa: float | None = None,
              initial_displacement_m: np.ndarray | None = None) -> CoupledSolution:
        """The strips' steady state (:meth:`solve_strips`) as a
        :class:`~airwayfsi.coupling.CoupledSolution`: the narrowest strip's profile, the total
        flow rates; ``initial_displacement_m`` a stacked strip state to start from (the
        ``state_m`` of an earlier solution of this case)."""
        return self.as_coupled(self.solve_strips(pressure_drop_Pa, initial_displacement_m))

    def as_coupled(self, sol: StripSolution) -> CoupledSolution:
        """The narrowest strip's profile with the total flow rates (module docstring)."""
        w = self.strips
        d = sol.state_m.reshape(w.n_strips, -1)
        h_rest = w.h_rest_m.reshape(w.n_strips, -1)
        j = int(np.argmin(np.min(h_rest - d, axis=1)))
        gap = h_rest[j] - d[j]
        i = int(np.argmin(gap))
        fluid = replace(sol.fluids[j], flow_rate_m3_s=sol.flow_rate_m3_s)
        rigid = replace(sol.rigid[j], flow_rate_m3_s=sol.rigid_flow_rate_m3_s)
        return CoupledSolution(
            pressure_drop_Pa=sol.pressure_drop_Pa, x_m=w.x_m, h_rest_m=h_rest[j], gap_m=gap,
            displacement_m=d[j], fluid=fluid, rigid=rigid, state_m=sol.state_m,
            constriction_x_m=float(w.x_m[i]), constriction_height_m=float(gap[i]),
            constriction_height_rest_m=float(np.min(h_rest[j])), iterations=sol.iterations,
            residuals=sol.residuals, strategy=sol.strategy)

    def _unsupported(self, what: str) -> ConfigError:
        return ConfigError(f"case = 'invitro-3d': {what} is not implemented for the strips "
                           "(airwayfsi run and sweep are)")

    def sweep(self, pressure_drops_Pa: Sequence[float] | np.ndarray,
              progress: Callable[[SweepPoint], None] | None = None) -> SweepResult:
        """The strips' steady state at each Δp in order, each from the last converged state; a
        point that fails is recorded with its reason (:class:`~airwayfsi.coupling.SweepPoint`)
        and the next starts from the last converged state."""
        self.prepare_sweep(len(pressure_drops_Pa))
        w = self.strips
        h_rest_c = float(np.min(w.h_rest_m))
        points: list[SweepPoint] = []
        start: FloatArray | None = None
        settings = coupling_settings(self.config.coupling)
        for dp in pressure_drops_Pa:
            try:
                sol = solve_strips(w, self.fluid, float(dp), self.config.fluid.outlet_pressure_Pa,
                                   settings, self.relaxation(), start)
                self.last = sol
                start = sol.state_m
                pt = SweepPoint(float(dp), sol.rigid_flow_rate_m3_s, h_rest_c, "converged",
                                self.as_coupled(sol), "", sol.iterations)
            except CouplingError as err:
                pt = SweepPoint(float(dp), self._rigid_flow_rate(float(dp)), h_rest_c,
                                err.outcome, None, str(err), err.iterations)
            points.append(pt)
            if progress:
                progress(pt)
        return SweepResult(points)

    def _rigid_flow_rate(self, dp: float) -> float:
        """The rigid tube's total flow rate (m³/s) at Δp, the sum over the strips at rest
        (NaN if the fluid model fails there)."""
        try:
            flows = rigid_strip_flows(self.strips, self.fluid, dp,
                                      self.config.fluid.outlet_pressure_Pa)
        except FluidModelError:
            return float("nan")
        return float(sum(f.flow_rate_m3_s for f in flows))

    def sweep_report(self, result: SweepResult) -> dict[str, Any]:
        """The strips at the last converged Δp (``tube3d``), its small-deformation check and,
        for the shell, its ``water_core``."""
        if self.last is None:
            return {}
        state = self.solid_state(self.as_coupled(self.last))
        check = self.deformation_check(state)
        core = ({"water_core": self.water_core(state)} if self.config.tube3d.body == "shell"
                else {})
        return {**core, "small_deformation": {"pressure_drop_Pa": self.last.pressure_drop_Pa,
                                      **{k: v for k, v in check.items() if k != "warnings"}},
                "warnings": [f"at Δp = {self.last.pressure_drop_Pa:g} Pa: {m}"
                             for m in check["warnings"]],
                "tube3d": {"pressure_drop_Pa": self.last.pressure_drop_Pa,
                           "strips": {k: np.asarray(v).tolist()
                                      for k, v in self.strip_table(self.last).items()}}}

    def trace(self, *args: Any, **kwargs: Any) -> Any:
        """Not implemented for the strips (ConfigError)."""
        raise self._unsupported("continuation")

    def passive_pcrit(self, *args: Any, **kwargs: Any) -> Any:
        """Not implemented for the strips (ConfigError)."""
        raise self._unsupported("the passive Pcrit")

    def pcrit(self, *args: Any, **kwargs: Any) -> Any:
        """Not implemented for the strips (ConfigError)."""
        raise self._unsupported("the clinical Pcrit")

    def solid_state(self, solution: CoupledSolution) -> SolidState:
        """The 3D solid state of the last strips' solution (the wall pressure of every strip
        on its band)."""
        if self.last is None:
            raise ValueError("solid_state: solve the case first")
        state = self.strips.state(self.last.pressure_Pa - self.strips.tissue_pressure_Pa)
        if self.displacement_scale == 1.0:
            return state
        # a case reconfigured to another E: the built solid's displacement scaled
        return replace(state, displacement=state.displacement * self.displacement_scale)

    def strip_table(self, sol: StripSolution) -> dict[str, Any]:
        """Per strip: centre ``z`` (m), flow rate (m³/s, deformed and rigid), narrowest gap (m)
        and its ``x`` (m)."""
        w = self.strips
        gaps = (w.h_rest_m - sol.state_m).reshape(w.n_strips, -1)
        return {"strip": np.arange(w.n_strips), "z_m": w.strip_centres_m,
                "flow_rate_m3_s": np.array([f.flow_rate_m3_s for f in sol.fluids]),
                "flow_rate_rigid_m3_s": np.array([f.flow_rate_m3_s for f in sol.rigid]),
                "constriction_height_m": gaps.min(axis=1),
                "constriction_x_m": w.x_m[np.argmin(gaps, axis=1)]}

    def deformation_check(self, state: SolidState) -> dict[str, Any]:
        """The small-deformation check of the 3D tube: the largest |u| over the wall's
        thickness (2R, or the shell's t) and over the gap at rest hc (the strips' first-order
        gap), with the ``[validity]`` thresholds and a warning for each exceeded; the strain
        is not evaluated in 3D."""
        v = self.config.validity
        b = self.solid.basis_u
        dofs = np.hstack([b.nodal_dofs, b.edge_dofs])  # every P2 node
        mag = np.linalg.norm(np.asarray(state.displacement)[dofs], axis=0)
        i = int(np.argmax(mag))
        umax = float(mag[i])
        where = b.doflocs[:, dofs[0, i]]
        thickness = float(self.thickness()[1][0])
        gap = float(np.min(self.strips.h_rest_m))
        ratio, gap_ratio = umax / thickness, umax / gap
        warnings = []
        if ratio > v.max_displacement_over_thickness:
            warnings.append(
                f"small-deformation assumption: the tube moves by {ratio:.3g} of its "
                f"thickness ({thickness * 1e3:.3g} mm) at ({where[0] * 1e3:.4g}, "
                f"{where[1] * 1e3:.4g}, {where[2] * 1e3:.4g}) mm, above the threshold "
                f"{v.max_displacement_over_thickness:g} "
                "(validity.max_displacement_over_thickness); the 3D solid is linear")
        if gap_ratio > v.max_displacement_over_gap:
            warnings.append(
                f"small-deformation assumption: the tube moves by {umax * 1e3:.3g} mm, "
                f"{gap_ratio:.3g} of the gap at rest ({gap * 1e3:.3g} mm), above the "
                f"threshold {v.max_displacement_over_gap:g} "
                "(validity.max_displacement_over_gap): the strips' first-order gap "
                "d = u_y − y'u_x no longer describes the deformed wall")
        return {"max_displacement_m": umax, "max_displacement_over_thickness": ratio,
                "thickness_m": thickness, "location_m": [float(c) for c in where],
                "max_displacement_over_gap": gap_ratio,
                "threshold_displacement_over_thickness": v.max_displacement_over_thickness,
                "threshold_displacement_over_gap": v.max_displacement_over_gap,
                "material_model": self.config.material.model, "warnings": warnings}

    def report(self, solution: CoupledSolution, state: SolidState) -> dict[str, Any]:
        """The ``tube3d`` entry (strips, mesh, the largest |u| (m), the strips' table), the
        small-deformation check (:meth:`deformation_check`) and, for the shell, the
        ``water_core``."""
        if self.last is None:
            return {"warnings": []}
        w = self.strips
        body = self.config.tube3d.body
        core = {"water_core": self.water_core(state)} if body == "shell" else {}
        check = self.deformation_check(state)
        return {**core, "small_deformation": {k: v for k, v in check.items() if k != "warnings"},
                "tube3d": {
            "body": body, "thickness_m": float(self.thickness()[1][0]),
            "length_m": w.width_m, "n_strips": w.n_strips, "strip_width_m": w.strip_width_m,
            "stations_per_strip": int(w.x_m.size), "supports": list(CLAMPED),
            "max_displacement_m": check["max_displacement_m"],
            "strips": {k: np.asarray(v).tolist() for k, v in self.strip_table(self.last).items()},
        }, "warnings": check["warnings"]}

    def files(self, solution: CoupledSolution, state: SolidState) -> ExtraFiles | None:
        """``strips.csv`` (:meth:`strip_table`) and ``strip_profiles.csv`` (every strip's
        stations, gaps and pressures)."""
        if self.last is None:
            return None
        w, sol = self.strips, self.last
        m = w.x_m.size
        profiles = {"strip": np.repeat(np.arange(w.n_strips), m),
                    "z_m": np.repeat(w.strip_centres_m, m), "x_m": np.tile(w.x_m, w.n_strips),
                    "h_rest_m": w.h_rest_m, "h_m": w.h_rest_m - sol.state_m,
                    "p_Pa": sol.pressure_Pa,
                    "p_rigid_Pa": np.concatenate([f.pressure_Pa for f in sol.rigid])}
        return ExtraFiles(tables={"strips.csv": self.strip_table(sol),
                                  "strip_profiles.csv": profiles})


def tube_mesh(config: Config) -> tuple[Any, FloatArray, FloatArray]:
    """The tube's mesh and its strips' edges and centre lines (m): the cross-section (the
    solid disk, or the latex ring of ``tube3d.body = "shell"``) extruded."""
    g, m, t = config.geometry, config.mesh, config.tube3d
    geometry = InVitroGeometry(radius_m=g.radius_m, gap_m=g.gap_m, width_m=g.width_m)
    levels, edges, centres = tube_levels(g.width_m, t.n_strips, t.layers_per_strip)
    if t.body == "shell":
        ring = ring_section_mesh(config, shell_geometry(config), 3.0 * (levels.size - 1))
        return extrude_mesh(ring, levels), edges, centres
    th = np.linspace(0.0, 2.0 * np.pi, 181)[:-1]
    disk = np.vstack([g.radius_m * np.cos(th), g.radius_m * (1.0 + np.sin(th))])
    triangles = estimate_triangles(disk, m.size_min_m, m.size_max_m, (0.0, 2.0 * g.radius_m),
                                   m.refine_distance_m)
    check_mesh_budget(3.0 * triangles * (levels.size - 1), m)
    section = mesh_invitro(geometry, m.size_min_m, m.size_max_m, m.refine_distance_m)
    return extrude_mesh(section, levels), edges, centres


def shell_geometry(config: Config) -> InVitroShellGeometry:
    """The latex tube's cross-section (``[geometry]`` and ``shell.thickness_m``)."""
    g = config.geometry
    return InVitroShellGeometry(radius_m=g.radius_m, gap_m=g.gap_m, width_m=g.width_m,
                                thickness_m=config.shell.thickness_m)


def build_invitro_3d(config: Config) -> Tube3DCase:
    """Mesh and assemble the tube (with its water core for ``tube3d.body = "shell"``), build
    the strips' wall (its compliance when configured)."""
    g = config.geometry
    shell = config.tube3d.body == "shell"
    geometry = shell_geometry(config) if shell else InVitroGeometry(
        radius_m=g.radius_m, gap_m=g.gap_m, width_m=g.width_m)
    t0 = time.perf_counter()
    mesh, edges, centres = tube_mesh(config)
    t1 = time.perf_counter()
    material = ElasticMaterial(config.material.youngs_modulus_Pa, config.material.poisson_ratio)
    base = LinearElasticSolid3D(mesh, material, clamped=list(CLAMPED), lazy=True)
    solid: LinearElasticSolid3D | FilledCavitySolid = (
        FilledCavitySolid(base, "cavity") if shell else base)
    t2 = time.perf_counter()
    xf = config.mesh.fluid_extent * geometry.radius_m
    operator: Literal["auto", "direct"] = (
        "direct" if config.coupling.operator == "direct" else "auto")
    p0 = config.shell.pre_pressure_Pa if shell else 0.0
    wall = StripWall(solid, "wetted", geometry.channel_height_m, geometry.wall_slope, (-xf, xf),
                     edges, centres, geometry.width_m, geometry.channel_height_m, operator,
                     reference_pressure_Pa=p0, reference_boundaries=["cavity"] if p0 else [])
    wall.tissue_pressure_Pa = config.fluid.tissue_pressure_Pa or 0.0
    case = Tube3DCase(config, geometry, mesh, solid, wall, make_fluid(config.fluid),
                      {"mesh": t1 - t0, "assemble": t2 - t1}, cache=make_cache(config.coupling))
    if config.coupling.operator != "direct":
        case.ensure_compliance()  # the 3D system has more unknowns than a solve-per-iteration pays
    return case
