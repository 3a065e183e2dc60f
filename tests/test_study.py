"""Sweeps: retries in smaller steps, failed points recorded, the flow-limitation report."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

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
