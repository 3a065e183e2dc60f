"""What every figure module shares: the Agg backend (no display), the model labels, saving."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

MODEL_LABELS = {"bernoulli": "Bernoulli", "rnsp": "RNS/P", "navier-stokes": "Navier–Stokes"}


def save(fig: Figure, path: str | Path, dpi: int = 130) -> None:
    """Write a PNG and release the figure: cropped to its content (``bbox_inches="tight"``,
    a second draw) unless a layout engine lays it out as it is drawn (the multi-panel
    figures: ``fig.set_layout_engine("tight")`` lays it out within the one draw that
    writes it, where ``tight_layout()`` and the crop would draw it three times)."""
    if fig.get_layout_engine() is None:
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
    else:
        fig.savefig(path, dpi=dpi)
    plt.close(fig)
