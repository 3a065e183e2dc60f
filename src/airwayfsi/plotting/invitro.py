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
