r"""The soft-palate case: configuration → geometry → mesh → curved wall → :class:`PalateCase`.

Pipeline (``case = "palate"``, section ``[palate]``):

1. the velum contour: the packaged default (:mod:`airwayfsi.geometry.palate`), a labelled
   polyline or a PNG mask (:mod:`airwayfsi.geometry.contour`); the posterior pharyngeal wall,
   an open polyline;
2. the contour is smoothed and resampled at half the finest mesh size
   (:func:`~airwayfsi.geometry.contour.smooth_and_resample`);
3. the pharyngeal wall is checked (it must not cross the velum) and translated so that the
   minimum gap at rest is ``palate.gap_m`` (``place_pharynx``), first on the resampled contour
   (to place the mesh refinement at the constriction), then exactly on the mesh's stations;
4. gmsh meshes the contour (:func:`~airwayfsi.geometry.contour_mesh.mesh_contour`), refined
   around the constriction; the root (``attached``) is clamped;
5. :class:`~airwayfsi.coupling.curved_wall.CurvedWall` defines ``s``, ``h(s)`` and the load;
   the ``other`` faces carry ``p_ref`` (``palate.reference_pressure_Pa``, default ps).

After a solve, :meth:`PalateCase.report` checks the small-deformation assumption: the largest
displacement relative to the local thickness (the diameter of the largest disk inscribed in
the contour and touching it at the boundary point, by the shrinking-ball construction) and the
largest principal strain; above ``palate.max_displacement_ratio`` or ``palate.max_strain`` the
summary carries a warning (printed by the command line).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._types import FloatArray
from .cases import Case, make_cache, make_fluid, prepare
from .config import Config, ConfigError
from .coupling import CoupledSolution
from .coupling.curved_wall import BoundaryChain, CurvedWall
from .geometry.channel import (
    check_no_crossing,
    curved_channel,
    place_opposite_wall,
)
from .geometry.contour import (
    GeometryError,
    LabelledContour,
    contour_from_mask,
    read_contour,
    read_polyline,
    smooth_and_resample,
)
from .geometry.contour_mesh import mesh_contour
from .geometry.palate import (
    DATA_DIR,
    DEFAULT_PHARYNX_FILE,
    DEFAULT_VELUM_FILE,
    PalateGeometry,
)
from .solid import ElasticMaterial, LinearElasticSolid, SolidState
from .study import SweepResult


def _upstream_point(contour: LabelledContour, flow: str) -> FloatArray:
    root = contour.run_points("attached").mean(axis=1)
    if flow == "inspiration":
        return np.asarray(root)
    air = contour.run_points("airway")
    ends = [air[:, 0], air[:, -1]]
    return np.asarray(max(ends, key=lambda p: float(np.hypot(*(p - root)))))


def _ordered_airway(contour: LabelledContour, upstream: FloatArray) -> FloatArray:
    air = contour.run_points("airway")
    if np.hypot(*(air[:, -1] - upstream)) < np.hypot(*(air[:, 0] - upstream)):
        air = air[:, ::-1]
    return np.asarray(air)


def load_palate_geometry(config: Config) -> PalateGeometry:
    """Read, validate, smooth and place the configured velum and pharyngeal wall."""
    pc = config.palate
    pharynx_path = Path(pc.pharynx_file) if pc.pharynx_file else DATA_DIR / DEFAULT_PHARYNX_FILE
    pharynx = read_polyline(pharynx_path)
    corner: float | None = pc.corner_angle_deg
    if pc.source == "mask":
        assert pc.pixel_size_mm is not None  # checked by the config
        raw = contour_from_mask(Path(pc.velum_file), pc.pixel_size_mm, pc.velum_level,
                                pc.attachment_level, pc.attachment_points_mm,
                                pc.airway_points_mm, opposite_wall_m=pharynx)
        smoothing_mm = pc.pixel_size_mm if pc.smoothing_mm is None else pc.smoothing_mm
        corner = None  # pixel steps are not corners; the root's ends are
        source = f"mask {pc.velum_file}"
    else:
        path = Path(pc.velum_file) if pc.source == "polyline" else DATA_DIR / DEFAULT_VELUM_FILE
        raw = read_contour(path)
        smoothing_mm = 0.0 if pc.smoothing_mm is None else pc.smoothing_mm
        source = f"polyline {path}" if pc.source == "polyline" else "default velum"
    contour = smooth_and_resample(raw, 0.5 * config.mesh.size_min_m, smoothing_mm * 1e-3, corner)
    check_no_crossing(pharynx, contour.points_m, str(pharynx_path))
    upstream = _upstream_point(contour, pc.flow)
    air = _ordered_airway(contour, upstream)
    translation = np.zeros(2)
    notes = list(contour.notes)
    if pc.place_pharynx:
        pharynx, translation = place_opposite_wall(air, pharynx, pc.gap_m)
        check_no_crossing(pharynx, contour.points_m, f"{pharynx_path} (placed at the gap "
                          f"{pc.gap_m:g} m)")
        notes.append(f"pharyngeal wall translated by ({translation[0] * 1e3:.4g}, "
                     f"{translation[1] * 1e3:.4g}) mm to give the gap {pc.gap_m * 1e3:g} mm")
    channel = curved_channel(air, pharynx, contour.points_m, source="palate channel")
    return PalateGeometry(contour, raw, pharynx, translation, upstream, channel, pc.width_m,
                          source, notes)


# --------------------------------------------------------------------------- diagnostics


def local_thickness(polygon: FloatArray) -> FloatArray:
    """Local thickness (m) at each vertex of a counter-clockwise polygon (2, n).

    The diameter ``2r`` of the largest disk inside the polygon that touches it at the vertex
    (shrinking ball: ``r = min_y |y − x|² / (2 (y − x)·n)`` over the other vertices ``y`` on the
    inner side of the inward normal ``n``).
    """
    t = np.roll(polygon, -1, axis=1) - np.roll(polygon, 1, axis=1)
    t /= np.hypot(*t)
    inward = np.vstack([-t[1], t[0]])  # left of a counter-clockwise tangent
    dx = polygon[0][None, :] - polygon[0][:, None]
    dy = polygon[1][None, :] - polygon[1][:, None]
    dn = dx * inward[0][:, None] + dy * inward[1][:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(dn > 1e-12 * np.sqrt(dx * dx + dy * dy), (dx * dx + dy * dy) / (2 * dn),
                     np.inf)
    return np.asarray(2.0 * np.min(r, axis=1))


def max_principal_strain(solid: LinearElasticSolid, displacement: FloatArray) -> float:
    """Largest absolute principal strain at the quadrature points (-)."""
    g = np.asarray(solid.basis_u.interpolate(displacement).grad)  # (2, 2, nel, nq)
    exx, eyy = g[0, 0], g[1, 1]
    exy = 0.5 * (g[0, 1] + g[1, 0])
    c = 0.5 * (exx + eyy)
    r = np.sqrt((0.5 * (exx - eyy)) ** 2 + exy**2)
    return float(np.max(np.maximum(np.abs(c + r), np.abs(c - r))))


def small_deformation_check(solid: LinearElasticSolid, contour: LabelledContour,
                            displacement: FloatArray, max_ratio: float, max_strain: float,
                            ) -> dict[str, Any]:
    """Displacement relative to the local thickness and the largest strain, with warnings."""
    b = solid.basis_u
    u = np.asarray(displacement)
    mag = np.hypot(u[b.nodal_dofs[0]], u[b.nodal_dofs[1]])
    if b.facet_dofs.size:
        mag = np.concatenate([mag, np.hypot(u[b.facet_dofs[0]], u[b.facet_dofs[1]])])
    thick = local_thickness(contour.points_m)
    ratio_best, where = 0.0, np.zeros(2)
    thickness_there = float("nan")
    for name in (solid.mesh.boundaries or {}):
        pts, dx, dy = solid.boundary_nodes(name)
        um = np.hypot(u[dx], u[dy])
        k = np.argmin((pts[0][:, None] - contour.points_m[0][None, :]) ** 2
                      + (pts[1][:, None] - contour.points_m[1][None, :]) ** 2, axis=1)
        ratio = um / thick[k]
        i = int(np.argmax(ratio))
        if ratio[i] > ratio_best:
            ratio_best, where, thickness_there = float(ratio[i]), pts[:, i], float(thick[k[i]])
    strain = max_principal_strain(solid, u)
    warnings = []
    if ratio_best > max_ratio:
        warnings.append(
            f"small-deformation assumption: the wall moves by {ratio_best:.3g} of its local "
            f"thickness ({thickness_there * 1e3:.3g} mm) at ({where[0] * 1e3:.4g}, "
            f"{where[1] * 1e3:.4g}) mm, above the threshold {max_ratio:g} "
            "(palate.max_displacement_ratio); linear kinematics may be inaccurate")
    if strain > max_strain:
        warnings.append(f"small-deformation assumption: the largest principal strain is "
                        f"{strain:.3g}, above the threshold {max_strain:g} (palate.max_strain)")
    return {
        "max_displacement_m": float(np.max(mag)),
        "max_displacement_over_thickness": ratio_best,
        "thickness_there_m": thickness_there,
        "location_m": [float(where[0]), float(where[1])],
        "max_principal_strain": strain,
        "threshold_displacement_over_thickness": max_ratio,
        "threshold_strain": max_strain,
        "warnings": warnings,
    }


def boundary_loop(solid: LinearElasticSolid) -> tuple[FloatArray, np.ndarray, np.ndarray,
                                                      list[str]]:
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
    if _area(pts) < 0:  # counter-clockwise, like the contour
        order = np.r_[0, np.arange(len(dx) - 1, 0, -1)]
        shifted = [labels[(j - 1) % len(labels)] for j in order]
        return (pts[:, order], np.array(dx)[order], np.array(dy)[order], shifted)
    return pts, np.array(dx), np.array(dy), labels


def _area(p: FloatArray) -> float:
    return 0.5 * float(np.sum(p[0] * np.roll(p[1], -1) - np.roll(p[0], -1) * p[1]))


# --------------------------------------------------------------------------- the case


@dataclass
class PalateCase(Case):
    """The soft-palate case (see the module docstring); ``geometry`` is a PalateGeometry."""

    palate: PalateGeometry | None = None

    @property
    def curved_wall(self) -> CurvedWall:
        """The wall (a :class:`CurvedWall`)."""
        assert isinstance(self.wall, CurvedWall)
        return self.wall

    def deformation_check(self, state: SolidState) -> dict[str, Any]:
        """:func:`small_deformation_check` with the configured thresholds."""
        assert self.palate is not None
        pc = self.config.palate
        return small_deformation_check(self.solid, self.palate.contour, state.displacement,
                                       pc.max_displacement_ratio, pc.max_strain)

    def report(self, solution: CoupledSolution, state: SolidState) -> dict[str, Any]:
        """Summary entries: the geometry, the small-deformation check and its warnings."""
        assert self.palate is not None
        g = self.palate
        w = self.curved_wall
        check = self.deformation_check(state)
        i = int(np.argmin(w.h_rest_m))
        return {
            "palate": {
                "source": g.source,
                "gap_rest_m": float(np.min(w.h_rest_m)),
                "constriction_wall_point_m": [float(v) for v in w.channel.wall_points_m[:, i]],
                "channel_length_m": float(w.x_m[-1]),
                "inlet_height_m": w.inlet_height_m,
                "width_m": w.width_m,
                "reference_pressure_Pa": w.reference_pressure_Pa,
                "pharynx_translation_m": [float(v) for v in g.translation_m],
                "contour_vertices": g.contour.n,
                "notes": g.notes,
            },
            "small_deformation": {k: v for k, v in check.items() if k != "warnings"},
            "warnings": check["warnings"],
        }

    def sweep_report(self, result: SweepResult) -> dict[str, Any]:
        """The small-deformation check at the largest converged Δp of a sweep."""
        last = next((p for p in reversed(result.points) if p.solution is not None), None)
        if last is None or last.solution is None:
            return {}
        check = self.deformation_check(self.solid_state(last.solution))
        return {"small_deformation": {"pressure_drop_Pa": last.pressure_drop_Pa,
                                      **{k: v for k, v in check.items() if k != "warnings"}},
                "warnings": [f"at Δp = {last.pressure_drop_Pa:g} Pa: {m}"
                             for m in check["warnings"]]}

    def write_outputs(self, directory: Path, solution: CoupledSolution,
                      state: SolidState) -> None:
        """``contour.csv`` (rest and deformed boundary), ``channel.csv`` and ``velum.png``."""
        from .io import write_csv
        from .palate_plots import velum_figure
        from .plotting import save

        pts, dx, dy, labels = boundary_loop(self.solid)
        u = state.displacement
        write_csv(directory / "contour.csv", {
            "x_m": pts[0], "y_m": pts[1], "ux_m": u[dx], "uy_m": u[dy],
            "x_deformed_m": pts[0] + u[dx], "y_deformed_m": pts[1] + u[dy],
            "boundary": labels})
        w = self.curved_wall
        ch = w.channel
        write_csv(directory / "channel.csv", {
            "s_m": w.x_m, "x_wall_m": ch.wall_points_m[0], "y_wall_m": ch.wall_points_m[1],
            "x_pharynx_m": ch.opposite_points_m[0], "y_pharynx_m": ch.opposite_points_m[1],
            "h_rest_m": w.h_rest_m, "h_m": solution.gap_m, "d_m": solution.displacement_m,
            "p_Pa": solution.fluid.pressure_Pa, "p_rigid_Pa": solution.rigid.pressure_Pa})
        assert self.palate is not None
        save(velum_figure(pts, [(solution.pressure_drop_Pa, u[dx], u[dy])],
                          self.palate.pharynx_m, solution), directory / "velum.png")

    def write_sweep_outputs(self, directory: Path, result: SweepResult) -> None:
        """``velum.png``: the velum at rest and at up to four converged Δp of the sweep."""
        from .palate_plots import velum_figure
        from .plotting import save

        done = [p for p in result.points if p.solution is not None and p.pressure_drop_Pa > 0]
        if not done:
            return
        picks = sorted({int(round(k)) for k in np.linspace(0, len(done) - 1, min(4, len(done)))})
        pts, dx, dy, _ = boundary_loop(self.solid)
        shapes = []
        for k in picks:
            p = done[k]
            assert p.solution is not None
            u = self.solid_state(p.solution).displacement
            shapes.append((p.pressure_drop_Pa, u[dx], u[dy]))
        assert self.palate is not None
        save(velum_figure(pts, shapes, self.palate.pharynx_m, None), directory / "velum.png")


def build_palate_case(config: Config) -> PalateCase:
    """Read and place the geometry, mesh it, assemble the solid and the curved wall."""
    if config.material.element == "p1":
        raise ConfigError("material.element: the palate case needs quadratic elements "
                          "('taylor-hood' or 'p2'), got 'p1'")
    pc = config.palate
    t0 = time.perf_counter()
    geom = load_palate_geometry(config)
    i = geom.channel.constriction_index
    refine = (float(geom.channel.wall_points_m[0, i]), float(geom.channel.wall_points_m[1, i]))
    mesh = mesh_contour(geom.contour, config.mesh.size_min_m, config.mesh.size_max_m, refine,
                        config.mesh.refine_distance_m)
    t1 = time.perf_counter()
    material = ElasticMaterial(config.material.youngs_modulus_Pa, config.material.poisson_ratio)
    solid = LinearElasticSolid(mesh, material, clamped=["attached"],
                               element=config.material.element, lazy=True)
    pharynx = geom.pharynx_m
    if pc.place_pharynx:  # exactly on the mesh's stations
        chain = BoundaryChain(solid, "airway", geom.upstream_point_m)
        pharynx, shift = place_opposite_wall(chain.points_m, pharynx, pc.gap_m)
        check_no_crossing(pharynx, geom.contour.points_m, "pharyngeal wall")
        geom = PalateGeometry(geom.contour, geom.raw_contour, pharynx,
                              geom.translation_m + shift, geom.upstream_point_m, geom.channel,
                              geom.width_m, geom.source, geom.notes)
    p_ref = (config.fluid.outlet_pressure_Pa if pc.reference_pressure_Pa is None
             else pc.reference_pressure_Pa)
    others = [b for b in (mesh.boundaries or {}) if b == "other"]
    try:
        wall = CurvedWall(solid, "airway", pharynx, geom.upstream_point_m, pc.width_m,
                          pc.inlet_height_m, p_ref, others, geom.contour.points_m,
                          "direct" if config.coupling.operator == "direct" else "auto")
    except ValueError as err:
        raise GeometryError(f"palate: {err}") from None
    t2 = time.perf_counter()
    case = PalateCase(config, geom, mesh, solid, wall, make_fluid(config),
                      {"mesh": t1 - t0, "assemble": t2 - t1}, cache=make_cache(config),
                      palate=geom)
    prepare(case)
    return case
