"""The paper's linear solid against a large-deformation solid: narrowing and its difference."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ._common import plt

_AXIS = {"pressure_drop_Pa": ("Δp (Pa)", 1.0), "youngs_modulus_Pa": ("E (kPa)", 1e-3)}


def solid_model_figure(panels: Sequence[dict[str, Any]]) -> Figure:
    """One column per comparison: narrowing ``1 − h_c/h_c,rest`` (%) of both solids (top) and
    their relative difference ``n_large/n_linear − 1`` (%) with the parting threshold and the
    parting value marked (bottom).

    Each panel: ``label``, ``parameter`` (``"pressure_drop_Pa"`` or ``"youngs_modulus_Pa"``,
    plotted on a log axis), ``model``, ``values``, ``narrowing_linear``, ``narrowing_large``,
    ``relative_difference`` (arrays of one length), ``threshold`` and ``parting`` (or None).
    """
    fig, axes = plt.subplots(2, len(panels), figsize=(4.3 * len(panels), 6.0), squeeze=False)
    for j, p in enumerate(panels):
        name, scale = _AXIS[p["parameter"]]
        x = np.asarray(p["values"], dtype=float) * scale
        top, bottom = axes[0, j], axes[1, j]
        top.plot(x, 100 * np.asarray(p["narrowing_linear"]), "b-o", ms=3, label="linear")
        top.plot(x, 100 * np.asarray(p["narrowing_large"]), "r--s", ms=3, label=p["model"])
        bottom.plot(x, 100 * np.asarray(p["relative_difference"]), "k-o", ms=3)
        for sign in (1, -1):
            bottom.axhline(sign * 100 * p["threshold"], color="C1", ls=":", lw=1)
        if p["parting"] is not None:
            at = p["parting"] * scale
            bottom.axvline(at, color="C3", lw=1,
                           label=f"part by {100 * p['threshold']:g} % at {at:.3g}")
            bottom.legend(fontsize=8)
        if p["parameter"] == "youngs_modulus_Pa":
            for ax in (top, bottom):
                ax.set_xscale("log")
        top.set_title(p["label"], fontsize=9)
        top.set_ylabel("narrowing 1 − h_c/h_c,rest (%)")
        bottom.set_ylabel(f"{p['model']} / linear − 1 (%)")
        bottom.set_xlabel(name)
        top.legend(fontsize=8)
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
    fig.set_layout_engine("tight")  # laid out as it is drawn: one draw, not three
    return fig
