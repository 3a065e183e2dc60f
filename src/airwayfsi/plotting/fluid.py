"""Figures of a fluid solution on one channel: pressure and gap, wall shear, velocity profiles."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..fluid.base import FluidSolution
from ..fluid.rnsp import RNSPResult
from ._common import MODEL_LABELS, plt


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
    ax.set_title(f"Wall shear ({MODEL_LABELS.get(sol.model, sol.model)}), "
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
