"""Writing results: summary.json, profile.csv, curve.csv, solid.vtu and figures, atomically.

Everything for one result directory is written into a temporary sibling directory, which is
renamed into place only when complete; on any failure the temporary directory is removed, so a
result directory either holds a complete result or does not exist. Only an empty directory or
one airwayfsi wrote is replaced (:mod:`.safe`); ``inputs`` (the case file) and ``force`` are
passed on to :func:`~.safe.check_output_directory`.

A case adds its own files through :class:`ExtraFiles` (tables and figures by file name), so
the writers stay the same for every case.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .. import plotting
from .._version import __version__
from ..config import Config
from ..coupling import Branch, ClinicalPcrit, CoupledSolution, PassivePcrit, SweepResult
from ..fluid.base import FluidSolution
from ..fluid.rnsp import RNSPResult
from ..solid import Solid, SolidState, max_displacement
from .safe import atomic_directory

#: Paths of the inputs of a run (never replaced by its output).
Inputs = Sequence[str | Path]


@dataclass
class ExtraFiles:
    """Files a case adds to a result directory, by file name.

    Attributes
    ----------
    tables : dict
        ``name.csv`` → columns (equal-length arrays or lists), written by :func:`write_csv`.
    figures : dict
        ``name.png`` → a matplotlib Figure, written (and closed) by :func:`plotting.save`.
    """

    tables: dict[str, dict[str, Any]] = field(default_factory=dict)
    figures: dict[str, Figure] = field(default_factory=dict)


def write_files(directory: Path, files: ExtraFiles | None) -> None:
    """Write a case's extra tables and figures into ``directory``."""
    if files is None:
        return
    for name, columns in files.tables.items():
        write_csv(directory / name, columns)
    for name, fig in files.figures.items():
        plotting.save(fig, directory / name)


def _clean(value: Any) -> Any:
    """JSON-safe: NaN/inf → None, numpy scalars → Python."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write indented JSON (NaN as null)."""
    path.write_text(json.dumps(_clean(data), indent=2, ensure_ascii=False) + "\n", encoding="utf-8")


def write_csv(path: Path, columns: dict[str, Any]) -> None:
    """Write equal-length columns with a header row (full float precision)."""
    names = list(columns)
    data = [np.asarray(columns[n]) for n in names]
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in zip(*data, strict=True):
            w.writerow([repr(float(v)) if isinstance(v, float | np.floating) else
                        (int(v) if isinstance(v, np.integer | np.bool_) else v) for v in row])


def summary(solution: CoupledSolution, config: Config | None,
            extra: dict[str, Any] | None = None,
            max_displacement_m: float | None = None) -> dict[str, Any]:
    """The ``summary.json`` content of a coupled solution.

    ``max_displacement_m`` is the largest nodal displacement ``|u|`` of the solid (None without
    one); ``max_gap_change_m`` the largest ``|d|`` on the fluid grid and
    ``max_gap_reduction_m`` the largest ``d`` (narrowing positive).
    """
    f = solution.fluid
    data: dict[str, Any] = {
        "pressure_drop_Pa": solution.pressure_drop_Pa,
        "flow_rate_m3_s": f.flow_rate_m3_s,
        "flow_rate_rigid_m3_s": solution.rigid.flow_rate_m3_s,
        "constriction_height_m": solution.constriction_height_m,
        "constriction_height_rest_m": solution.constriction_height_rest_m,
        "constriction_height_ratio": solution.constriction_height_m
        / solution.constriction_height_rest_m,
        "constriction_x_m": f.constriction_x_m,
        "separation_x_m": f.separation_x_m,
        **shear_summary(f),
        "max_displacement_m": max_displacement_m,
        "max_gap_change_m": float(np.max(np.abs(solution.displacement_m))),
        "max_gap_reduction_m": float(np.max(solution.displacement_m)),
        "converged": solution.converged,
        "iterations": solution.iterations,
        "residuals": solution.residuals,
        "flow_rate_residuals": solution.flow_rate_residuals,
        "strategy": solution.strategy,
        "fluid_model": f.model,
        "fluid_grid_points": int(solution.x_m.size),
        "airwayfsi_version": __version__,
        "config": config.model_dump() if config is not None else None,
    }
    if solution.contact is not None:
        c = solution.contact
        data["contact"] = {
            "closed": c.closed,
            "contact_length_m": c.contact_length_m,
            "contact_stations": int(np.sum(c.active)),
            "contact_x_m": [float(c.x_m[c.active].min()), float(c.x_m[c.active].max())]
            if c.closed else None,
            "contact_pressure_max_Pa": float(np.max(c.load)),
        }
    if extra:
        data.update(extra)
    return data


