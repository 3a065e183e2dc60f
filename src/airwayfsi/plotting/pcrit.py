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


def clinical_pcrit_figure(upstream_Pa: np.ndarray, flow_m3_s: np.ndarray, limited: np.ndarray,
                          pcrit_Pa: float, downstream_Pa: float,
                          starling: tuple[float, float] | None = None,
                          title: str = "Clinical critical closing pressure") -> Figure:
    """Flow rate (L/s) against the upstream pressure (Pa) with the downstream pressure held:
    the open branch (flow-limited points filled), Pcrit by continuation, and the Starling fit
    ``φ = (P_us − Pcrit_S)/R_us`` (``starling = (Pcrit_S, R_us)``) when there is one."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    p = np.asarray(upstream_Pa)
    q = np.asarray(flow_m3_s) * 1e3
    lim = np.asarray(limited, dtype=bool)
    ax.plot(p, q, "b-", lw=1)
    ax.plot(p[lim], q[lim], "bo", ms=4, label="flow-limited")
    ax.plot(p[~lim], q[~lim], "bo", ms=4, mfc="white", label="not flow-limited")
    ax.axvline(pcrit_Pa, color="C3", lw=1, label=f"Pcrit (continuation) = {pcrit_Pa:.4g} Pa")
    if starling is not None:
        pc, r = starling
        line = np.linspace(pc, float(np.max(p)), 50)
        ax.plot(line, (line - pc) / r * 1e3, "C1--", lw=1,
                label=f"Starling fit: Pcrit = {pc:.4g} Pa, R_us = {r:.3g} Pa·s/m³")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel(f"upstream pressure P_us (Pa, gauge); downstream held at {downstream_Pa:.4g} Pa")
    ax.set_ylabel("flow rate φ (L/s)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def closed_state_figure(x_m: np.ndarray, h_rest_m: np.ndarray, h_m: np.ndarray,
                        pressure_Pa: np.ndarray, contact_Pa: np.ndarray,
                        title: str = "Closed airway") -> Figure:
    """A closed steady state along the channel: the gap at rest and deformed (mm, top) and the
    fluid and contact pressures (Pa, bottom), against the streamwise position (mm)."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 5.0), sharex=True)
    x = np.asarray(x_m) * 1e3
    a1.plot(x, np.asarray(h_rest_m) * 1e3, "k--", lw=1, label="at rest")
    a1.plot(x, np.asarray(h_m) * 1e3, "b-", lw=1.2, label="closed state")
    a1.axhline(0.0, color="k", lw=0.8)
    a1.set_ylabel("gap h (mm)")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a1.set_title(title, fontsize=10)
    a2.plot(x, pressure_Pa, "C0-", lw=1, label="fluid pressure (gauge)")
    a2.plot(x, contact_Pa, "C3-", lw=1.2, label="contact pressure")
    a2.set_xlabel("x (mm), streamwise")
    a2.set_ylabel("pressure (Pa)")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    return fig


def pcrit_sensitivity_figure(labels: list[str], pcrit_Pa: np.ndarray, base_Pa: float,
                             title: str = "Sensitivity of the clinical Pcrit") -> Figure:
    """Horizontal bars: each variation's clinical Pcrit minus the configured case's (Pa);
    variations without a Pcrit are left empty and marked."""
    values = np.asarray(pcrit_Pa, dtype=float) - base_Pa
    fig, ax = plt.subplots(figsize=(6.4, 0.45 * len(labels) + 1.4))
    y = np.arange(len(labels))
    ok = np.isfinite(values)
    ax.barh(y[ok], values[ok], color=np.where(values[ok] > 0, "C3", "C0"))
    for i in np.flatnonzero(~ok):
        ax.text(0.0, y[i], "  not found", va="center", fontsize=8)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(y, labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel(f"Pcrit − {base_Pa:.4g} Pa (Pa); > 0: more collapsible")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, axis="x")
    fig.set_layout_engine("tight")  # laid out as it is drawn: one draw, not three
    return fig
