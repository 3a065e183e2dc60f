"""Sweeps: retries in smaller steps, failed points recorded, the flow-limitation report."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from airwayfsi.coupling import CouplingSettings, WinklerWall, make_relaxation, sweep
from airwayfsi.fluid import Bernoulli

sys.path.insert(0, str(Path(__file__).parent))
from test_coupling_winkler import H_IN, C, W, rest_gap  # noqa: E402


def test_failed_point_is_retried_in_smaller_steps_then_recorded() -> None:
    x, hr = rest_gap()
    wall = WinklerWall(x, hr, 2e6, W, H_IN)  # soft: strongly coupled
    res = sweep(wall, Bernoulli(C), [100.0, 600.0, 1500.0], 0.0,
                CouplingSettings(max_iterations=15), lambda: make_relaxation("aitken", 0.5))
    first, second, third = res.points
    assert first.converged and first.iterations <= 15
    # 600 Pa fails from the predictor in 15 iterations and succeeds in smaller steps
    assert second.converged and second.iterations > 15
    # 1500 Pa fails even in 8 steps: recorded with its reason, the sweep did not stop
    assert third.outcome == "not-converged" and "did not converge" in third.message
    assert np.isnan(res.column("flow_rate_m3_s")[2])
    lim = res.flow_limitation()
    assert lim["pressure_drop_at_max_flow_Pa"] == 600.0 and lim["interior"] is False


def test_flow_limitation_report_on_a_stiff_wall() -> None:
    x, hr = rest_gap()
    wall = WinklerWall(x, hr, 5e6, W, H_IN)
    res = sweep(wall, Bernoulli(C), np.linspace(100, 1000, 4), 0.0)
    assert all(p.converged for p in res.points)
    lim = res.flow_limitation()
    assert lim["max_flow_rate_m3_s"] == res.points[-1].flow_rate_m3_s
    q = res.column("flow_rate_m3_s")
    assert np.all(q < res.column("flow_rate_rigid_m3_s"))


def test_flow_limitation_onset_and_plateau_converge_at_second_order() -> None:
    """φ_rigid = sqrt(Δp), φ = sqrt(Δp)·exp(−Δp/D): the normalised slope
    s = dφ/dφ_rigid = e^(−Δp/D)(1 − 2Δp/D) falls to 0.5 at Δp = 0.2616 D and to 0.1 at 0.4166 D
    (roots of s, found to 1e-12) and vanishes at the maximum, D/2. On sweeps of n points the
    reported onset and plateau converge at second order (midpoint differences)."""
    from scipy.optimize import brentq

    from airwayfsi.coupling.sweep import flow_limitation_of_curve

    big_d = 1000.0

    def s(x: float) -> float:
        return float(np.exp(-x / big_d) * (1 - 2 * x / big_d))

    exact = {k: brentq(lambda x, lv=lv: s(x) - lv, 1.0, 0.5 * big_d, xtol=1e-12)
             for k, lv in (("onset_Pa", 0.5), ("plateau_Pa", 0.1))}
    errors: dict[str, list[float]] = {k: [] for k in exact}
    sizes = [21, 41, 81]
    for n in sizes:
        dp = np.linspace(0.0, 800.0, n)
        q = np.sqrt(dp) * np.exp(-dp / big_d)
        lim = flow_limitation_of_curve(dp, q, np.sqrt(dp))
        assert lim["verdict"] == "flow-limited (hypopnea)" and lim["interior"] is True
        for k in exact:
            errors[k].append(abs(lim[k] - exact[k]))
    h = 800.0 / (np.array(sizes) - 1)
    for k, e in errors.items():
        order = np.polyfit(np.log(h), np.log(e), 1)[0]
        assert order > 1.8, (k, order, e)
        assert e[-1] < 1e-3 * exact[k]


def test_flow_limitation_verdicts() -> None:
    from airwayfsi.coupling.sweep import flow_limitation_of_curve

    dp = np.linspace(0.0, 400.0, 21)
    rigid = np.sqrt(dp)
    assert flow_limitation_of_curve(dp, 0.99 * rigid, rigid)["verdict"] == \
        "narrows, no flow limitation"
    # slope 1 − 3Δp/1600: below 0.5 from 267 Pa, below 0.1 only from 480 Pa (beyond the range)
    bent = np.sqrt(dp) * (1 - dp / 1600.0)
    lim = flow_limitation_of_curve(dp, bent, rigid)
    assert lim["verdict"] == "flow limitation begins" and lim["plateau_Pa"] is None
    assert lim["onset_Pa"] == pytest.approx(1600 / 6, rel=0.02)
    assert flow_limitation_of_curve(dp, np.full(dp.size, np.nan), rigid)["verdict"] is None
