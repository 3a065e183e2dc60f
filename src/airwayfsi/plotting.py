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
from .study import SweepResult  # noqa: E402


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
    ax.plot(dp, ratio, "b-o", ms=3, label="Bernoulli")
    ax.set_xlabel("Δp (Pa)")
    ax.set_ylabel("h_c / h_c,rest")
    ax.set_title("Normalised constriction height")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def flow_rate_figure(result: SweepResult) -> Figure:
    """Flow rate vs Δp, rigid (dashed) and deformable (solid) walls (the paper's figure 9)."""
    dp = result.column("pressure_drop_Pa")
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(dp, result.column("flow_rate_rigid_m3_s") * 1e3, "k--", label="rigid")
    ax.plot(dp, result.column("flow_rate_m3_s") * 1e3, "b-", label="deformable")
    ax.set_xlabel("Δp (Pa)")
    ax.set_ylabel("φ (L/s)")
    ax.set_title("Flow rate vs pressure drop")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig
