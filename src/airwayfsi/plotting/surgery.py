"""Figures of a virtual-surgery comparison: the operated velums at rest and deformed, and the
flow–pressure curves (arrays in, matplotlib Figures out)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from .._types import FloatArray
from ._common import plt


@dataclass(frozen=True)
class OperatedShape:
    """One run of a comparison, for the shapes figure.

    Attributes
    ----------
    label : str
        The operation's name (``"pre-op"`` before surgery).
    points_m : (2, k) array
        Boundary nodes in order around the velum at rest (m).
    displacement_m : (2, k) array or None
        Their displacement at the figure's Δp (m); None when that solve failed.
    pharynx_m : (2, m) array
        The posterior pharyngeal wall (m).
    """

    label: str
    points_m: FloatArray
    displacement_m: FloatArray | None
    pharynx_m: FloatArray


def surgery_shapes_figure(shapes: Sequence[OperatedShape], pressure_drop_Pa: float) -> Figure:
    """Each run's velum at rest (thin, dashed) and deformed at ``pressure_drop_Pa`` (Pa, solid,
    true scale), with its pharyngeal wall, one colour per run."""
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    colours = plt.get_cmap("tab10")(np.arange(max(len(shapes), 1)) % 10)
    walls: list[FloatArray] = []
    for shape, colour in zip(shapes, colours, strict=False):
        x, y = (np.append(shape.points_m[i], shape.points_m[i, 0]) * 1e3 for i in range(2))
        ax.plot(x, y, "--", color=colour, lw=0.8)
        if shape.displacement_m is not None:
            u = shape.displacement_m
            ax.plot(x + np.append(u[0], u[0, 0]) * 1e3, y + np.append(u[1], u[1, 0]) * 1e3,
                    "-", color=colour, lw=1.5, label=shape.label)
        if not any(w.shape == shape.pharynx_m.shape and np.allclose(w, shape.pharynx_m)
                   for w in walls):
            walls.append(shape.pharynx_m)
            ax.plot(shape.pharynx_m[0] * 1e3, shape.pharynx_m[1] * 1e3, "-", color=colour,
                    lw=2.5, alpha=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm, posterior)")
    ax.set_ylabel("y (mm, up)")
    ax.set_title(f"velum at rest (dashed) and at Δp = {pressure_drop_Pa:g} Pa (solid); "
                 "thick: pharyngeal wall", fontsize=9)
    ax.legend(fontsize=8, loc="best")
    fig.set_layout_engine("tight")  # laid out as it is drawn: one draw, not three
    return fig


def surgery_flow_figure(curves: Sequence[tuple[str, FloatArray, FloatArray]],
                        rigid: tuple[FloatArray, FloatArray] | None = None) -> Figure:
    """Flow rate (L/s) against Δp (Pa) per run: ``(label, Δp (n,), φ (n,) in m³/s)``, NaN
    where a point failed; ``rigid`` the pre-operative rigid airway's ``(Δp, φ)``, dashed."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    colours = plt.get_cmap("tab10")(np.arange(max(len(curves), 1)) % 10)
    for (label, dp, q), colour in zip(curves, colours, strict=False):
        ax.plot(dp, np.asarray(q) * 1e3, "o-", ms=3, color=colour, label=label)
    if rigid is not None:
        ax.plot(rigid[0], np.asarray(rigid[1]) * 1e3, "k--", lw=1, label="pre-op, rigid walls")
    ax.set_xlabel("pressure drop Δp (Pa)")
    ax.set_ylabel("flow rate φ (L/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.set_layout_engine("tight")  # laid out as it is drawn: one draw, not three
    return fig
