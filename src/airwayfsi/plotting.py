"""Figures. Each function takes results and returns a matplotlib Figure; none solves anything.

Uses the non-interactive Agg backend (no display needed).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .coupling import CoupledSolution  # noqa: E402
from .fluid.base import FluidSolution  # noqa: E402
from .fluid.rnsp import RNSPResult  # noqa: E402
from .study import SweepResult  # noqa: E402

_MODEL_LABELS = {"bernoulli": "Bernoulli", "rnsp": "RNS/P"}


def save(fig: Figure, path: str | Path, dpi: int = 130) -> None:
    """Write a PNG and release the figure."""
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)


def wall_figure(sol: CoupledSolution, window_m: float | None = None) -> Figure:
    """Wall at rest and deformed near the constriction (gap vs x, in mm).

    The gap change is a few micrometres at the paper's parameters, so the deformed curve's
    displacement is magnified; the factor is in the legend.
    """
    x = sol.x_m * 1e3
    h0 = sol.h_rest_m * 1e3
    d = sol.displacement_m * 1e3
    hc = sol.constriction_height_rest_m * 1e3
    if window_m is None:
        window_m = 8 * sol.constriction_height_rest_m
    sel = np.abs(sol.x_m - sol.fluid.constriction_x_m) <= window_m
    dmax = float(np.max(np.abs(d[sel]))) if np.any(sel) else 0.0
    mag = 1.0 if dmax == 0 else float(10 ** np.floor(np.log10(0.1 * hc / dmax)))
    mag = max(mag, 1.0)
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(x[sel], h0[sel], "b-", label="at rest")
    label = "deformed" + (f" (displacement × {mag:g})" if mag > 1 else "")
    ax.plot(x[sel], h0[sel] - mag * d[sel], "m-", label=label)
    if sol.fluid.separation_x_m is not None:
        ax.axvline(sol.fluid.separation_x_m * 1e3, color="0.6", ls=":", label="separation")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("gap h (mm)")
    ax.set_title(f"Δp = {sol.pressure_drop_Pa:g} Pa: h_c {hc:.4f} → "
                 f"{sol.constriction_height_m * 1e3:.6f} mm")
    ax.legend()
    ax.grid(alpha=0.3)
    return fig


def pressure_figure(sol: CoupledSolution) -> Figure:
    """Wall pressure p(x) for the rigid and the deformed channel."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(sol.x_m * 1e3, sol.rigid.pressure_Pa, "k--", label="rigid")
    ax.plot(sol.x_m * 1e3, sol.fluid.pressure_Pa, "m-", label="deformable")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("p (Pa)")
    ax.set_title(f"Wall pressure, Δp = {sol.pressure_drop_Pa:g} Pa ({sol.fluid.model})")
    ax.legend()
    ax.grid(alpha=0.3)
    return fig


def fluid_figure(sol: FluidSolution, h_m: np.ndarray) -> Figure:
    """Pressure and gap along a rigid channel."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 5.0), sharex=True)
    a1.plot(sol.x_m * 1e3, h_m * 1e3, "k-")
    a1.set_ylabel("h (mm)")
    a2.plot(sol.x_m * 1e3, sol.pressure_Pa, "b-")
    a2.set_ylabel("p (Pa)")
    a2.set_xlabel("x (mm)")
    for a in (a1, a2):
        if sol.separation_x_m is not None:
            a.axvline(sol.separation_x_m * 1e3, color="0.6", ls=":")
        a.grid(alpha=0.3)
    a1.set_title(f"{sol.model}: Δp = {sol.pressure_drop_Pa:g} Pa, "
                 f"φ = {sol.flow_rate_m3_s * 1e3:.4g} L/s")
    return fig


def constriction_figure(result: SweepResult) -> Figure:
    """Normalised constriction height h_c / h_c,rest vs Δp (the paper's figure 8)."""
    dp = result.column("pressure_drop_Pa")
    ratio = result.column("constriction_height_ratio")
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    models = {pt.solution.fluid.model for pt in result.points if pt.solution is not None}
    name = models.pop() if len(models) == 1 else "bernoulli"
    ax.plot(dp, ratio, "b-o", ms=3, label=_MODEL_LABELS.get(name, name))
    ax.set_xlabel("Δp (Pa)")
    ax.set_ylabel("h_c / h_c,rest")
    ax.set_title("Normalised constriction height")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def flow_rate_figure(result: SweepResult, title: str = "Flow rate vs pressure drop") -> Figure:
    """Flow rate vs Δp, rigid (dashed) and deformable (solid) walls (the paper's figure 9)."""
    dp = result.column("pressure_drop_Pa")
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(dp, result.column("flow_rate_rigid_m3_s") * 1e3, "k--", label="rigid")
    ax.plot(dp, result.column("flow_rate_m3_s") * 1e3, "b-", label="deformable")
    ax.set_xlabel("Δp (Pa)")
    ax.set_ylabel("φ (L/s)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def wall_shear_figure(sol: FluidSolution, rigid: FluidSolution | None = None) -> Figure:
    """Wall shear τ(x) on both walls (Pa), with the RNS/P domain start and separation marked.

    ``rigid`` adds the rigid-wall shear (dashed) of a coupled run. The model gives zero shear
    where it is inviscid (upstream of the RNS/P domain, downstream of jet separation).
    """
    if sol.wall_shear_lower_Pa is None or sol.wall_shear_upper_Pa is None:
        raise ValueError(f"the {sol.model} solution has no wall shear")
    x = sol.x_m * 1e3
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    if rigid is not None and rigid.wall_shear_lower_Pa is not None:
        ax.plot(x, rigid.wall_shear_lower_Pa, "k--", lw=1, label="rigid")
    ax.plot(x, sol.wall_shear_lower_Pa, "m-", label="lower wall")
    ax.plot(x, sol.wall_shear_upper_Pa, "c:", label="upper wall")
    start = sol.extras.get("rnsp_start_x_m")
    if start is not None:
        ax.axvline(start * 1e3, color="0.5", ls="-.", lw=1, label="RNS/P domain start")
    if sol.separation_x_m is not None:
        ax.axvline(sol.separation_x_m * 1e3, color="0.6", ls=":", label="separation")
    if sol.reattachment_x_m is not None:
        ax.axvline(sol.reattachment_x_m * 1e3, color="0.3", ls=":", label="reattachment")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("τ (Pa)")
    ax.set_title(f"Wall shear ({_MODEL_LABELS.get(sol.model, sol.model)}), "
                 f"Δp = {sol.pressure_drop_Pa:.4g} Pa")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def velocity_profiles_figure(march: RNSPResult, sol: FluidSolution | None = None,
                             stations_m: list[float] | None = None,
                             lower_wall_m: tuple[np.ndarray, np.ndarray] | None = None
                             ) -> Figure:
    """Streamwise velocity profiles u(y) of an RNS/P march at a few stations.

    Default stations: the RNS/P domain start, halfway to the throat, the throat, and the
    separation point (or the end of the march). y is measured from the lower wall, or is the
    physical height when ``lower_wall_m = (x, y_lower)`` is given (interpolated linearly).
    """
    x = march.x_m
    if stations_m is None:
        gap = march.y_upper_m - march.y_lower_m
        x_throat = float(x[int(np.argmin(gap))])
        last = sol.separation_x_m if sol is not None and sol.separation_x_m is not None \
            else float(x[-1])
        stations_m = [float(x[0]), 0.5 * (float(x[0]) + x_throat), x_throat, min(last, x[-1])]
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for xs in stations_m:
        y, u = march.profile_at(xs)
        y = y - np.interp(xs, march.x_m, march.y_lower_m)
        if lower_wall_m is not None:
            y = y + np.interp(xs, lower_wall_m[0], lower_wall_m[1])
        ax.plot(u, y * 1e3, label=f"x = {xs * 1e3:.3g} mm")
    ax.axvline(0.0, color="k", lw=0.5)
    ax.set_xlabel("u (m/s)")
    ax.set_ylabel("y (mm)" if lower_wall_m is not None else "distance from the lower wall (mm)")
    ax.set_title(f"RNS/P velocity profiles, Q = {march.flow_rate_m3_s * 1e3:.4g} L/s, "
                 f"Re = {march.reynolds_number:.4g}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def constriction_comparison_figure(bernoulli: SweepResult, rnsp: SweepResult) -> Figure:
    """The paper's figure 8: h_c / h_c,rest vs Δp, Bernoulli (blue) and RNS/P (magenta)."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for result, style, label in ((bernoulli, "b-o", "Bernoulli"), (rnsp, "m-s", "RNS/P")):
        ax.plot(result.column("pressure_drop_Pa"), result.column("constriction_height_ratio"),
                style, ms=3, label=label)
    # the narrowings 1 − h_c/h_c,rest at the Δp both sweeps share, as a ratio
    dp_b, dp_r = bernoulli.column("pressure_drop_Pa"), rnsp.column("pressure_drop_Pa")
    common = np.intersect1d(dp_b, dp_r)
    n_b = 1 - bernoulli.column("constriction_height_ratio")[np.isin(dp_b, common)]
    n_r = 1 - rnsp.column("constriction_height_ratio")[np.isin(dp_r, common)]
    ok = np.isfinite(n_b) & np.isfinite(n_r) & (n_b > 0)
    if np.any(ok):
        ratio = n_r[ok] / n_b[ok]
        ax.text(0.03, 0.05, f"narrowing RNS/P / Bernoulli: {ratio.min():.4f}–{ratio.max():.4f}",
                transform=ax.transAxes, fontsize=8)
    ax.set_xlabel("Δp (Pa)")
    ax.set_ylabel("h_c / h_c,rest")
    ax.set_title("Normalised constriction height, Bernoulli and RNS/P")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig
