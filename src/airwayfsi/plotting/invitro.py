"""Figures of the in-vitro case: the cylinder's mesh at rest and deformed (the paper's figures
6 and 7)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.tri import Triangulation

from .._types import FloatArray
from ._common import plt


def cylinder_figure(vertices_m: FloatArray, triangles: np.ndarray, radius_m: float,
                    channel_height_m: float, displacement_m: FloatArray | None = None,
                    magnification: float = 1.0, pressure_drop_Pa: float | None = None) -> Figure:
    """The cylinder's mesh between the pipe's walls, at rest (blue) or deformed (magenta).

    Parameters
    ----------
    vertices_m : (2, nv) array
        Mesh vertices at rest (m).
    triangles : (3, nt) int array
        Vertex indices of the triangles.
    radius_m, channel_height_m : float
        Cylinder radius R and the upper wall's height H0 (m).
    displacement_m : (2, nv) array, optional
        Vertex displacements (m); given, the mesh is drawn deformed, with the rest outline.
    magnification : float
        Factor applied to the displacement (in the title).
    pressure_drop_Pa : float, optional
        For the title.
    """
    p = vertices_m * 1e3
    deformed = displacement_m is not None
    title = "at rest"
    if displacement_m is not None:
        p = p + magnification * displacement_m * 1e3
        title = (f"deformed, Δp = {pressure_drop_Pa:g} Pa "
                 f"(displacement × {magnification:g})")
    fig, ax = plt.subplots(figsize=(5.2, 5.6))
    ax.triplot(Triangulation(p[0], p[1], triangles.T), lw=0.25, color="m" if deformed else "b")
    if deformed:  # the rest outline for comparison
        r = radius_m * 1e3
        th = np.linspace(0, 2 * np.pi, 400)
        ax.plot(r * np.cos(th), r + r * np.sin(th), "b-", lw=1.0, label="at rest")
        ax.legend(loc="lower right")
    ax.axhline(channel_height_m * 1e3, color="k", lw=1.5)
    ax.axhline(0, color="k", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"In-vitro cylinder {title}")
    return fig


def setup_variants_figure(labels: list[str], pressure_drops_Pa: list[FloatArray],
                          narrowings: list[FloatArray], table1_Pa: float) -> Figure:
    """Narrowing ``1 − h_c/hc`` (%, log scale) against Δp (Pa, log scale) of several models of
    the in-vitro tube; a model's curve ends where it has no open steady state (NaN)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, dp, n in zip(labels, pressure_drops_Pa, narrowings, strict=True):
        ok = np.isfinite(n) & (np.asarray(n) > 0)
        ax.loglog(np.asarray(dp)[ok], 100 * np.asarray(n)[ok], "o-", label=label)
    ax.axvline(table1_Pa, color="0.5", ls=":", lw=1)
    ax.text(table1_Pa, ax.get_ylim()[0], " Table 1", color="0.4", va="bottom", fontsize=8)
    ax.set_xlabel("Δp (Pa)")
    ax.set_ylabel("narrowing 1 − h_c/hc (%)")
    ax.set_title("The in-vitro tube as built: solid, shell, 3D")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.set_layout_engine("tight")  # laid out as it is drawn: one draw, not three
    return fig
