"""The sensitivity panel of the reproduction: one parameter varied at a time."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ._common import plt


def sensitivity_figure(rows: list[dict[str, Any]]) -> Figure:
    """One parameter varied at a time: narrowing ``1 − h_c/h_c,rest`` (top) and flow rates
    (bottom) against E, hc and c. ``rows``: ``parameter``, ``value``,
    ``constriction_height_ratio``, ``flow_rate_m3_s``, ``flow_rate_rigid_m3_s``."""
    params = ["youngs_modulus_Pa", "gap_m", "separation_coefficient"]
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5))
    for j, prm in enumerate(params):
        sel = [r for r in rows if r["parameter"] == prm]
        v = np.array([r["value"] for r in sel]) * (1e3 if prm == "gap_m" else 1.0)
        axes[0, j].plot(v, [1 - r["constriction_height_ratio"] for r in sel], "bo-")
        axes[0, j].set_ylabel("1 − h_c/h_c,rest")
        axes[1, j].plot(v, [r["flow_rate_m3_s"] * 1e3 for r in sel], "bo-", label="deformable")
        axes[1, j].plot(v, [r["flow_rate_rigid_m3_s"] * 1e3 for r in sel], "k--", label="rigid")
        axes[1, j].set_ylabel("φ (L/s)")
        axes[1, j].set_xlabel({"youngs_modulus_Pa": "E (Pa)", "gap_m": "hc (mm)",
                               "separation_coefficient": "c (-)"}[prm])
        if prm == "youngs_modulus_Pa":
            axes[0, j].set_xscale("log")
            axes[0, j].set_yscale("log")
            axes[1, j].set_xscale("log")
        axes[1, j].legend()
        for a in axes[:, j]:
            a.grid(alpha=0.3)
    fig.suptitle("In-vitro sensitivity at Δp = 600 Pa (one parameter varied at a time)")
    fig.set_layout_engine("tight")  # laid out as it is drawn: one draw, not three
    return fig