def shear_summary(sol: FluidSolution) -> dict[str, Any]:
    """``reattachment_x_m``, ``wall_shear_max_Pa`` with where it is (``wall_shear_max_x_m``;
    the model's own peak, which for RNS/P excludes the singular shear at its domain start) and
    ``flare_active`` (any station) of a fluid solution; None where the model does not provide
    them (e.g. Bernoulli)."""
    return {
        "reattachment_x_m": sol.reattachment_x_m,
        "wall_shear_max_Pa": sol.extras.get("wall_shear_max_Pa"),
        "wall_shear_max_x_m": sol.extras.get("wall_shear_max_x_m"),
        "flare_active": None if sol.flare_active is None else bool(np.any(sol.flare_active)),
    }


def shear_columns(sol: FluidSolution) -> dict[str, Any]:
    """``tau_lower_Pa``, ``tau_upper_Pa`` columns of profile.csv when the model gives shear."""
    if sol.wall_shear_lower_Pa is None or sol.wall_shear_upper_Pa is None:
        return {}
    return {"tau_lower_Pa": sol.wall_shear_lower_Pa, "tau_upper_Pa": sol.wall_shear_upper_Pa}


def fluid_summary(sol: FluidSolution, extra: dict[str, Any]) -> dict[str, Any]:
    """The ``summary.json`` content of a fluid-only run."""
    return {
        "pressure_drop_Pa": sol.pressure_drop_Pa,
        "flow_rate_m3_s": sol.flow_rate_m3_s,
        "constriction_height_m": sol.constriction_height_m,
        "constriction_x_m": sol.constriction_x_m,
        "separation_x_m": sol.separation_x_m,
        **shear_summary(sol),
        "fluid_model": sol.model,
        **{k: v for k, v in sol.extras.items()},
        "airwayfsi_version": __version__,
        **extra,
    }


def _surface_field(nodes_m: np.ndarray, points_m: np.ndarray, values: np.ndarray,
                   name: str) -> np.ndarray:
    """``values`` given at ``points_m`` (2, n), mesh nodes, put on the mesh's ``nodes_m``
    (2, N); 0 elsewhere. Each point must be a node (to 1e-9 of the mesh's extent)."""
    out = np.zeros(nodes_m.shape[1])
    tol = 1e-9 * float(np.ptp(nodes_m[0]) + np.ptp(nodes_m[1]))
    for k in range(points_m.shape[1]):
        d = np.hypot(nodes_m[0] - points_m[0, k], nodes_m[1] - points_m[1, k])
        i = int(np.argmin(d))
        if d[i] > tol:
            raise ValueError(f"{name}: station {k} at ({points_m[0, k]:.6g}, "
                             f"{points_m[1, k]:.6g}) m is not a node of the mesh")
        out[i] = values[k]
    return out


def write_vtu(path: Path, solid: Solid, state: SolidState,
              surface_fields: dict[str, tuple[np.ndarray, np.ndarray]] | None = None) -> None:
    """Mesh with displacement (m) and solid pressure (Pa) at the vertices, for ParaView.

    Quadratic meshes are written as 6-node triangles at their curved geometry nodes, with the
    P2 displacement at every node; the P1 solid pressure at mid-edge nodes is the mean of the
    edge's end values. ``surface_fields`` adds fields given at surface nodes (name →
    ``(points (2, n) m, values (n,))``, e.g. the contact pressure at the fluid's stations), 0
    at every other node.
    """
    import meshio

    mesh = solid.mesh
    if mesh.dim() == 3:
        write_vtu_3d(path, solid, state)
        return
    u_vert, p_vert = solid.vertex_fields(state)
    quadratic = mesh.doflocs.shape[1] > mesh.nvertices
    if solid.element != "p1" and quadratic:
        b = solid.basis_u
        u = state.displacement
        nodal = b.nodal_dofs  # (2, nverts)
        facet = b.facet_dofs  # (2, nfacets)
        geo = mesh.doflocs  # vertices, then one mid-edge node per facet
        disp = np.hstack([u[nodal], u[facet]])
        pres = np.concatenate([p_vert, 0.5 * (p_vert[mesh.facets[0]] + p_vert[mesh.facets[1]])])
        cells = np.vstack([mesh.t, mesh.nvertices + mesh.t2f[[0, 1, 2]]]).T
        nodes = geo
        m = meshio.Mesh(np.vstack([geo, np.zeros(geo.shape[1])]).T, [("triangle6", cells)],
                        point_data={"displacement_m": np.vstack([disp, np.zeros(disp.shape[1])]).T,
                                    "solid_pressure_Pa": pres})
    else:
        verts = mesh.p[:, : mesh.nvertices]
        m = meshio.Mesh(np.vstack([verts, np.zeros(mesh.nvertices)]).T, [("triangle", mesh.t.T)],
                        point_data={"displacement_m":
                                    np.vstack([u_vert, np.zeros(u_vert.shape[1])]).T,
                                    "solid_pressure_Pa": p_vert})
        nodes = verts
    for name, (points, values) in (surface_fields or {}).items():
        m.point_data[name] = _surface_field(np.asarray(nodes), np.asarray(points),
                                            np.asarray(values), name)
    m.write(path, file_format="vtu")


#: The vertex pairs of a VTK (meshio ``tetra10``) cell's edge nodes 4–9.
_TETRA10_EDGES = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))


def write_vtu_3d(path: Path, solid: Solid, state: SolidState) -> None:
    """A tetrahedral solid as ``tetra10`` cells at its (curved) geometry nodes, with the P2
    displacement (m) at every node and the P1 solid pressure (Pa) at the vertices (the mean of
    the ends at the edge nodes)."""
    import meshio

    mesh, b = solid.mesh, solid.basis_u
    u = np.asarray(state.displacement)
    _, p_vert = solid.vertex_fields(state)
    nv = mesh.nvertices
    edges = mesh.edges  # (2, nedges), sorted pairs
    keys = edges[0].astype(np.int64) * nv + edges[1]
    order = np.argsort(keys)
    cols = [mesh.t[i] for i in range(4)]
    for a, c in _TETRA10_EDGES:
        lo, hi = np.minimum(mesh.t[a], mesh.t[c]), np.maximum(mesh.t[a], mesh.t[c])
        cols.append(nv + order[np.searchsorted(keys[order], lo.astype(np.int64) * nv + hi)])
    dofs = np.hstack((b.nodal_dofs, b.edge_dofs))  # (3, nv + nedges)
    points = b.doflocs[:, dofs[0]].T
    pres = np.concatenate([p_vert, 0.5 * (p_vert[edges[0]] + p_vert[edges[1]])])
    m = meshio.Mesh(points, [("tetra10", np.vstack(cols).T)],
                    point_data={"displacement_m": u[dofs].T, "solid_pressure_Pa": pres})
    m.write(path, file_format="vtu")


def write_run(out: str | Path, solution: CoupledSolution, config: Config,
              solid: Solid | None, state: SolidState | None,
              extra: dict[str, Any] | None = None, files: ExtraFiles | None = None,
              inputs: Inputs = (), force: bool = False,
              station_points_m: np.ndarray | None = None) -> Path:
    """Write one coupled steady state: summary.json, profile.csv, config.json, solid.vtu, PNGs,
    and the case's extra ``files``. With contact and the stations' points on the wetted surface
    (``station_points_m``, (2, n) m), solid.vtu carries the contact pressure
    ``contact_pressure_Pa`` at the wetted nodes."""
    with atomic_directory(out, inputs, force) as tmp:
        umax = (max_displacement(solid, state.displacement)
                if solid is not None and state is not None else None)
        write_json(tmp / "summary.json", summary(solution, config, extra, umax))
        write_json(tmp / "config.json", config.model_dump())
        write_csv(tmp / "profile.csv", {
            "x_m": solution.x_m, "h_rest_m": solution.h_rest_m, "h_m": solution.gap_m,
            "p_Pa": solution.fluid.pressure_Pa, "p_rigid_Pa": solution.rigid.pressure_Pa,
            **shear_columns(solution.fluid),
            **({"contact_pressure_Pa": solution.contact.load}
               if solution.contact is not None else {})})
        if solid is not None and state is not None:
            fields = ({"contact_pressure_Pa": (station_points_m, solution.contact.load)}
                      if solution.contact is not None and station_points_m is not None
                      and station_points_m.shape[1] == solution.contact.load.size else None)
            write_vtu(tmp / "solid.vtu", solid, state, fields)
        plotting.save(plotting.wall_figure(solution), tmp / "wall.png")
        plotting.save(plotting.pressure_figure(solution), tmp / "pressure.png")
        if solution.fluid.wall_shear_lower_Pa is not None:
            plotting.save(plotting.wall_shear_figure(solution.fluid, solution.rigid),
                          tmp / "wall_shear.png")
        write_files(tmp, files)  # case-specific files (e.g. the palate's contour.csv)
    return Path(out)


def curve_columns(result: SweepResult) -> dict[str, Any]:
    """The columns of ``curve.csv``."""
    return {
        "pressure_drop_Pa": result.column("pressure_drop_Pa"),
        "flow_rate_rigid_m3_s": result.column("flow_rate_rigid_m3_s"),
        "flow_rate_m3_s": result.column("flow_rate_m3_s"),
        "constriction_height_m": result.column("constriction_height_m"),
        "constriction_height_ratio": result.column("constriction_height_ratio"),
        "normalised_slope": result.column("normalised_slope"),
        "iterations": np.array([p.iterations for p in result.points], dtype=np.int64),
        "converged": np.array([p.converged for p in result.points], dtype=np.int64),
        "outcome": [p.outcome for p in result.points],
    }


def write_sweep(out: str | Path, result: SweepResult, config: Config,
                extra: dict[str, Any] | None = None, files: ExtraFiles | None = None,
                branch: Branch | None = None, inputs: Inputs = (), force: bool = False) -> Path:
    """Write a sweep: curve.csv, summary.json (with failed points), config.json, fig-8/9 PNGs,
    the case's extra ``files``, and a continuation ``branch`` (``branch.csv`` and the
    ``continuation`` entry of the summary)."""
    with atomic_directory(out, inputs, force) as tmp:
        write_csv(tmp / "curve.csv", curve_columns(result))
        write_json(tmp / "config.json", config.model_dump())
        failed = [{"pressure_drop_Pa": p.pressure_drop_Pa, "outcome": p.outcome,
                   "message": p.message} for p in result.points if not p.converged]
        write_json(tmp / "summary.json", {
            "points": len(result.points),
            "converged_points": sum(p.converged for p in result.points),
            "failed_points": failed,
            "flow_limitation": result.flow_limitation(),
            "fluid_model": config.fluid.model,
            "airwayfsi_version": __version__,
            "config": config.model_dump(),
            **(extra or {}),
            **({"continuation": branch.summary()} if branch is not None else {}),
        })
        plotting.save(plotting.constriction_figure(result), tmp / "constriction_height.png")
        plotting.save(plotting.flow_rate_figure(result), tmp / "flow_rate.png")
        write_files(tmp, files)
        if branch is not None:
            write_csv(tmp / "branch.csv", branch.columns())
    return Path(out)


def write_fluid(out: str | Path, sol: FluidSolution, h_m: np.ndarray,
                extra: dict[str, Any], march: RNSPResult | None = None,
                walls_m: tuple[np.ndarray, np.ndarray] | None = None, inputs: Inputs = (),
                force: bool = False) -> Path:
    """Write a fluid-only run: summary.json, profile.csv and figures.

    profile.csv has ``x_m,h_m,p_Pa``, then ``tau_lower_Pa,tau_upper_Pa`` when the model gives
    the wall shear, then ``y_lower_m,y_upper_m`` when the profile gave both walls
    (``walls_m``). Figures: p(x) (``pressure.png``); with shear, τ(x) (``wall_shear.png``);
    with an RNS/P march, velocity profiles at a few stations (``velocity.png``).
    """
    columns: dict[str, Any] = {"x_m": sol.x_m, "h_m": h_m, "p_Pa": sol.pressure_Pa,
                               **shear_columns(sol)}
    if walls_m is not None:
        columns.update({"y_lower_m": walls_m[0], "y_upper_m": walls_m[1]})
    with atomic_directory(out, inputs, force) as tmp:
        write_json(tmp / "summary.json", fluid_summary(sol, extra))
        write_csv(tmp / "profile.csv", columns)
        plotting.save(plotting.fluid_figure(sol, h_m), tmp / "pressure.png")
        if sol.wall_shear_lower_Pa is not None:
            plotting.save(plotting.wall_shear_figure(sol), tmp / "wall_shear.png")
        if march is not None:
            lower = None if walls_m is None else (sol.x_m, walls_m[0])
            plotting.save(plotting.velocity_profiles_figure(march, sol, lower_wall_m=lower),
                          tmp / "velocity.png")
    return Path(out)


def write_directory(out: str | Path, tables: dict[str, dict[str, Any]],
                    documents: dict[str, dict[str, Any]], inputs: Inputs = (),
                    force: bool = False, datasets: dict[str, Any] | None = None,
                    figures: dict[str, Figure] | None = None,
                    texts: dict[str, str] | None = None) -> Path:
    """Write a result directory of CSV ``tables``, JSON ``documents``, netCDF ``datasets``
    (:class:`xarray.Dataset`, written by the scipy engine: netCDF 3), PNG ``figures`` and UTF-8
    ``texts`` (e.g. an HTML report) by file name, atomically (e.g. a parameter study's
    ``study.csv``, ``study.nc``, ``summary.json``, ``config.json``, and with Sobol indices
    ``sensitivity.png``)."""
    with atomic_directory(out, inputs, force) as tmp:
        for name, text in (texts or {}).items():
            (tmp / name).write_text(text, encoding="utf-8")
        for name, fig in (figures or {}).items():
            plotting.save(fig, tmp / name)
        for name, columns in tables.items():
            write_csv(tmp / name, columns)
        for name, data in documents.items():
            write_json(tmp / name, data)
        for name, ds in (datasets or {}).items():
            ds.to_netcdf(tmp / name, engine="scipy")
    return Path(out)


@dataclass(frozen=True)
class PassiveCurve:
    """A passive Pcrit and the gap-pressure curve behind it (for :func:`write_pcrit`)."""

    pcrit: PassivePcrit
    pressures_Pa: np.ndarray
    gaps_m: np.ndarray
    closed: np.ndarray


