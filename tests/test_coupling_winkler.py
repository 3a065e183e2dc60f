"""Coupling verified on a manufactured problem whose fixed point is known independently.

A Winkler (spring-bed) wall, ``h = h_r + (p − p_ref)/k``, under Bernoulli flow. The rest gap
converges parabolically to ``h0`` at x = 0 and then steps up to ``5 h0``, so the jet separates
between the last two stations of the constriction whatever the deformation, and the flow rate
depends only on ``hc = h(0)``. The steady state is then

* ``hc = h0 + p(0; hc)/k`` — one scalar equation (``brentq``), with
  ``φ(hc) = c w hc sqrt(2Δp / (ρ(1 − (c w hc/A0)²)))``;
* at every upstream station, ``h = h_r + (p0 + ½ρφ²(1/A0² − 1/(w h)²) − p_ref)/k`` — a scalar
  equation per station;
* downstream, ``h = h_r + (ps − p_ref)/k``.

The partitioned iteration must reproduce it to 1e-8 relative.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from airwayfsi.coupling import (
    AitkenRelaxation,
    ClosureError,
    ConstantRelaxation,
    ConvergenceError,
    CouplingSettings,
    WinklerWall,
    solve_coupled,
)
from airwayfsi.fluid import Bernoulli

RHO, W, H0, H_IN, C = 1.2, 0.025, 1.1e-3, 26.1e-3, 1.05
DP, PS = 600.0, 0.0


def rest_gap() -> tuple[np.ndarray, np.ndarray]:
    x = np.linspace(-0.01, 0.005, 301)
    h = np.where(x <= 1e-12, H0 + 8.0 * x**2, 5 * H0)
    return x, h


def independent_solution(k: float, p_ref: float) -> np.ndarray:
    x, hr = rest_gap()
    a0 = W * H_IN
    p0 = PS + DP
    i0 = int(np.argmin(np.abs(x)))

    def phi(hc: float) -> float:
        a_s = C * W * hc
        return a_s * np.sqrt(2 * DP / (RHO * (1 - (a_s / a0) ** 2)))

    def p_at(h: float, f: float) -> float:
        return p0 + 0.5 * RHO * f**2 * (1 / a0**2 - 1 / (W * h) ** 2)

    hc = brentq(lambda hc: hc - hr[i0] - (p_at(hc, phi(hc)) - p_ref) / k, 0.5 * H0, 1.5 * H0,
                xtol=1e-16, rtol=1e-15)
    f = phi(hc)
    h = hr + (PS - p_ref) / k
    for i in range(i0):
        h[i] = brentq(lambda hh, i=i: hh - hr[i] - (p_at(hh, f) - p_ref) / k,
                      0.5 * hr[i], 2 * hr[i] + 1e-3, xtol=1e-16, rtol=1e-15)
    h[i0] = hc
    return h


@pytest.mark.parametrize("relaxation", [AitkenRelaxation(0.5), ConstantRelaxation(0.5)],
                         ids=["aitken", "constant"])
def test_winkler_fixed_point_matches_independent_solution(relaxation: object) -> None:
    k, p_ref = 5e6, 0.0
    x, hr = rest_gap()
    wall = WinklerWall(x, hr, k, W, H_IN, p_ref)
    sol = solve_coupled(wall, Bernoulli(C, RHO), DP, PS,
                        CouplingSettings(tolerance_displacement=1e-12, max_iterations=500),
                        relaxation)  # type: ignore[arg-type]
    h_exact = independent_solution(k, p_ref)
    assert np.max(np.abs(sol.gap_m - h_exact) / h_exact) < 1e-8
    assert sol.constriction_height_m == pytest.approx(h_exact[np.argmin(np.abs(x))], rel=1e-8)
    assert sol.constriction_height_m < H0  # suction narrows the constriction
    assert sol.fluid.flow_rate_m3_s < sol.rigid.flow_rate_m3_s  # flow limitation
    assert sol.residuals[-1] < 1e-12
    if isinstance(relaxation, AitkenRelaxation):
        # measured 14 iterations to 1e-12; a slower-converging change of the loop fails here
        assert sol.iterations <= 16


def test_aitken_is_faster_than_constant_relaxation() -> None:
    x, hr = rest_gap()
    wall = WinklerWall(x, hr, 5e6, W, H_IN)
    s = CouplingSettings(tolerance_displacement=1e-10, max_iterations=500)
    a = solve_coupled(wall, Bernoulli(C), DP, PS, s, AitkenRelaxation(0.5))
    b = solve_coupled(wall, Bernoulli(C), DP, PS, s, ConstantRelaxation(0.5))
    assert a.iterations < b.iterations


def test_unconverged_solve_raises_with_residual_history() -> None:
    x, hr = rest_gap()
    wall = WinklerWall(x, hr, 5e6, W, H_IN)
    with pytest.raises(ConvergenceError) as info:
        solve_coupled(wall, Bernoulli(C), DP, PS, CouplingSettings(max_iterations=3))
    err = info.value
    assert err.iterations == 3 and len(err.residuals) == 3
    assert "did not converge" in str(err) and "600 Pa" in str(err)


def test_soft_wall_closes_the_channel() -> None:
    x, hr = rest_gap()
    # springs unloaded at p0: suction ~ c²Δp = 660 Pa / 5e4 Pa/m = 13 mm > h0
    wall = WinklerWall(x, hr, 5e4, W, H_IN, reference_pressure_Pa=DP)
    with pytest.raises(ClosureError) as info:
        solve_coupled(wall, Bernoulli(C), DP, PS)
    assert info.value.outcome == "closure"
    assert abs(info.value.x_m) < 2e-3


def test_a_failing_fluid_model_becomes_a_coupling_error() -> None:
    """A fluid model that raises (e.g. a march that does not converge) is reported as a
    failed coupled solve with its outcome, never as a traceback or a state."""
    from airwayfsi.coupling import FluidModelError

    class Failing(Bernoulli):
        def solve(self, channel, pressure_drop_Pa, outlet_pressure_Pa=0.0):  # type: ignore[no-untyped-def]
            if float(channel.h_m.min()) < H0 - 1e-9:
                raise RuntimeError("march did not converge at station 12")
            return super().solve(channel, pressure_drop_Pa, outlet_pressure_Pa)

    x, hr = rest_gap()
    with pytest.raises(FluidModelError) as info:
        solve_coupled(WinklerWall(x, hr, 5e6, W, H_IN), Failing(C), DP, PS)
    assert info.value.outcome == "fluid-failed" and "station 12" in str(info.value)
    assert "iteration 2" in str(info.value)
