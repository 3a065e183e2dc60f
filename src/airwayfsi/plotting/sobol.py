"""Sobol sensitivity indices: first-order and total indices per parameter, one panel per output."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ._common import plt


def sobol_figure(indices: Mapping[str, Mapping[str, Any]],
                 title: str = "Sobol sensitivity indices") -> Figure:
    """Bars of ``S1`` and ``ST`` per parameter with their confidence half-widths as error bars,
    one panel per output. ``indices``: output → ``parameters``, ``S1``, ``S1_conf``, ``ST``,
    ``ST_conf`` (and optionally ``conf_level``), e.g. ``SobolIndices.to_dict()``."""
    if not indices:
        raise ValueError("no outputs to plot")
    n = len(indices)
    fig, axes = plt.subplots(1, n, figsize=(max(4.8, 1.2 + 3.6 * n), 3.9), squeeze=False)
    for ax, (output, ind) in zip(axes[0], indices.items(), strict=True):
        names = [str(p).rsplit(".", 1)[-1] for p in ind["parameters"]]
        x = np.arange(len(names))
        w = 0.38
        ax.bar(x - w / 2, ind["S1"], w, yerr=ind["S1_conf"], capsize=3, color="C0",
               label="first order S1")
        ax.bar(x + w / 2, ind["ST"], w, yerr=ind["ST_conf"], capsize=3, color="C1",
               label="total ST")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xticks(x, names, rotation=20, ha="right", fontsize=8)
        lo = float(np.min(np.asarray(ind["S1"]) - ind["S1_conf"]))
        hi = float(np.max(np.asarray(ind["ST"]) + ind["ST_conf"]))
        # indices live in [0, 1]: wider error bars (a small design) run off the panel
        ax.set_ylim(max(-0.5, min(-0.05, lo - 0.02)), min(1.5, max(1.05, hi + 0.02)))
        ax.set_title(output, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    axes[0, 0].set_ylabel("Sobol index")
    axes[0, 0].legend(fontsize=8)
    level = next(iter(indices.values())).get("conf_level")
    fig.suptitle(title + (f" (error bars: {100 * level:g} % confidence)" if level else ""),
                 fontsize=10)
    fig.set_layout_engine("tight")  # laid out as it is drawn: one draw, not three
    return fig