def clinical_pcrit_summary(result: ClinicalPcrit) -> dict[str, Any]:
    """The ``clinical`` entry of a Pcrit summary."""
    b = result.boundary
    fit = result.starling
    return {
        "pcrit_Pa": result.pressure_Pa,
        "definition": "upstream (nasal) pressure at which the flow ceases, the downstream "
                      "pressure held: the end of the open branch as the upstream pressure "
                      "falls (continuation, bisection, the gap extrapolated to zero)",
        "downstream_pressure_Pa": result.downstream_pressure_Pa,
        "closure_x_m": b.closure_x_m,
        "gap_before_closure_m": b.gap_before_m,
        "closes_continuously": b.continuous,
        "warning": None if b.continuous or b.beyond == "closed" else (
            f"the open branch ends without closing (smallest gap {b.gap_before_m:.3g} m; "
            f"{b.beyond} beyond): this is where the coupled solves stop converging, not a "
            "closure (coupling.max_iterations, coupling.strategy)"),
        "beyond": b.beyond,
        "bracket_Pa": list(b.bracket_Pa),
        "starling_fit": None if fit is None else {
            "pcrit_Pa": fit.pcrit_Pa, "upstream_resistance_Pa_s_m3": fit.resistance_Pa_s_m3,
            "r_squared": fit.r_squared, "points": int(fit.upstream_pressures_Pa.size)},
        "starling_note": result.starling_note,
        "reopening": None if result.reopening is None else {
            "pressure_Pa": result.reopening.pressure_Pa,
            "definition": "the end of the closed branch (in contact, no flow) as the upstream "
                          "pressure rises again",
            "releases_continuously": result.reopening.continuous,
            "beyond": result.reopening.beyond,
            "bracket_Pa": list(result.reopening.bracket_Pa),
            "hysteresis_Pa": result.hysteresis_Pa,
            "hysteresis_meaning": "reopening minus closing pressure: > 0 both open and closed "
                                  "states exist between them, < 0 neither does"},
        "reopening_note": result.reopening_note,
        "evaluations": result.evaluations,
    }


def write_pcrit(out: str | Path, config: Config, passive: PassiveCurve | None = None,
                clinical: ClinicalPcrit | None = None, failures: dict[str, str] | None = None,
                extra: dict[str, Any] | None = None, inputs: Inputs = (),
                force: bool = False,
                sensitivity: tuple[Any, list[Any]] | None = None) -> Path:
    """Write critical closing pressures: summary.json and config.json; for the passive one
    passive_curve.csv (the smallest gap against the uniform intraluminal pressure) and
    passive_pcrit.png; for the clinical one flow_curve.csv (the open branch: flow, gap and
    normalised downstream slope against the upstream pressure) and clinical_pcrit.png;
    with ``sensitivity`` (the base and the variations of
    :func:`airwayfsi.studies.pcrit_sensitivity.pcrit_sensitivity`) pcrit_sensitivity.csv and
    pcrit_sensitivity.png. ``failures`` records a kind that was asked for and not found (its
    message)."""
    summary: dict[str, Any] = {}
    if passive is not None:
        pc = passive.pcrit
        summary.update({
            "passive_pcrit_Pa": pc.pressure_Pa,
            "closure_x_m": pc.closure_x_m,
            "gap_unloaded_m": pc.gap_unloaded_m,
            "gap_before_closure_m": pc.gap_before_m,
            "evaluations": pc.evaluations,
            "definition": "uniform intraluminal pressure (no flow, gauge) at which the lumen "
                          "closes; the tissue's other faces at their reference pressure"})
    if clinical is not None:
        summary["clinical"] = clinical_pcrit_summary(clinical)
    if failures:
        summary["not_found"] = dict(failures)
    if sensitivity is not None:
        base, rows = sensitivity
        summary["pcrit_sensitivity"] = {
            "base_pcrit_Pa": base.pcrit_Pa,
            "variations": [{"parameter": r.parameter, "label": r.label,
                            "overrides": r.overrides, "pcrit_Pa": r.pcrit_Pa,
                            "starling_pcrit_Pa": r.starling_pcrit_Pa, "note": r.note}
                           for r in rows]}
    with atomic_directory(out, inputs, force) as tmp:
        write_json(tmp / "summary.json", {**summary, "airwayfsi_version": __version__,
                                          "config": config.model_dump(), **(extra or {})})
        write_json(tmp / "config.json", config.model_dump())
        if passive is not None:
            write_csv(tmp / "passive_curve.csv", {
                "intraluminal_pressure_Pa": passive.pressures_Pa,
                "smallest_gap_m": passive.gaps_m,
                "closed": passive.closed.astype(np.int64)})
            plotting.save(plotting.passive_pcrit_figure(passive.pressures_Pa, passive.gaps_m,
                                                        passive.pcrit.pressure_Pa),
                          tmp / "passive_pcrit.png")
        if clinical is not None:
            pts = clinical.branch
            p = np.array([q.upstream_pressure_Pa for q in pts])
            phi = np.array([q.flow_rate_m3_s for q in pts])
            slope = np.array([q.downstream_slope for q in pts])
            limited = np.isfinite(slope) & (slope < config.pcrit.limited_slope)
            write_csv(tmp / "flow_curve.csv", {
                "upstream_pressure_Pa": p, "flow_rate_m3_s": phi,
                "constriction_height_m": np.array([q.constriction_height_m for q in pts]),
                "downstream_slope": slope, "flow_limited": limited.astype(np.int64)})
            fit = clinical.starling
            plotting.save(plotting.clinical_pcrit_figure(
                p, phi, limited, clinical.pressure_Pa, clinical.downstream_pressure_Pa,
                None if fit is None else (fit.pcrit_Pa, fit.resistance_Pa_s_m3)),
                tmp / "clinical_pcrit.png")
        if sensitivity is not None:
            base, rows = sensitivity
            nan = float("nan")
            moved = np.array([nan if r.pcrit_Pa is None else r.pcrit_Pa for r in rows])
            write_csv(tmp / "pcrit_sensitivity.csv", {
                "parameter": [r.parameter for r in rows], "variation": [r.label for r in rows],
                "pcrit_Pa": moved, "change_Pa": moved - base.pcrit_Pa,
                "starling_pcrit_Pa": np.array([nan if r.starling_pcrit_Pa is None
                                               else r.starling_pcrit_Pa for r in rows])})
            plotting.save(plotting.pcrit_sensitivity_figure([r.label for r in rows], moved,
                                                            base.pcrit_Pa),
                          tmp / "pcrit_sensitivity.png")
    return Path(out)


