"""Figures of a Δp sweep: the paper's figures 8 (constriction height) and 9 (flow rate)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..coupling import SweepResult
from ._common import MODEL_LABELS, plt


def constriction_figure(result: SweepResult) -> Figure:
    """Normalised constriction height h_c / h_c,rest vs Δp (the paper's figure 8)."""
    dp = result.column("pressure_drop_Pa")
    ratio = result.column("constriction_height_ratio")
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    models = {pt.solution.fluid.model for pt in result.points if pt.solution is not None}
    name = models.pop() if len(models) == 1 else "bernoulli"
    ax.plot(dp, ratio, "b-o", ms=3, label=MODEL_LABELS.get(name, name))
    ax.set_xlabel("Δp (Pa)")
    ax.set_ylabel("h_c / h_c,rest")
    ax.set_title("Normalised constriction height")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def flow_rate_figure(result: SweepResult, title: str = "Flow rate vs pressure drop") -> Figure:
    """Flow rate vs Δp, rigid (dashed) and deformable (solid) walls (the paper's figure 9), with
    the flow-limitation onset, plateau and maximum marked when the range reaches them."""
    dp = result.column("pressure_drop_Pa")
    q = result.column("flow_rate_m3_s")
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(dp, result.column("flow_rate_rigid_m3_s") * 1e3, "k--", label="rigid")
    ax.plot(dp, q * 1e3, "b-", label="deformable")
    lim = result.flow_limitation()
    for key, style, name in (("onset_Pa", "C1:", "onset (slope < 0.5)"),
                             ("plateau_Pa", "C3:", "plateau (slope < 0.1)")):
        if lim[key] is not None:
            ax.axvline(lim[key], color=style[:2], ls=style[2:], lw=1, label=name)
    if lim["interior"]:
        ax.plot(lim["pressure_drop_at_max_flow_Pa"], lim["max_flow_rate_m3_s"] * 1e3, "rv",
                label="maximum flow")
    ax.set_xlabel("Δp (Pa)")
    ax.set_ylabel("φ (L/s)")
    ax.set_title(f"{title}\n{lim['verdict']}" if lim["verdict"] else title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def constriction_comparison_figure(bernoulli: SweepResult, rnsp: SweepResult) -> Figure:
    """The paper's figure 8: h_c / h_c,rest vs Δp, Bernoulli (blue) and RNS/P (magenta)."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for result, style, label in ((bernoulli, "b-o", "Bernoulli"), (rnsp, "m-s", "RNS/P")):
        ax.plot(result.column("pressure_drop_Pa"), result.column("constriction_height_ratio"),
                style, ms=3, label=label)
    # the narrowings 1 − h_c/h_c,rest at the Δp both sweeps share, as a ratio
    dp_b, dp_r = bernoulli.column("pressure_drop_Pa"), rnsp.column("pressure_drop_Pa")
    common = np.intersect1d(dp_b, dp_r)
    n_b = 1 - bernoulli.column("constriction_height_ratio")[np.isin(dp_b, common)]
    n_r = 1 - rnsp.column("constriction_height_ratio")[np.isin(dp_r, common)]
    ok = np.isfinite(n_b) & np.isfinite(n_r) & (n_b > 0)
    if np.any(ok):
        ratio = n_r[ok] / n_b[ok]
        ax.text(0.03, 0.05, f"narrowing RNS/P / Bernoulli: {ratio.min():.4f}–{ratio.max():.4f}",
                transform=ax.transAxes, fontsize=8)
    ax.set_xlabel("Δp (Pa)")
    ax.set_ylabel("h_c / h_c,rest")
    ax.set_title("Normalised constriction height, Bernoulli and RNS/P")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig
