"""Figures of one coupled steady state: the wall at rest and deformed, the wall pressure."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..coupling import CoupledSolution
from ._common import plt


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
    """Wall pressure p(x) for the rigid and the deformed channel; for a closed state (contact)
    the contact pressure too, with the contact zone shaded."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(sol.x_m * 1e3, sol.rigid.pressure_Pa, "k--", label="rigid")
    ax.plot(sol.x_m * 1e3, sol.fluid.pressure_Pa, "m-", label="deformable")
    if sol.contact is not None and sol.contact.closed:
        c = sol.contact
        ax.plot(c.x_m * 1e3, c.load, "r-", label="contact pressure")
        xs = c.x_m[c.active] * 1e3
        ax.axvspan(xs.min(), max(xs.max(), xs.min() + 1e-3), color="r", alpha=0.15,
                   label="contact")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("p (Pa)")
    ax.set_title(f"Wall pressure, Δp = {sol.pressure_drop_Pa:g} Pa ({sol.fluid.model})")
    ax.legend()
    ax.grid(alpha=0.3)
    return fig