def write_inverse(out: str | Path, summary_data: dict[str, Any], observed_m: np.ndarray,
                  distances_m: np.ndarray, fitted_m: np.ndarray, rest_m: np.ndarray,
                  youngs_modulus_Pa: float, config: Config, inputs: Inputs = (),
                  force: bool = False) -> Path:
    """Write a modulus estimate: summary.json, config.json, residuals.csv (each observed point
    and its signed distance to the fitted surface), fitted_surface.csv and modulus_fit.png."""
    with atomic_directory(out, inputs, force) as tmp:
        write_json(tmp / "summary.json", {**summary_data, "airwayfsi_version": __version__,
                                          "config": config.model_dump()})
        write_json(tmp / "config.json", config.model_dump())
        write_csv(tmp / "residuals.csv", {"x_m": observed_m[0], "y_m": observed_m[1],
                                          "signed_distance_m": distances_m})
        write_csv(tmp / "fitted_surface.csv", {"x_m": fitted_m[0], "y_m": fitted_m[1],
                                               "x_rest_m": rest_m[0], "y_rest_m": rest_m[1]})
        plotting.save(plotting.modulus_fit_figure(observed_m, fitted_m, rest_m,
                                                  youngs_modulus_Pa), tmp / "modulus_fit.png")
    return Path(out)


def source_commit() -> str | None:
    """The git commit of the airwayfsi source in use (an editable install from a clone), or
    None (an installed wheel, or git not available)."""
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        r = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                           text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    commit = r.stdout.strip()
    if r.returncode != 0 or len(commit) != 40:
        return None
    dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--", "."],
                           capture_output=True, text=True, timeout=5, check=False)
    return commit + ("-dirty" if dirty.returncode == 0 and dirty.stdout.strip() else "")
