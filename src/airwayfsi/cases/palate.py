r"""The soft-palate case (``case = "palate"``): configuration → geometry → mesh → curved wall.

Pipeline (section ``[palate]``):

1. the velum contour: the packaged default (:mod:`airwayfsi.geometry.palate`), a labelled
   polyline (read by :mod:`airwayfsi.io.inputs`) or a midsagittal segmentation, PNG, DICOM,
   NIfTI or NRRD (read by :mod:`airwayfsi.io.images`; its labels are checked to occur in it,
   its spacing is the metadata's; the contour is extracted by
   :func:`~airwayfsi.geometry.contour.contour_from_mask`); the posterior pharyngeal wall, an
   open polyline, or the side facing the velum of the wall's pixels in the mask
   (:func:`~airwayfsi.geometry.contour.wall_from_mask`);
2. the contour is smoothed and resampled at half the finest mesh size
   (:func:`~airwayfsi.geometry.contour.smooth_and_resample`);
3. the pharyngeal wall is checked (it must not cross the velum) and translated so that the
   minimum gap at rest is ``palate.gap_m`` (``place_pharynx``), first on the resampled contour
   (to place the mesh refinement at the constriction), then exactly on the mesh's stations;
4. gmsh meshes the contour (:func:`~airwayfsi.geometry.mesh.mesh_contour`), refined around the
   constriction; the root (``attached``) is clamped;
5. ``[[surgery]]`` (virtual surgery, :func:`operate`): after step 3 the velum is resected or
   thinned, the wall advanced, in order (:mod:`airwayfsi.geometry.surgery`), on the wall as
   placed for the velum before surgery (not placed again); stiffening multiplies Young's
   modulus per element in a band of the midline (:func:`modulus_factors`);
6. :class:`~airwayfsi.coupling.CurvedWall` defines ``s``, ``h(s)`` and the load; the ``other``
   faces carry ``p_ref`` (``fluid.tissue_pressure_Pa`` or ``palate.reference_pressure_Pa``,
   default ps).

After a solve the case checks the small-deformation assumption as every case does
(:meth:`Case.deformation_check`), with the local thickness of the velum's contour
(:func:`~airwayfsi.geometry.polygon.local_thickness`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._types import FloatArray
from ..config import Config, SurgeryConfig
from ..coupling import CoupledSolution, CurvedWall, SolidWall, SweepResult
from ..coupling.exact_wall import ExactFEWall, PolylineWall
from ..coupling.hyperelastic_wall import HyperelasticWall
from ..errors import ConfigError, GeometryError, SurgeryError
from ..geometry.channel import check_no_crossing, curved_channel, place_opposite_wall
from ..geometry.contour import (
    LabelledContour,
    contour_from_mask,
    smooth_and_resample,
    wall_from_mask,
)
from ..geometry.mesh import estimate_triangles, mesh_contour
from ..geometry.palate import DATA_DIR, DEFAULT_PHARYNX_FILE, DEFAULT_VELUM_FILE, PalateGeometry
from ..geometry.polygon import local_thickness
from ..geometry.surgery import (
    advance_wall,
    band_modulus_factors,
    polyline_length,
    resect_tip,
    thin_airway_side,
    velum_midline,
)
from ..io.images import Segmentation, check_labels, read_segmentation
from ..io.inputs import read_contour, read_polyline
from ..io.results import ExtraFiles
from ..plotting import velum_figure
from ..solid import (
    BoundaryChain,
    ElasticMaterial,
    LinearElasticSolid,
    Solid,
    SolidState,
    boundary_loop,
)
from .base import Case, check_mesh_budget, make_cache, make_fluid, make_hyperelastic_solid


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


def _mask_pixel_size(pixel_size_mm: float | None, seg: Segmentation) -> tuple[float, float]:
    """(row, column) pixel spacing (mm): the metadata's, else ``palate.pixel_size_mm``; both
    given must agree (to 1e-6 relative)."""
    if seg.spacing_m is None:
        assert pixel_size_mm is not None  # the configuration requires it for a PNG
        return pixel_size_mm, pixel_size_mm
    meta = (seg.spacing_m[0] * 1e3, seg.spacing_m[1] * 1e3)
    if pixel_size_mm is not None and any(abs(v - pixel_size_mm) > 1e-6 * v for v in meta):
        raise ConfigError(f"palate.pixel_size_mm = {pixel_size_mm:g} mm disagrees with the "
                          f"spacing in {seg.source}'s metadata ({meta[0]:.6g} mm between rows, "
                          f"{meta[1]:.6g} mm between columns); remove it to use the metadata")
    return meta


def load_palate_geometry(config: Config) -> PalateGeometry:
    """Read, validate, smooth and place the configured velum and pharyngeal wall."""
    pc = config.palate
    corner: float | None = pc.corner_angle_deg
    mask_notes: list[str] = []
    if pc.source == "mask":
        seg = read_segmentation(pc.velum_file, pc.slice_index, "palate.slice_index")
        tolerance = 0 if seg.label_map else 32
        check_labels(seg, {"palate.velum_level": (pc.velum_level, "velum"),
                           "palate.attachment_level": (pc.attachment_level, "hard-palate"),
                           "palate.pharynx_level": (pc.pharynx_level, "pharyngeal-wall")},
                     tolerance)
        size_mm = _mask_pixel_size(pc.pixel_size_mm, seg)
        smoothing_mm = (0.5 * (size_mm[0] + size_mm[1]) if pc.smoothing_mm is None
                        else pc.smoothing_mm)
        if pc.pharynx_level is not None:
            pharynx_path = Path(f"{seg.source} (pharyngeal wall, level {pc.pharynx_level})")
            pharynx = wall_from_mask(seg.labels, size_mm, pc.pharynx_level, pc.velum_level,
                                     smoothing_mm * 1e-3, seg.source, tolerance)
        else:
            pharynx_path = Path(pc.pharynx_file)
            pharynx = read_polyline(pharynx_path)
        raw = contour_from_mask(seg.labels, size_mm, pc.velum_level,
                                pc.attachment_level, pc.attachment_points_mm,
                                pc.airway_points_mm, opposite_wall_m=pharynx,
                                source=seg.source, tolerance=tolerance)
        corner = None  # pixel steps are not corners; the root's ends are
        source = f"mask {seg.source}"
        mask_notes.append(f"mask orientation: {seg.orientation}")
    else:
        pharynx_path = (Path(pc.pharynx_file) if pc.pharynx_file
                        else DATA_DIR / DEFAULT_PHARYNX_FILE)
        pharynx = read_polyline(pharynx_path)
        path = Path(pc.velum_file) if pc.source == "polyline" else DATA_DIR / DEFAULT_VELUM_FILE
        raw = read_contour(path)
        smoothing_mm = 0.0 if pc.smoothing_mm is None else pc.smoothing_mm
        source = f"polyline {path}" if pc.source == "polyline" else "default velum"
    contour = smooth_and_resample(raw, 0.5 * config.mesh.size_min_m, smoothing_mm * 1e-3, corner)
    check_no_crossing(pharynx, contour.points_m, str(pharynx_path))
    upstream = _upstream_point(contour, pc.flow)
    air = _ordered_airway(contour, upstream)
    translation = np.zeros(2)
    notes = list(contour.notes) + mask_notes
    if pc.place_pharynx:
        pharynx, translation = place_opposite_wall(air, pharynx, pc.gap_m)
        check_no_crossing(pharynx, contour.points_m, f"{pharynx_path} (placed at the gap "
                          f"{pc.gap_m:g} m)")
        notes.append(f"pharyngeal wall translated by ({translation[0] * 1e3:.4g}, "
                     f"{translation[1] * 1e3:.4g}) mm to give the gap {pc.gap_m * 1e3:g} mm")
    channel = curved_channel(air, pharynx, contour.points_m, source="palate channel")
    return PalateGeometry(contour, raw, pharynx, translation, upstream, channel, pc.width_m,
                          source, notes)


def operate(geom: PalateGeometry, surgery: Sequence[SurgeryConfig], pharynx_m: FloatArray,
            spacing_m: float, corner_angle_deg: float | None, flow: str) -> PalateGeometry:
    """The geometry after the velum and wall operations of ``surgery``, in order
    (:mod:`airwayfsi.geometry.surgery`; stiffening acts on the material, not here).

    ``pharynx_m`` (2, m) is the pharyngeal wall as placed before surgery (m); nothing is
    re-placed. After each operation the contour is resampled at ``spacing_m`` (m) and checked
    against the wall; :class:`SurgeryError` names the ``surgery.i`` field at fault.
    """
    contour, pharynx = geom.contour, np.asarray(pharynx_m, dtype=float)
    notes = list(geom.notes)
    raw = contour
    for i, op in enumerate(surgery):
        if op.kind == "stiffening":
            continue
        if op.kind == "advancement":
            assert op.distance_mm is not None
            pharynx, e = advance_wall(pharynx, contour.run_points("airway"),
                                      op.distance_mm * 1e-3)
            notes.append(f"surgery.{i} ({op.label}): pharyngeal wall moved by "
                         f"{op.distance_mm:g} mm along ({e[0]:.4f}, {e[1]:.4f})")
            continue
        if op.kind == "uppp":
            assert op.length_mm is not None
            field = f"surgery.{i}.length_mm"
            before = polyline_length(velum_midline(contour))
            raw = resect_tip(contour, op.length_mm * 1e-3, field)
        else:
            assert op.thickness_mm is not None
            field = f"surgery.{i}.thickness_mm"
            raw = thin_airway_side(contour, op.thickness_mm * 1e-3, field)
        try:
            contour = smooth_and_resample(raw, spacing_m, 0.0, corner_angle_deg)
            check_no_crossing(pharynx, contour.points_m, field)
        except GeometryError as err:
            raise SurgeryError(f"{field}: the operated velum cannot be used: {err}") from None
        if op.kind == "uppp":
            after = polyline_length(velum_midline(contour))
            notes.append(f"surgery.{i} ({op.label}): midline {before * 1e3:.4g} → "
                         f"{after * 1e3:.4g} mm")
        else:
            notes.append(f"surgery.{i} ({op.label}): airway side thinned by "
                         f"{op.thickness_mm:g} mm")
    upstream = _upstream_point(contour, flow)
    air = _ordered_airway(contour, upstream)
    try:
        channel = curved_channel(air, pharynx, contour.points_m, source="operated palate channel")
    except GeometryError as err:
        raise SurgeryError(f"surgery: the operated airway is not a channel: {err}") from None
    return replace(geom, contour=contour, raw_contour=raw, pharynx_m=pharynx,
                   upstream_point_m=upstream, channel=channel, notes=notes)


def modulus_factors(surgery: Sequence[SurgeryConfig], centroids_m: FloatArray,
                    midline_m: FloatArray) -> FloatArray | None:
    """The product of the stiffening operations' factors per element (ne,), from the element
    centroids (2, ne) and the velum's midline (2, k) (m); None without stiffening."""
    out: FloatArray | None = None
    for op in surgery:
        if op.kind != "stiffening":
            continue
        assert op.factor is not None and op.band_start_mm is not None
        assert op.band_end_mm is not None
        k = band_modulus_factors(centroids_m, midline_m, op.band_start_mm * 1e-3,
                                 op.band_end_mm * 1e-3, op.factor)
        out = k if out is None else out * k
    return out


@dataclass
class PalateCase(Case):
    """The soft-palate case (see the module docstring)."""

    geometry: PalateGeometry
    wall: CurvedWall | ExactFEWall | HyperelasticWall
    #: The first-order wall on the same stations: the channel at rest (gap directions,
    #: closest points) for the report.
    first_order: CurvedWall | None = None

    @classmethod
    def reusable_keys(cls, config: Config) -> frozenset[str]:
        """For a linear solid: the fluid keys only the fluid model reads (:class:`Case`), the
        separation coefficient (the builder reads it only to check the upstream channel
        against the jet, which :meth:`reconfigured` checks again), and Young's modulus with a
        compliance operator (``coupling.operator`` not ``"direct"``; the surgery's stiffness
        factors multiply it, so the stiffness stays proportional to it). None for a
        large-deformation solid, whose wall starts each solve from its last."""
        keys = set(super().reusable_keys(config))
        if keys:
            keys.add("fluid.separation_coefficient")
            if config.coupling.operator != "direct":
                keys.add("material.youngs_modulus_Pa")
        return frozenset(keys)

    def _reconfigure_wall(self, wall: SolidWall, config: Config) -> None:
        """The builder's check of the upstream channel against the jet, for the new ``c``."""
        _check_inlet_height(config, float(np.min(self.wall.h_rest_m)))

    def thickness(self) -> tuple[FloatArray, FloatArray]:
        """The velum's contour vertices and its local thickness there (m)."""
        contour = self.geometry.contour.points_m
        return contour, local_thickness(contour)

    def report(self, solution: CoupledSolution, state: SolidState) -> dict[str, Any]:
        """Summary entries: the geometry, the small-deformation check and its warnings."""
        g = self.geometry
        w = self.wall
        rest = self.first_order.curved if self.first_order is not None else None
        i = int(np.argmin(w.h_rest_m))
        return {
            "palate": {
                "source": g.source,
                "gap_rest_m": float(w.constriction(np.zeros(w.state_size))[1]),
                "constriction_wall_point_m": (None if rest is None else
                                              [float(v) for v in rest.wall_points_m[:, i]]),
                "channel_length_m": float(w.x_m[-1]),
                "inlet_height_m": w.inlet_height_m,
                "width_m": w.width_m,
                "reference_pressure_Pa": w.reference_pressure_Pa,
                "pharynx_translation_m": [float(v) for v in g.translation_m],
                "contour_vertices": g.contour.n,
                "surgery": [op.label for op in self.config.surgery],
                "notes": g.notes,
            },
            **super().report(solution, state),
        }

    def files(self, solution: CoupledSolution, state: SolidState) -> ExtraFiles:
        """``contour.csv`` (rest and deformed boundary), ``channel.csv`` and ``velum.png``."""
        pts, dx, dy, labels = boundary_loop(self.solid)
        u = state.displacement
        w = self.wall
        if isinstance(w, CurvedWall):
            wall_pts, pharynx_pts = w.curved.wall_points_m, w.curved.opposite_points_m
        else:
            wall_pts, pharynx_pts = w.interface(solution.state_m)
        return ExtraFiles(
            tables={
                "contour.csv": {
                    "x_m": pts[0], "y_m": pts[1], "ux_m": u[dx], "uy_m": u[dy],
                    "x_deformed_m": pts[0] + u[dx], "y_deformed_m": pts[1] + u[dy],
                    "boundary": labels},
                "channel.csv": {
                    "s_m": solution.x_m, "x_wall_m": wall_pts[0], "y_wall_m": wall_pts[1],
                    "x_pharynx_m": pharynx_pts[0], "y_pharynx_m": pharynx_pts[1],
                    "h_rest_m": solution.h_rest_m,
                    "h_m": solution.gap_m, "d_m": solution.displacement_m,
                    "p_Pa": solution.fluid.pressure_Pa,
                    "p_rigid_Pa": solution.rigid.pressure_Pa}},
            figures={"velum.png": velum_figure(pts, [(solution.pressure_drop_Pa, u[dx], u[dy])],
                                               self.geometry.pharynx_m, solution)})

    def sweep_files(self, result: SweepResult) -> ExtraFiles | None:
        """``velum.png``: the velum at rest and at up to four converged Δp of the sweep."""
        done = [p for p in result.points if p.solution is not None and p.pressure_drop_Pa > 0]
        if not done:
            return None
        picks = sorted({int(round(k)) for k in np.linspace(0, len(done) - 1, min(4, len(done)))})
        pts, dx, dy, _ = boundary_loop(self.solid)
        shapes = []
        for k in picks:
            p = done[k]
            assert p.solution is not None
            u = self.solid_state(p.solution).displacement
            shapes.append((p.pressure_drop_Pa, u[dx], u[dy]))
        return ExtraFiles(figures={"velum.png": velum_figure(pts, shapes, self.geometry.pharynx_m,
                                                             None)})


def _check_inlet_height(config: Config, h_c: float) -> None:
    """``palate.inlet_height_m`` (when given) must exceed the jet, ``c·hc`` (Bernoulli) or the
    gap at rest ``h_c`` (m)."""
    pc = config.palate
    c = config.fluid.separation_coefficient if config.fluid.model == "bernoulli" else 1.0
    if pc.inlet_height_m is not None and pc.inlet_height_m <= c * h_c:
        raise ConfigError(
            f"palate.inlet_height_m = {pc.inlet_height_m:g} m must exceed "
            + (f"c·hc = {c:g} × {h_c:.6g} m" if c != 1.0 else f"the gap at rest hc = {h_c:.6g} m")
            + ": the upstream channel must be wider than the jet it feeds")


def build_palate(config: Config, pharynx_m: FloatArray | None = None) -> PalateCase:
    """Read and place the geometry, mesh it, assemble the solid and the curved wall.

    With ``[[surgery]]`` the operations act on the velum and on the pharyngeal wall as placed
    for the velum before surgery: ``pharynx_m`` (2, m, in m) when given (a comparison's
    pre-operative case's ``geometry.pharynx_m``), else that of the case built without the
    surgery; the wall is then not placed again (the gap at rest is what surgery made it).
    """
    if config.material.element == "p1":
        raise ConfigError("material.element: the palate case needs quadratic elements "
                          "('taylor-hood' or 'p2'), got 'p1'")
    pc = config.palate
    surgery = list(config.surgery)
    if surgery and pharynx_m is None:
        pharynx_m = build_palate(config.model_copy(update={"surgery": []})).geometry.pharynx_m
    t0 = time.perf_counter()
    geom = load_palate_geometry(config)
    if surgery:
        assert pharynx_m is not None
        geom = operate(geom, surgery, pharynx_m, 0.5 * config.mesh.size_min_m,
                       None if pc.source == "mask" else pc.corner_angle_deg, pc.flow)
    place = pc.place_pharynx and not surgery
    i = geom.channel.constriction_index
    refine = (float(geom.channel.wall_points_m[0, i]), float(geom.channel.wall_points_m[1, i]))
    m = config.mesh
    uniform = m.refine_distance_m <= 0 or m.size_min_m == m.size_max_m
    attached = geom.contour.run_points("attached")  # graded towards its two ends
    corners = [(float(attached[0, 0]), float(attached[1, 0])),
               (float(attached[0, -1]), float(attached[1, -1]))]
    check_mesh_budget(estimate_triangles(geom.contour.points_m, m.size_min_m, m.size_max_m,
                                         None if uniform else refine, m.refine_distance_m,
                                         corner_points_m=corners, corner_size_m=m.corner_size_m,
                                         corner_grading=m.corner_grading), m)
    mesh = mesh_contour(geom.contour, m.size_min_m, m.size_max_m, refine, m.refine_distance_m,
                        corners, m.corner_size_m, m.corner_grading)
    t1 = time.perf_counter()
    material = ElasticMaterial(config.material.youngs_modulus_Pa, config.material.poisson_ratio)
    factors = modulus_factors(surgery, np.asarray(mesh.p[:, mesh.t[:3]].mean(axis=1)),
                              velum_midline(geom.contour))
    linear = LinearElasticSolid(mesh, material, clamped=["attached"],
                                element=config.material.element, lazy=True,
                                modulus_factor=factors)
    solid: Solid = linear
    pharynx = geom.pharynx_m
    if place:  # exactly on the mesh's stations
        chain = BoundaryChain(linear, "airway", geom.upstream_point_m)
        pharynx, shift = place_opposite_wall(chain.points_m, pharynx, pc.gap_m)
        check_no_crossing(pharynx, geom.contour.points_m, "pharyngeal wall")
        geom = PalateGeometry(geom.contour, geom.raw_contour, pharynx,
                              geom.translation_m + shift, geom.upstream_point_m, geom.channel,
                              geom.width_m, geom.source, geom.notes)
    p_ref = (pc.reference_pressure_Pa if pc.reference_pressure_Pa is not None
             else config.fluid.tissue_pressure_Pa if config.fluid.tissue_pressure_Pa is not None
             else config.fluid.outlet_pressure_Pa)
    others = [b for b in (mesh.boundaries or {}) if b == "other"]
    operator: Literal["auto", "direct"] = (
        "direct" if config.coupling.operator == "direct" else "auto")
    # the first-order wall's checks of the channel (the gap runs through air, the centreline
    # does not fold) and its rest stations
    try:
        curved = CurvedWall(linear, "airway", pharynx, geom.upstream_point_m, pc.width_m,
                            pc.inlet_height_m, p_ref, others, geom.contour.points_m, operator)
    except ValueError as err:
        raise GeometryError(f"palate: {err}") from None
    wall: CurvedWall | ExactFEWall | HyperelasticWall = curved
    if config.wall.geometry == "exact":
        nonlinear = (make_hyperelastic_solid(config, mesh, ["attached"])
                     if config.material.model != "linear" else None)

        def exact_wall(pharynx: FloatArray) -> ExactFEWall | HyperelasticWall:
            if nonlinear is not None:
                return HyperelasticWall(nonlinear, "airway", geom.upstream_point_m,
                                        PolylineWall(pharynx), pc.width_m, pc.inlet_height_m,
                                        None, p_ref, others, config.material.load_steps)
            return ExactFEWall(linear, "airway", geom.upstream_point_m, PolylineWall(pharynx),
                               pc.width_m, pc.inlet_height_m, None, p_ref, others, operator)

        wall = exact_wall(pharynx)
        if place:  # the continuous surface, not its nodes, is gap_m away
            zero = np.zeros(wall.state_size)
            for _ in range(5):
                h_c = wall.constriction(zero)[1]
                if abs(h_c - pc.gap_m) <= 1e-12 * pc.gap_m:
                    break
                pts, q = wall.interface(zero)
                i = int(np.argmin(wall.h_rest_m))
                e = (q[:, i] - pts[:, i]) / np.hypot(*(q[:, i] - pts[:, i]))
                pharynx = pharynx + (pc.gap_m - h_c) * e[:, None]
                geom = PalateGeometry(geom.contour, geom.raw_contour, pharynx,
                                      geom.translation_m + (pc.gap_m - h_c) * e,
                                      geom.upstream_point_m, geom.channel, geom.width_m,
                                      geom.source, geom.notes)
                wall = exact_wall(pharynx)
        if nonlinear is not None:
            solid = nonlinear  # the first-order wall keeps the linear one, for its checks
    _check_inlet_height(config, float(np.min(wall.h_rest_m)))
    t2 = time.perf_counter()
    case = PalateCase(config, geom, mesh, solid, wall, make_fluid(config.fluid),
                      {"mesh": t1 - t0, "assemble": t2 - t1},
                      cache=make_cache(config.coupling) if wall.supports_compliance else None,
                      first_order=curved)
    case.prepare()
    return case
