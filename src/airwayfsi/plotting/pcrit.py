"""The passive critical closing pressure: the smallest gap against the intraluminal pressure."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ._common import plt


def passive_pcrit_figure(pressures_Pa: np.ndarray, gaps_m: np.ndarray, pcrit_Pa: float,
                         title: str = "Passive critical closing pressure") -> Figure:
    """Smallest gap (mm) against the uniform intraluminal pressure (Pa, no flow), NaN where
    closed, with the passive Pcrit marked."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(pressures_Pa, np.asarray(gaps_m) * 1e3, "b-o", ms=3, label="open states")
    ax.axvline(pcrit_Pa, color="C3", lw=1, label=f"passive Pcrit = {pcrit_Pa:.4g} Pa")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("uniform intraluminal pressure p_l (Pa, gauge)")
    ax.set_ylabel("smallest gap (mm)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig
