"""Writing results: summary.json, profile.csv, curve.csv, solid.vtu and figures, atomically.

Everything for one result directory is written into a temporary sibling directory, which is
renamed into place only when complete; on any failure the temporary directory is removed, so a
result directory either holds a complete result or does not exist.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._version import __version__
from .config import Config
from .coupling import CoupledSolution
from .errors import ProfileError
from .fluid.base import FluidSolution
from .fluid.rnsp import RNSPResult
from .solid import LinearElasticSolid, SolidState
from .study import SweepResult


@contextmanager
def atomic_directory(out: str | Path) -> Iterator[Path]:
    """Yield a temporary directory that replaces ``out`` when the block succeeds."""
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        yield tmp
        if target.exists():
            old = target.with_name(f".{target.name}.old-{os.getpid()}")
            target.rename(old)
            tmp.rename(target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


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
            extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The ``summary.json`` content of a coupled solution."""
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
        "max_displacement_m": float(np.max(np.abs(solution.displacement_m))),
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
    if extra:
        data.update(extra)
    return data


def shear_summary(sol: FluidSolution) -> dict[str, Any]:
    """``reattachment_x_m``, ``wall_shear_max_Pa`` and ``flare_active`` (any station) of a
    fluid solution; None where the model does not provide them (e.g. Bernoulli)."""
    tau_max = sol.extras.get("wall_shear_max_Pa")
    if tau_max is None and sol.wall_shear_lower_Pa is not None:
        walls = [t for t in (sol.wall_shear_lower_Pa, sol.wall_shear_upper_Pa) if t is not None]
        tau_max = float(np.nanmax(np.maximum.reduce(walls)))
    return {
        "reattachment_x_m": sol.reattachment_x_m,
        "wall_shear_max_Pa": tau_max,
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


def write_vtu(path: Path, solid: LinearElasticSolid, state: SolidState) -> None:
    """Mesh with displacement (m) and solid pressure (Pa) at the vertices, for ParaView.

    Quadratic meshes are written as 6-node triangles at their curved geometry nodes, with the
    P2 displacement at every node; the P1 solid pressure at mid-edge nodes is the mean of the
    edge's end values.
    """
    import meshio

    mesh = solid.mesh
    u_vert, p_vert = solid.vertex_fields(state)
    quadratic = hasattr(mesh, "doflocs") and mesh.doflocs.shape[1] > mesh.nvertices
    if solid.element != "p1" and quadratic:
        b = solid.basis_u
        u = state.displacement
        nodal = b.nodal_dofs  # (2, nverts)
        facet = b.facet_dofs  # (2, nfacets)
        geo = mesh.doflocs  # vertices, then one mid-edge node per facet
        disp = np.hstack([u[nodal], u[facet]])
        pres = np.concatenate([p_vert, 0.5 * (p_vert[mesh.facets[0]] + p_vert[mesh.facets[1]])])
        cells = np.vstack([mesh.t, mesh.nvertices + mesh.t2f[[0, 1, 2]]]).T
        m = meshio.Mesh(np.vstack([geo, np.zeros(geo.shape[1])]).T, [("triangle6", cells)],
                        point_data={"displacement_m": np.vstack([disp, np.zeros(disp.shape[1])]).T,
                                    "solid_pressure_Pa": pres})
    else:
        verts = mesh.p[:, : mesh.nvertices]
        m = meshio.Mesh(np.vstack([verts, np.zeros(mesh.nvertices)]).T, [("triangle", mesh.t.T)],
                        point_data={"displacement_m":
                                    np.vstack([u_vert, np.zeros(u_vert.shape[1])]).T,
                                    "solid_pressure_Pa": p_vert})
    m.write(path, file_format="vtu")


def write_run(out: str | Path, solution: CoupledSolution, config: Config,
              solid: LinearElasticSolid | None, state: SolidState | None,
              extra: dict[str, Any] | None = None,
              extra_files: Callable[[Path], None] | None = None) -> Path:
    """Write one coupled steady state: summary.json, profile.csv, config.json, solid.vtu, PNGs."""
    from . import plotting

    with atomic_directory(out) as tmp:
        write_json(tmp / "summary.json", summary(solution, config, extra))
        write_json(tmp / "config.json", config.model_dump())
        write_csv(tmp / "profile.csv", {
            "x_m": solution.x_m, "h_rest_m": solution.h_rest_m, "h_m": solution.gap_m,
            "p_Pa": solution.fluid.pressure_Pa, "p_rigid_Pa": solution.rigid.pressure_Pa,
            **shear_columns(solution.fluid)})
        if solid is not None and state is not None:
            write_vtu(tmp / "solid.vtu", solid, state)
        plotting.save(plotting.wall_figure(solution), tmp / "wall.png")
        plotting.save(plotting.pressure_figure(solution), tmp / "pressure.png")
        if solution.fluid.wall_shear_lower_Pa is not None:
            plotting.save(plotting.wall_shear_figure(solution.fluid, solution.rigid),
                          tmp / "wall_shear.png")
        if extra_files is not None:  # case-specific files (e.g. the palate's contour.csv)
            extra_files(tmp)
    return Path(out)


def curve_columns(result: SweepResult) -> dict[str, Any]:
    """The columns of ``curve.csv``."""
    return {
        "pressure_drop_Pa": result.column("pressure_drop_Pa"),
        "flow_rate_rigid_m3_s": result.column("flow_rate_rigid_m3_s"),
        "flow_rate_m3_s": result.column("flow_rate_m3_s"),
        "constriction_height_m": result.column("constriction_height_m"),
        "constriction_height_ratio": result.column("constriction_height_ratio"),
        "iterations": np.array([p.iterations for p in result.points], dtype=np.int64),
        "converged": np.array([p.converged for p in result.points], dtype=np.int64),
        "outcome": [p.outcome for p in result.points],
    }


def write_sweep(out: str | Path, result: SweepResult, config: Config,
                extra: dict[str, Any] | None = None,
                extra_files: Callable[[Path], None] | None = None) -> Path:
    """Write a sweep: curve.csv, summary.json (with failed points), config.json, fig-8/9 PNGs."""
    from . import plotting

    with atomic_directory(out) as tmp:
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
        })
        plotting.save(plotting.constriction_figure(result), tmp / "constriction_height.png")
        plotting.save(plotting.flow_rate_figure(result), tmp / "flow_rate.png")
        if extra_files is not None:
            extra_files(tmp)
    return Path(out)


