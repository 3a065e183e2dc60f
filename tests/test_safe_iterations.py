"""Safe iterations: no iterate, predictor or trial step crosses the opposite wall, so an
overshooting iterate is never reported as closure (apnea); closure is reported only when the
iterations keep driving the gap to zero.

Cases:

* the soft in-vitro tube of the paper's first-order model (E = 1 kPa, 300 Pa, coarse mesh,
  ``wall.geometry = "linearised"``): every strategy used to report "closure in iteration 2–3"
  although an open steady state exists (constant relaxation ω = 0.05 reaches it in 913
  iterations, h_c = 0.5008 mm); a 4-point sweep to 300 Pa reported closure "in iteration 1"
  from its extrapolated start;
* the same tube on its exact deformed wall at 600 Pa (all strategies used to report closure);
* a Winkler wall with an open steady state close to closure (h_c = h0 − 661 Pa/k ≈ 0.4 h0),
  and one without (k too small), against the scalar closed form.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.coupling import (
    AitkenRelaxation,
    ClosureError,
    ConvergenceError,
    CouplingSettings,
    WinklerWall,
    solve_coupled,
)
from airwayfsi.coupling.iteration import safe_step
from airwayfsi.errors import ConfigError
from airwayfsi.fluid import Bernoulli

sys.path.insert(0, str(Path(__file__).parent))
from test_coupling_winkler import DP, H0, H_IN, PS, RHO, C, W, rest_gap  # noqa: E402

COARSE = {"size_min_m": 4e-4, "size_max_m": 2e-3}
SOFT = {"mesh": COARSE, "material": {"youngs_modulus_Pa": 1e3}}
LINEARISED = {**SOFT, "wall": {"geometry": "linearised"}}


def recording(fluid: object) -> list[float]:
    """Record the smallest gap of every channel the fluid model is asked to solve (every
    iterate, predictor and final state; the safe step's geometric trials are not solved)."""
    seen: list[float] = []
    solve = fluid.solve  # type: ignore[attr-defined]

    def wrapped(channel: object, *args: object, **kwargs: object) -> object:
        seen.append(float(np.min(channel.h_m)))  # type: ignore[attr-defined]
        return solve(channel, *args, **kwargs)

    object.__setattr__(fluid, "solve", wrapped)
    return seen


# measured iterations: Aitken 141, IQN-ILS 156, Newton 17 (constant ω = 0.05: 913)
@pytest.mark.parametrize(("strategy", "most"), [("aitken", 160), ("iqn-ils", 180),
                                                 ("newton", 20)])
def test_the_false_closure_case_converges_open(strategy: str, most: int) -> None:
    reference = af.build_case(config_from_dict({**LINEARISED, "coupling": {
        "strategy": "constant", "relaxation": 0.05, "max_iterations": 2000}})).solve(300.0)
    case = af.build_case(config_from_dict({**LINEARISED, "coupling": {"strategy": strategy}}))
    seen = recording(case.fluid)
    sol = case.solve(300.0)
    assert sol.converged and sol.iterations <= most
    assert sol.constriction_height_m == pytest.approx(reference.constriction_height_m, rel=1e-7)
    assert sol.constriction_height_m == pytest.approx(0.5008e-3, rel=1e-3)
    assert min(seen) > 0  # no iterate crossed the opposite wall


def test_a_sweep_never_starts_beyond_the_wall() -> None:
    """Four points to 300 Pa: the extrapolation from 100 and 200 Pa crosses the wall; the
    predictor is pulled back and the point converges to the same state as the fine sweep."""
    case = af.build_case(config_from_dict(LINEARISED))
    seen = recording(case.fluid)
    sweep = case.sweep(np.linspace(0.0, 300.0, 4))
    assert [p.outcome for p in sweep.points] == ["converged"] * 4
    assert sweep.points[-1].solution.constriction_height_m == pytest.approx(0.5008e-3, rel=1e-3)
    assert min(seen) > 0


@pytest.mark.parametrize("strategy", ["aitken", "iqn-ils", "newton"])
def test_the_exact_wall_converges_where_iterates_used_to_cross(strategy: str) -> None:
    """600 Pa from rest: the state the sweep reaches by small steps (h_c = 1.0483 mm; the
    linear solid at E = 1 kPa is far outside its range, the point is the iteration)."""
    case = af.build_case(config_from_dict({**SOFT, "coupling": {"strategy": strategy}}))
    seen = recording(case.fluid)
    sol = case.solve(600.0)
    assert sol.constriction_height_m == pytest.approx(1.0483e-3, rel=1e-4)
    assert min(seen) > 0


def test_a_winkler_wall_near_closure_reaches_its_open_state() -> None:
    """Springs unloaded at p0: the throat's suction is
    p0 − p(0) = c²Δp (1 − (w hc/A0)²)/(1 − (c w hc/A0)²) ≈ 661.5 Pa, so h_c solves
    h_c = h0 − suction(h_c)/k; at k = 1e6 Pa/m that is 0.44 mm = 0.40 h0."""
    k = 1e6
    x, hr = rest_gap()
    a0 = W * H_IN

    def suction(hc: float) -> float:
        return C**2 * DP * (1 - (W * hc / a0) ** 2) / (1 - (C * W * hc / a0) ** 2)

    from scipy.optimize import brentq
    hc = brentq(lambda h: h - H0 + suction(h) / k, 1e-6, H0, xtol=1e-16, rtol=1e-15)
    wall = WinklerWall(x, hr, k, W, H_IN, reference_pressure_Pa=DP)
    sol = solve_coupled(wall, Bernoulli(C, RHO), DP, PS,
                        CouplingSettings(tolerance_displacement=1e-12), AitkenRelaxation(0.5))
    assert sol.constriction_height_m == pytest.approx(hc, rel=1e-8)
    assert sol.iterations <= 25  # measured 20


def test_a_winkler_wall_without_an_open_state_closes() -> None:
    """k = 5e5 Pa/m: h0 − 661.6 Pa/k < 0, no open steady state; the iterations drive the gap
    down step by step (each keeping half of it) and closure is reported at the throat, with
    no iterate beyond the wall."""
    x, hr = rest_gap()
    wall = WinklerWall(x, hr, 5e5, W, H_IN, reference_pressure_Pa=DP)
    fluid = Bernoulli(C, RHO)
    gaps = recording(fluid)
    with pytest.raises(ClosureError) as info:
        solve_coupled(wall, fluid, DP, PS)
    assert "drive the gap to zero" in str(info.value) and abs(info.value.x_m) < 1e-3
    assert min(gaps) > 0 and info.value.iterations >= 5


def test_safe_step_halves_until_half_the_gap_is_kept() -> None:
    x, hr = rest_gap()
    wall = WinklerWall(x, hr, 1e6, W, H_IN)
    zero = np.zeros(x.size)
    push = np.full(x.size, 1.5 * H0)  # closes the throat by 1.5 h0
    state, alpha = safe_step(wall, zero, push, 0.5, 40)
    assert alpha == 0.25  # 1.5 h0 and 0.75 h0 would leave less than h0 / 2
    assert np.min(wall.channel(state).h_m) == pytest.approx(H0 - 0.375 * H0)
    same, one = safe_step(wall, zero, 0.1 * push, 0.5, 40)
    assert one == 1.0 and np.array_equal(same, 0.1 * push)


def test_unconverged_solves_say_how_close_to_the_wall_they_were() -> None:
    x, hr = rest_gap()
    wall = WinklerWall(x, hr, 1e6, W, H_IN, reference_pressure_Pa=DP)
    with pytest.raises(ConvergenceError, match=r"smallest gap .* % of the rest constriction"):
        solve_coupled(wall, Bernoulli(C, RHO), DP, PS, CouplingSettings(max_iterations=3))


@pytest.mark.parametrize(("data", "field"), [
    ({"gap_keep_fraction": 1.0}, "gap_keep_fraction"),
    ({"closure_gap_fraction": 0.0}, "closure_gap_fraction"),
    ({"gap_keep_fraction": 0.1, "closure_gap_fraction": 0.2}, "closure_gap_fraction"),
])
def test_bad_safety_fractions_name_the_field(data: dict[str, float], field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        config_from_dict({"coupling": data})
