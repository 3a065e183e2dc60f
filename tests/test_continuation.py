"""Pseudo-arclength continuation through a fold, with the fold known independently.

Manufactured problem: the Winkler channel of ``test_coupling_winkler`` with softening springs,
``k d (1 − d/(2 d*)) = p_ref − p``. The jet separates right after the constriction node, whose
pressure is ``p_c = ps + λ g(h_c)`` with
``g(h) = 1 + (1/A0² − 1/A²)/(1/(cA)² − 1/A0²)``, ``A = w h`` (Bernoulli with ``A_s = c A``).
So at the constriction ``λ(d_c) = k d_c (1 − d_c/2d*) / (−g(h0 − d_c))``, and the fold of the
Δp-parameterised branch is the maximum of ``λ(d_c)`` — a scalar optimisation.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.coupling.continuation import SofteningWinklerProblem, WallProblem, trace_branch
from airwayfsi.fluid import Bernoulli

sys.path.insert(0, str(Path(__file__).parent))
from test_coupling_winkler import H_IN, C, W, rest_gap  # noqa: E402

K, D_STAR = 5e6, 1e-4


def independent_fold() -> tuple[float, float]:
    x, hr = rest_gap()
    h0 = hr[int(np.argmin(np.abs(x)))]
    a0 = W * H_IN

    def lam(dc: float) -> float:
        a = W * (h0 - dc)
        g = 1 + (1 / a0**2 - 1 / a**2) / (1 / (C * a) ** 2 - 1 / a0**2)
        return K * dc * (1 - dc / (2 * D_STAR)) / (-g)

    r = minimize_scalar(lambda dc: -lam(dc), bounds=(0, 2 * D_STAR), method="bounded",
                        options={"xatol": 1e-15})
    return lam(r.x), h0 - r.x


def test_continuation_traces_through_the_fold() -> None:
    x, hr = rest_gap()
    prob = SofteningWinklerProblem(x, hr, K, D_STAR, W, H_IN, Bernoulli(C))
    d, dp = np.zeros_like(x), 50.0
    for _ in range(20):  # a converged start by plain Newton, far from the fold
        jd, _ = prob.jacobians(d, dp)
        d = d - np.linalg.solve(jd, prob.residual(d, dp))
    br = trace_branch(prob, d, dp, step=0.15, steps=80, displacement_scale_m=D_STAR,
                      pressure_scale_Pa=2000.0, stop_below_Pa=500.0)
    lam_fold, hc_fold = independent_fold()  # 2435.08 Pa, h_c = 1.0000 mm
    assert len(br.folds) == 1
    fold = br.folds[0]
    # measured: 2435.0745 vs 2435.0770 Pa (1e-6), h_c 1.00030 vs 0.99998 mm (3e-4)
    assert fold.pressure_drop_Pa == pytest.approx(lam_fold, rel=1e-5)
    assert fold.constriction_height_m == pytest.approx(hc_fold, rel=2e-3)
    dps = br.column("pressure_drop_Pa")
    hcs = br.column("constriction_height_m")
    assert dps.max() <= lam_fold * (1 + 1e-9)
    i = fold.index
    assert np.all(np.diff(dps[: i + 1]) > 0) and np.all(np.diff(dps[i + 1:]) < 0)
    assert np.all(np.diff(hcs) < 0)  # the constriction keeps closing along the branch
    assert "below 500" in br.stop_reason
    for p in br.points:  # every point is a steady state
        assert np.max(np.abs(prob.residual(p.displacement_m, p.pressure_drop_Pa))) < 1e-6
    q_max, dp_at_q_max = br.max_flow_rate
    assert q_max > 0 and dp_at_q_max < lam_fold  # flow limitation before the fold


def test_continuation_of_the_invitro_branch_matches_coupled_solves() -> None:
    cfg = config_from_dict({"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3},
                            "coupling": {"operator": "compliance",
                                         "tolerance_displacement": 1e-12}})
    case = af.build_case(cfg)
    start = case.solve(600.0)
    prob = WallProblem(case.wall, case.fluid)
    br = trace_branch(prob, start.state_m, 600.0, step=0.2, steps=4)
    assert br.folds == []  # no fold at E = 8e5 Pa in this range
    for p in br.points[1:]:
        ref = case.solve(p.pressure_drop_Pa)
        assert np.max(np.abs(p.displacement_m - ref.state_m)) < 1e-8 * np.max(
            np.abs(ref.state_m))