def write_fluid(out: str | Path, sol: FluidSolution, h_m: np.ndarray,
                extra: dict[str, Any], march: RNSPResult | None = None,
                walls_m: tuple[np.ndarray, np.ndarray] | None = None) -> Path:
    """Write a fluid-only run: summary.json, profile.csv and figures.

    profile.csv has ``x_m,h_m,p_Pa``, then ``tau_lower_Pa,tau_upper_Pa`` when the model gives
    the wall shear, then ``y_lower_m,y_upper_m`` when the profile gave both walls
    (``walls_m``). Figures: p(x) (``pressure.png``); with shear, τ(x) (``wall_shear.png``);
    with an RNS/P march, velocity profiles at a few stations (``velocity.png``).
    """
    from . import plotting

    columns: dict[str, Any] = {"x_m": sol.x_m, "h_m": h_m, "p_Pa": sol.pressure_Pa,
                               **shear_columns(sol)}
    if walls_m is not None:
        columns.update({"y_lower_m": walls_m[0], "y_upper_m": walls_m[1]})
    with atomic_directory(out) as tmp:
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


@dataclass(frozen=True)
class ChannelProfile:
    """A channel table: stations, gap and, for a two-wall table, both walls (m).

    Attributes
    ----------
    x_m, h_m : (n,) arrays
        Stations (strictly increasing) and gap (> 0).
    y_lower_m, y_upper_m : (n,) arrays or None
        The walls of an ``x_m,y_lower_m,y_upper_m`` table (``h = y_upper − y_lower``); None
        for an ``x_m,h_m`` table.
    """

    x_m: np.ndarray
    h_m: np.ndarray
    y_lower_m: np.ndarray | None = None
    y_upper_m: np.ndarray | None = None

    @property
    def walls_m(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(y_lower_m, y_upper_m)`` of a two-wall table, else None."""
        if self.y_lower_m is None or self.y_upper_m is None:
            return None
        return self.y_lower_m, self.y_upper_m


_GAP_HEADER = ["x_m", "h_m"]
_WALLS_HEADER = ["x_m", "y_lower_m", "y_upper_m"]


def read_channel_profile(path: str | Path) -> ChannelProfile:
    """Read a channel profile CSV: header ``x_m,h_m`` (the gap) or ``x_m,y_lower_m,y_upper_m``
    (both walls), all in m; the first row is the inlet.

    Rows must be numeric, x strictly increasing, the gap > 0, at least 3 rows. Blank lines and
    lines starting with ``#`` are ignored. Raises :class:`ProfileError` naming the line.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise ProfileError(f"cannot read profile {p}: {err.strerror}") from None
    rows = [(i + 1, line) for i, line in enumerate(text.splitlines())
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise ProfileError(f"{p}: empty profile; expected a header 'x_m,h_m' (or "
                           "'x_m,y_lower_m,y_upper_m') and data rows")
    header = [c.strip() for c in rows[0][1].split(",")]
    if header not in (_GAP_HEADER, _WALLS_HEADER):
        raise ProfileError(f"{p} line {rows[0][0]}: header must be 'x_m,h_m' or "
                           f"'x_m,y_lower_m,y_upper_m', got {rows[0][1].strip()!r}")
    walls = header == _WALLS_HEADER
    ncol = len(header)
    names = "x_m, y_lower_m and y_upper_m" if walls else "x_m and h_m"
    xs: list[float] = []
    hs: list[float] = []
    lower: list[float] = []
    upper: list[float] = []
    for lineno, line in rows[1:]:
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != ncol:
            raise ProfileError(f"{p} line {lineno}: expected {ncol} columns "
                               f"({','.join(header)}), got {len(cells)}")
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise ProfileError(f"{p} line {lineno}: {names} must be numbers, got "
                               f"{line.strip()!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise ProfileError(f"{p} line {lineno}: {names} must be finite")
        x = values[0]
        if walls:
            h = values[2] - values[1]
            if h <= 0:
                raise ProfileError(f"{p} line {lineno}: the gap y_upper_m - y_lower_m must be "
                                   f"> 0 (m), got {h!r}")
        else:
            h = values[1]
            if h <= 0:
                raise ProfileError(f"{p} line {lineno}: h_m must be > 0 (m), got {h!r}")
        if xs and x <= xs[-1]:
            raise ProfileError(f"{p} line {lineno}: x_m must be strictly increasing, got {x!r} "
                               f"after {xs[-1]!r}")
        xs.append(x)
        hs.append(h)
        lower.append(values[1])
        upper.append(values[-1])
    if len(xs) < 3:
        raise ProfileError(f"{p}: at least 3 data rows are needed, got {len(xs)}")
    x_arr, h_arr = np.asarray(xs), np.asarray(hs)
    if not walls:
        return ChannelProfile(x_arr, h_arr)
    return ChannelProfile(x_arr, h_arr, np.asarray(lower), np.asarray(upper))

