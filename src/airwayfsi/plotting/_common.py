"""What every figure module shares: the Agg backend (no display), the model labels, saving."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

MODEL_LABELS = {"bernoulli": "Bernoulli", "rnsp": "RNS/P", "navier-stokes": "Navier–Stokes"}


def save(fig: Figure, path: str | Path, dpi: int = 130) -> None:
    """Write a PNG and release the figure."""
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
