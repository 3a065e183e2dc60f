"""The modulus estimate: the observed contour against the fitted deformed surface."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ._common import plt


def modulus_fit_figure(observed_m: np.ndarray, fitted_m: np.ndarray, rest_m: np.ndarray,
                       youngs_modulus_Pa: float) -> Figure:
    """Observed points (2, m), the fitted deformed surface and the surface at rest (2, n), in
    mm; the vertical scale exaggerates the displacement."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(rest_m[0] * 1e3, rest_m[1] * 1e3, "k--", lw=1, label="at rest")
    ax.plot(fitted_m[0] * 1e3, fitted_m[1] * 1e3, "b-",
            label=f"fitted, E = {youngs_modulus_Pa:.4g} Pa")
    ax.plot(observed_m[0] * 1e3, observed_m[1] * 1e3, "r.", ms=4, label="observed")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("Young's modulus from the observed contour", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig
