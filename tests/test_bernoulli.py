"""Bernoulli flow with separation against closed-form solutions on rigid channels.

Channel ``h(x) = h0 + a x²`` on ``[−L, L]`` (minimum h0 at x = 0, a grid node): the jet separates
where ``h = c·h0``, i.e. at ``x_s = sqrt((c − 1) h0 / a)``;
``φ = A_s sqrt(2Δp / (ρ(1 − A_s²/A0²)))`` with ``A_s = c·w·h0``, and
``p(x) = p0 + ½ρφ²(1/A0² − 1/A(x)²)`` for x < x_s, ``p = ps`` beyond.
"""

from __future__ import annotations

import numpy as np
import pytest

from airwayfsi.fluid import Bernoulli, Channel, find_separation

RHO = 1.2
W = 0.025
H0, A_CURV, L = 1.1e-3, 8.0, 0.01  # h = H0 + A_CURV x², 0.8 mm higher at |x| = L
H_IN = 26.1e-3


def parabola(n: int) -> Channel:
    x = np.linspace(-L, L, 2 * n + 1)
    return Channel(x, H0 + A_CURV * x**2, W, H_IN)


def exact(ch: Channel, c: float, dp: float, ps: float) -> tuple[float, np.ndarray, float]:
    a_s, a0 = c * W * H0, W * H_IN
    phi = a_s * np.sqrt(2 * dp / (RHO * (1 - a_s**2 / a0**2)))
    xs = np.sqrt((c - 1) * H0 / A_CURV)
    p = ps + dp + 0.5 * RHO * phi**2 * (1 / a0**2 - 1 / (W * ch.h_m) ** 2)
    p[ch.x_m > xs] = ps
    return phi, p, xs


@pytest.mark.parametrize("c", [1.05, 1.2, 1.5])
@pytest.mark.parametrize("ps", [0.0, -250.0])
def test_pressure_and_flow_rate_match_closed_form(c: float, ps: float) -> None:
    ch = parabola(400)
    sol = Bernoulli(separation_coefficient=c).solve(ch, 600.0, ps)
    phi, p, xs = exact(ch, c, 600.0, ps)
    assert sol.flow_rate_m3_s == pytest.approx(phi, rel=1e-12)
    scale = np.max(np.abs(p))
    # nodes not within one cell of x_s, where the discrete switch to ps may fall either side
    dx = ch.x_m[1] - ch.x_m[0]
    far = np.abs(ch.x_m - xs) > dx
    assert np.max(np.abs(sol.pressure_Pa[far] - p[far])) / scale < 1e-10
    assert sol.constriction_height_m == pytest.approx(H0, rel=1e-14)
    assert sol.constriction_x_m == pytest.approx(0.0, abs=1e-15)
    assert sol.separation_x_m is not None
    assert abs(sol.separation_x_m - xs) < dx


def test_pressure_continuous_at_separation_and_equals_ps_downstream() -> None:
    ch = parabola(400)
    sol = Bernoulli(1.05).solve(ch, 600.0, 0.0)
    assert sol.separation_x_m is not None
    after = ch.x_m > sol.separation_x_m
    assert np.all(sol.pressure_Pa[after] == 0.0)
    # the last attached node is close to ps (p is continuous at x_s)
    last = np.nonzero(~after)[0][-1]
    assert abs(sol.pressure_Pa[last]) < 0.05 * 600


def test_separation_point_converges_at_second_order() -> None:
    """Linear interpolation of a smooth area: error O(Δx²), always below Δx."""
    c = 1.05
    xs = np.sqrt((c - 1) * H0 / A_CURV)
    dxs, errs = [], []
    for n in (25, 50, 100, 200):
        ch = parabola(n)
        s = find_separation(ch.x_m, ch.area_m2, c)
        dx = ch.x_m[1] - ch.x_m[0]
        dxs.append(dx)
        errs.append(abs(s.x_m - xs))
        assert errs[-1] < dx
    slope = np.polyfit(np.log(dxs), np.log(errs), 1)[0]
    assert slope > 1.9
    assert errs[-1] < 1e-3 * xs


def test_c_equal_one_separates_at_the_minimum() -> None:
    ch = parabola(100)
    sol = Bernoulli(1.0).solve(ch, 600.0)
    assert sol.separation_x_m == pytest.approx(0.0, abs=1e-15)
    assert np.all(sol.pressure_Pa[ch.x_m > 0] == 0.0)
    # at the minimum the jet speed is sqrt(2Δp/(ρ(1 − (Ac/A0)²)))
    assert sol.pressure_Pa[np.argmin(np.abs(ch.x_m))] == pytest.approx(0.0, abs=1e-9)


def test_no_separation_inside_jet_leaves_at_outlet() -> None:
    x = np.linspace(0, 0.02, 101)
    h = 3e-3 - 0.1 * x  # converging: 3 mm → 1 mm
    ch = Channel(x, h, W, H_IN)
    sol = Bernoulli(1.2).solve(ch, 100.0)
    assert sol.separation_x_m is None
    a_out = W * h[-1]
    phi = a_out * np.sqrt(2 * 100 / (RHO * (1 - a_out**2 / (W * H_IN) ** 2)))
    assert sol.flow_rate_m3_s == pytest.approx(phi, rel=1e-12)
    assert sol.pressure_Pa[-1] == pytest.approx(0.0, abs=1e-9)


def test_viscous_loss_against_the_analytic_taper() -> None:
    """Linear taper h = h1 − k (x − x0): ∫ h⁻³ dx = (1/h(x)² − 1/h1²) / (2k); trapezoid O(Δx²)."""
    mu, dp, h1, h2, length = 1.8e-5, 50.0, 3e-3, 0.5e-3, 0.03
    k = (h1 - h2) / length
    errs, dxs = [], []
    for n in (50, 100, 200, 400):
        x = np.linspace(0, length, n + 1)
        h = h1 - k * x
        ch = Channel(x, h, W, H_IN)
        sol = Bernoulli(1.1, RHO, mu, viscous_loss=True).solve(ch, dp)
        integral = (1 / h**2 - 1 / h1**2) / (2 * k)
        a_s, a0 = W * h2, W * H_IN  # no separation inside: the jet leaves at the outlet
        qa = 0.5 * RHO * (1 / a_s**2 - 1 / a0**2)
        qb = 12 * mu * integral[-1] / W
        phi = (-qb + np.sqrt(qb**2 + 4 * qa * dp)) / (2 * qa)
        p = dp + 0.5 * RHO * phi**2 * (1 / a0**2 - 1 / (W * h) ** 2) - 12 * mu * phi / W * integral
        errs.append(abs(sol.flow_rate_m3_s - phi) / phi + np.max(np.abs(sol.pressure_Pa - p)) / dp)
        dxs.append(length / n)
        # the viscous loss lowers the flow rate below the inviscid value
        assert sol.flow_rate_m3_s < Bernoulli(1.1).solve(ch, dp).flow_rate_m3_s
    slope = np.polyfit(np.log(dxs), np.log(errs), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.1)
    assert errs[-1] < 1e-4


def test_zero_pressure_drop_gives_no_flow() -> None:
    sol = Bernoulli().solve(parabola(50), 0.0, 10.0)
    assert sol.flow_rate_m3_s == 0.0
    assert np.allclose(sol.pressure_Pa, 10.0)


@pytest.mark.parametrize("kwargs, field", [
    ({"separation_coefficient": 0.99}, "separation_coefficient"),
    ({"density_kg_m3": 0.0}, "density_kg_m3"),
    ({"viscosity_Pa_s": -1.0}, "viscosity_Pa_s"),
])
def test_bad_parameters_name_the_field(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        Bernoulli(**kwargs)  # type: ignore[arg-type]


def test_bad_channels_and_loads() -> None:
    x = np.linspace(0, 1, 5)
    with pytest.raises(ValueError, match="h_m must be > 0"):
        Channel(x, np.array([1.0, 1.0, 0.0, 1.0, 1.0]), 1.0, 1.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        Channel(np.array([0.0, 1.0, 1.0]), np.ones(3), 1.0, 1.0)
    with pytest.raises(ValueError, match="pressure_drop_Pa"):
        Bernoulli().solve(parabola(10), -1.0)
    with pytest.raises(ValueError, match="inlet area"):
        Bernoulli(2.0).solve(Channel.from_profile(parabola(10).x_m, parabola(10).h_m, W), 100.0)
