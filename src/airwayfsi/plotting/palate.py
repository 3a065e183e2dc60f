"""Figures of the soft-palate case: the velum at rest and deformed (the paper's figure 10)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from .._types import FloatArray
from ..coupling import CoupledSolution
from ._common import plt


def velum_figure(points_m: FloatArray, shapes: Sequence[tuple[float, FloatArray, FloatArray]],
                 pharynx_m: FloatArray, solution: CoupledSolution | None = None) -> Figure:
    """The velum contour at rest (blue) and deformed (magenta), with the pharyngeal wall.

    Parameters
    ----------
    points_m : (2, k) array
        Boundary nodes in order around the velum (m).
    shapes : list of (Δp, u_x, u_y)
        Displacements (m) of those nodes at each pressure drop (Pa).
    pharynx_m : (2, m) array
        The posterior pharyngeal wall (m).
    solution : CoupledSolution, optional
        For the title (constriction at rest and deformed).

    Displacements below 2 % of the velum's size are magnified (factor in the legend).
    """
    x = np.append(points_m[0], points_m[0, 0]) * 1e3
    y = np.append(points_m[1], points_m[1, 0]) * 1e3
    size = float(np.max(np.ptp(points_m, axis=1)))
    umax = max((float(np.max(np.hypot(ux, uy))) for _, ux, uy in shapes), default=0.0)
    mag = 1.0
    if 0 < umax < 0.02 * size:
        mag = float(10 ** np.floor(np.log10(0.05 * size / umax)))
    fig, ax = plt.subplots(figsize=(5.6, 6.0))
    ax.plot(pharynx_m[0] * 1e3, pharynx_m[1] * 1e3, "k-", lw=2, label="posterior pharyngeal wall")
    ax.fill(x, y, color="tab:blue", alpha=0.12, lw=0)
    ax.plot(x, y, "b-", lw=1.5, label="velum at rest")
    colours = plt.get_cmap("spring")(np.linspace(0.0, 0.6, max(len(shapes), 1)))
    for k, (dp, ux, uy) in enumerate(shapes):
        xd = x + mag * np.append(ux, ux[0]) * 1e3
        yd = y + mag * np.append(uy, uy[0]) * 1e3
        colour = "m" if len(shapes) == 1 else colours[k]
        label = f"deformed, Δp = {dp:.4g} Pa" + (f" (× {mag:g})" if mag > 1 else "")
        ax.plot(xd, yd, "-", color=colour, lw=1.5, label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm), posterior →")
    ax.set_ylabel("y (mm)")
    if solution is not None:
        ax.set_title(f"Velum under inspiratory flow, Δp = {solution.pressure_drop_Pa:g} Pa\n"
                     f"h_c {solution.constriction_height_rest_m * 1e3:.3f} → "
                     f"{solution.constriction_height_m * 1e3:.3f} mm", fontsize=10)
    else:
        ax.set_title("Velum at rest and deformed", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2)
    return fig
