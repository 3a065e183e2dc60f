"""Repeated RNS/P sweeps that restore the reversed-flow convection FLARE drops.

``solve_rnsp(..., reversed_flow="sweeps")``: the march is repeated with ``u⁻ ∂ξu`` taken
upwind from the previous sweep's downstream stations until the profiles stop changing. The
fixed point is checked here against an independent evaluation of the discrete equations
(two-sided upwind convection), against FLARE where no reversed flow exists (identical), across
backends, and through the in-vitro bubble that a single FLARE march cannot cross.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.fluid import RNSP, Channel
from airwayfsi.fluid.rnsp import RNSPConvergenceError, RNSPResult, solve_rnsp
from test_rnsp import gaussian_gap, scaled_channel

FloatArray = NDArray[np.float64]

RE, LAM, A = 1000.0, 2.5, 0.6  # the strongly separated bump of test_rnsp (reversed flow 20 %)


def strong_bump(points_per_ell: int = 10, end_h0: float = 25.0) -> tuple[FloatArray, FloatArray]:
    """Scaled stations and gap of the bump a = 0.6, λ = 2.5 h0 at Re = 1000, to ``end_h0``."""
    ell = LAM / RE
    dx = ell / points_per_ell
    xi = -4.0 * ell + dx * np.arange(int(round((end_h0 / RE + 4.0 * ell) / dx)) + 1)
    return xi, 1.0 - A * np.exp(-((xi / ell) ** 2))


def two_sided_residual(r: RNSPResult, epsilon: float = 1e-3) -> FloatArray:
    """Max-norm momentum residual per station (scaled) of the RNS/P equations with the
    convection ``u⁺ ∂ξ⁻u + u⁻ ∂ξ⁺u`` (``u⁺ = (u + sqrt(u² + ε²))/2``, ``u⁻ = u − u⁺``) at the
    stations with reversed flow and FLARE's ``u⁺ ∂ξ⁻u`` elsewhere: ``∂ξ⁻`` the variable-step
    BDF2 difference on stations i, i−1, i−2, ``∂ξ⁺`` its mirror on i, i+1, i+2 (first order
    at the second-last station, ``−∂ξ⁻`` at the last). Written from the equations,
    independently of the solver; stations 0, 1 (inlet, Euler step) are 0."""
    xi, gap, eta = r.xi, r.gap_scaled, r.eta
    u, g = r.velocity_scaled, r.pressure_gradient_scaled
    n = xi.size
    he = np.diff(eta)
    hm, hp = he[:-1], he[1:]
    out = np.zeros(n)

    def bdf2(f: FloatArray, i: int, step: int) -> FloatArray:
        d1 = xi[i] - xi[i - step]
        om = d1 / (xi[i - step] - xi[i - 2 * step])
        a0 = (1.0 + 2.0 * om) / (d1 * (1.0 + om))
        a2 = om * om / (d1 * (1.0 + om))
        return a0 * (f[i] - f[i - step]) + a2 * (f[i - 2 * step] - f[i - step])

    for i in range(2, n):
        ui = u[i]
        d_minus = bdf2(u, i, 1)
        if i <= n - 3:
            d_plus = bdf2(u, i, -1)
        elif i == n - 2:
            d_plus = (u[i + 1] - ui) / (xi[i + 1] - xi[i])
        else:
            d_plus = -d_minus
        up = 0.5 * (ui + np.sqrt(ui * ui + epsilon * epsilon))
        um = ui - up if r.flare_active[i] else 0.0 * ui
        dhu = bdf2(gap[:, None] * u, i, 1)
        w = -np.concatenate(([0.0], np.cumsum(0.5 * he * (dhu[1:] + dhu[:-1])))) / gap[i]
        u_eta = (-hp / (hm * (hm + hp)) * ui[:-2] + (hp - hm) / (hm * hp) * ui[1:-1]
                 + hm / (hp * (hm + hp)) * ui[2:])
        u_ee = 2.0 * (ui[:-2] / (hm * (hm + hp)) - ui[1:-1] / (hm * hp)
                      + ui[2:] / (hp * (hm + hp)))
        res = (up * d_minus + um * d_plus)[1:-1] + w[1:-1] * u_eta - u_ee / gap[i] ** 2 + g[i]
        out[i] = np.max(np.abs(res))
    return out


@pytest.fixture(scope="module")
def swept() -> tuple[RNSPResult, RNSPResult]:
    """The strong bump on ℓ/10 steps: FLARE and the swept solution."""
    xi, gap = strong_bump()
    flare = scaled_channel(xi, gap, reynolds=RE, n_eta=40)
    sweeps = scaled_channel(xi, gap, reynolds=RE, n_eta=40, reversed_flow="sweeps",
                            sweep_tol=1e-13)
    return flare, sweeps


def test_fixed_point_solves_the_two_sided_upwind_equations(
        swept: tuple[RNSPResult, RNSPResult]) -> None:
    """The converged sweeps satisfy the discrete equations with the reversed convection
    restored to 1e-8 of the largest pressure gradient (measured 1.2e-13 of it); FLARE's
    solution leaves a residual of ≥ 1e-3 of it inside the bubble (measured 4.6e-3: it drops
    ``u⁻ ∂ξu``). Mutations this kills (checked): the downstream term with the wrong sign in
    the kernel (the sweeps fail), the mirrored BDF2 difference replaced by the first-order one
    (residual 1.35, against the ceiling 2e-5)."""
    flare, sweeps = swept
    assert sweeps.sweeps > 5
    assert float(sweeps.velocity_scaled.min()) < -0.15  # strongly reversed flow
    scale = float(np.max(np.abs(sweeps.pressure_gradient_scaled)))
    assert two_sided_residual(sweeps).max() < 1e-8 * scale
    assert two_sided_residual(flare).max() > 1e-3 * scale


def test_sweeps_change_only_the_bubble_and_downstream(
        swept: tuple[RNSPResult, RNSPResult]) -> None:
    """Upstream of the first reversed-flow station the swept solution is FLARE's, bit for bit
    (the march is parabolic there), and so is the separation point."""
    flare, sweeps = swept
    i0 = int(np.argmax(flare.flare_active))
    np.testing.assert_array_equal(sweeps.velocity_m_s[:i0], flare.velocity_m_s[:i0])
    np.testing.assert_array_equal(sweeps.pressure_Pa[:i0], flare.pressure_Pa[:i0])
    assert sweeps.separation_x_m == flare.separation_x_m
    assert not np.array_equal(sweeps.pressure_Pa, flare.pressure_Pa)


def test_attached_flow_is_exactly_flare() -> None:
    """No reversed flow (gap 0.7, ℓ = 0.01): one sweep, the FLARE result bit for bit."""
    xi, gap = gaussian_gap(0.3, 0.01, points_per_ell=50, end=6.0)
    for backend in ("numba", "numpy"):
        a = scaled_channel(xi, gap, n_eta=40, backend=backend)
        b = scaled_channel(xi, gap, n_eta=40, backend=backend, reversed_flow="sweeps")
        assert not a.flare_active.any() and b.sweeps == 1
        np.testing.assert_array_equal(a.velocity_m_s, b.velocity_m_s)
        np.testing.assert_array_equal(a.pressure_Pa, b.pressure_Pa)


def test_numpy_and_numba_sweeps_agree(swept: tuple[RNSPResult, RNSPResult]) -> None:
    """The NumPy path gives the numba fixed point to 1e-10 (measured 4e-13 on u)."""
    xi, gap = strong_bump()
    b = scaled_channel(xi, gap, reynolds=RE, n_eta=40, reversed_flow="sweeps",
                       sweep_tol=1e-13, backend="numpy")
    a = swept[1]
    assert np.max(np.abs(a.velocity_scaled - b.velocity_scaled)) < 1e-10
    assert np.max(np.abs(a.pressure_scaled - b.pressure_scaled)) < 1e-10


def test_a_warm_start_at_the_fixed_point_takes_one_sweep(
        swept: tuple[RNSPResult, RNSPResult]) -> None:
    """Started from its own converged profiles, the swept solve stops after the FLARE march
    and one sweep, and returns the same solution to the sweep tolerance."""
    xi, gap = strong_bump()
    s = swept[1]
    again = scaled_channel(xi, gap, reynolds=RE, n_eta=40, reversed_flow="sweeps",
                           sweep_tol=1e-12, sweep_start=s.velocity_scaled)
    assert again.sweeps == 2
    assert np.max(np.abs(again.velocity_scaled - s.velocity_scaled)) < 1e-11


def invitro_channel() -> Channel:
    case = af.build_case(config_from_dict(
        {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}))
    w = case.wall
    return Channel(w.x_m, w.h_rest_m, w.width_m, w.inlet_height_m)


@pytest.mark.slow
def test_sweeps_cross_the_invitro_bubble_where_flare_fails() -> None:
    """The rigid in-vitro channel at Q = 9e-5 m³/s (Δp ≈ 10 Pa, Re = 239): the FLARE march
    fails 8.8 mm behind the throat (reversed flow 26 % of the start's bulk velocity); the
    sweeps reach the outlet, and the fixed point solves the two-sided equations."""
    ch = invitro_channel()
    grid = RNSP().march_grid(ch)
    kw = {"width_m": ch.width_m, "inlet": "flat", "n_eta": 100, "eta_clustering": 1.5,
          "newton_tol": 1e-8}
    with pytest.raises(RNSPConvergenceError):
        solve_rnsp(grid.x_m, 0.0, grid.h_m, 9e-5, **kw)
    r = solve_rnsp(grid.x_m, 0.0, grid.h_m, 9e-5, reversed_flow="sweeps", **kw)
    assert r.sweeps > 10 and r.x_m[-1] == grid.x_m[-1]
    assert float(r.velocity_scaled.min()) < -0.2
    scale = float(np.max(np.abs(r.pressure_gradient_scaled)))
    assert two_sided_residual(r).max() < 1e-6 * scale


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"reversed_flow": "elliptic"}, "reversed_flow"),
    ({"reversed_flow": "sweeps", "flare": False}, "flare=True"),
    ({"reversed_flow": "sweeps", "sweep_tol": 0.1}, "sweep_tol"),
    ({"reversed_flow": "sweeps", "max_sweeps": 1}, "max_sweeps"),
    ({"reversed_flow": "sweeps", "sweep_start": np.zeros((3, 3))}, "sweep_start"),
])
def test_invalid_sweep_arguments(kwargs: dict[str, object], match: str) -> None:
    x = np.linspace(0.0, 0.1, 11)
    with pytest.raises(ValueError, match=match):
        solve_rnsp(x, 0.0, 0.01, 1e-4, width_m=0.02, n_eta=10, **kwargs)  # type: ignore[arg-type]


def test_model_with_sweeps_takes_central_differences() -> None:
    assert RNSP(reversed_flow="sweeps").jacobian_kind == "finite-difference"
    with pytest.raises(ValueError, match="reversed_flow"):
        RNSP(reversed_flow="none")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="sweep_tol"):
        RNSP(sweep_tol=0.0)


def extended_invitro_stations(length_m: float = 0.1) -> tuple[FloatArray, FloatArray]:
    """RNS/P stations and gaps of the rigid in-vitro channel (coarse test mesh,
    ``RNSP().march_grid``: from h = 5 hc at x = −9.52 mm to the last table station, 11.63 mm)
    followed by a straight continuation at the outlet gap, ``length_m`` long, in steps of 4×
    the last march step (0.90 mm). As ``benchmarks/bench_rnsp_recovery.py``'s
    ``extended_stations``."""
    grid = RNSP().march_grid(invitro_channel())
    n = int(np.ceil(length_m / (4.0 * (grid.x_m[-1] - grid.x_m[-2]))))
    x_ext = grid.x_m[-1] + np.linspace(0.0, length_m, n + 1)[1:]
    return (np.concatenate([grid.x_m, x_ext]),
            np.concatenate([grid.h_m, np.full(n, grid.h_m[-1])]))


@pytest.fixture(scope="module")
def extended_recovery() -> RNSPResult:
    """Swept RNS/P on the extended in-vitro channel at Re = 100 (Q = 3.75e-5 m³/s)."""
    x, h = extended_invitro_stations()
    return solve_rnsp(x, 0.0, h, 3.75e-5, width_m=invitro_channel().width_m, inlet="flat",
                      n_eta=100, eta_clustering=0.0, newton_tol=1e-8, reversed_flow="sweeps")


#: Steady Navier–Stokes at Re = q/ν = 100 (Q = 3.75e-5 m³/s; the largest Re where steady NS
#: converges on the in-vitro channel, its continuation failing at Re = 112.5) on the stations
#: of ``extended_invitro_stations`` (and the table's upstream of them): ``solve_navier_stokes``
#: defaults (mesh 0.1 hc, 16 cells across, Poiseuille inlet 5 h0 upstream of the table's
#: first station, x = −11.63 mm) with PCHIP walls; here the walls ∓h/2, the symmetric channel
#: of the in-vitro gap: the problem RNS/P solves whichever wall is curved (its equations
#: depend on the gap only, Prandtl's transposition). Mean wall pressure (Pa) relative to the
#: RNS/P start (x = −9.52 mm) at ``NS_X_MM`` and at the last station (111.63 mm); separation
#: and reattachment on the upper wall (mm from the throat; the lower wall's agree to 0.01 mm).
#: Recomputed by ``benchmarks/bench_rnsp_recovery.py --ns`` (77 s for this channel).
NS_X_MM = [-6.0, -4.0, -2.0, 0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 20.0, 40.0, 60.0, 80.0,
           100.0]
NS_SYMMETRIC_RE100: dict[str, Any] = {
    "p_Pa": [-0.2251, -0.6322, -1.4621, -2.4072, -2.6319, -2.6478, -2.5446, -2.4161, -2.2408,
             -2.1755, -2.1564, -2.1376, -2.0389, -2.0025, -2.0041, -2.0118],
    "p_end_Pa": -2.0168,
    "separation_mm": 5.0986,
    "reattachment_mm": 52.6453,
}


def pressure_error(r: RNSPResult, ns: dict[str, Any]) -> float:
    """Largest |p_RNSP − p_NS| at ``NS_X_MM`` and the last station over NS's pressure drop."""
    x_ref = np.append(np.array(NS_X_MM) * 1e-3, r.x_m[-1])
    p_ref = np.append(ns["p_Pa"], ns["p_end_Pa"])
    return float(np.max(np.abs(np.interp(x_ref, r.x_m, r.pressure_Pa) - p_ref)) / -p_ref[-1])


def test_recovery_against_navier_stokes_on_the_symmetric_channel(
        extended_recovery: RNSPResult) -> None:
    """Swept RNS/P against NS on the symmetric channel of the in-vitro gap, extended so that
    the bubble closes (Re = 100): wall pressure within 2 % of the drop from the RNS/P start
    (measured 1.0 %); separation within 2 % of its distance from the throat (measured +0.55 %,
    5.127 against 5.098 mm) and the bubble length within 2 % (measured +0.5 %, 47.75 against
    47.55 mm; reattachment 52.88 against 52.65 mm)."""
    r = extended_recovery
    ns = NS_SYMMETRIC_RE100
    assert r.sweeps > 10
    assert pressure_error(r, ns) < 0.02
    assert r.separation_x_m is not None and r.reattachment_x_m is not None
    assert r.separation_x_m * 1e3 / ns["separation_mm"] == pytest.approx(1.0, abs=0.02)
    bubble = (r.reattachment_x_m - r.separation_x_m) * 1e3
    assert bubble / (ns["reattachment_mm"] - ns["separation_mm"]) == pytest.approx(1.0, abs=0.02)


#: Steady Navier–Stokes on the rigid in-vitro channel (the coarse test mesh's wall stations,
#: |x| ≤ 0.95 R; ``solve_navier_stokes`` defaults: mesh 0.1 hc, 16 cells across, Poiseuille
#: inlet 5 h upstream) at Re = q/ν = 100 (Q = 3.75e-5 m³/s, Δp = 2.27 Pa): the largest Re
#: reached here — the continuation to Re = 200 fails at Re = 112.5. Mean wall pressure (Pa)
#: relative to the RNS/P domain start (x = −9.52 mm, h = 5 hc) at ``x_mm`` and at the last
#: station; separation on the cylinder wall (mm); the cylinder wall's shear stays negative
#: to the last station (the bubble leaves the channel). Computed by
#: ``benchmarks/bench_rnsp_recovery.py --ns`` as of commit edec59d (6 min).
NS_INVITRO_RE100 = {
    "x_mm": [-6.0, -4.0, -2.0, 0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0],
    "p_Pa": [-0.2363, -0.6484, -1.475, -2.4123, -2.6372, -2.6565, -2.5584, -2.4398, -2.3019,
             -2.2585, -2.246],
    "p_end_Pa": -2.244,
    "separation_mm": 4.251,
}


def test_recovery_against_navier_stokes_on_the_invitro_channel() -> None:
    """Swept RNS/P on the in-vitro channel at Navier–Stokes's largest Re (100): the wall
    pressure within 5 % of the pressure drop from the domain start to the outlet (measured
    4.4 %, largest at the outlet: RNS/P recovers 0.498 Pa behind the throat, NS 0.425 Pa);
    the bubble leaves the channel in both. Separation is 0.88 mm later than NS's (5.13
    against 4.25 mm behind the throat, +21 %): outside the 10 % aimed at; as on the slender
    bumps, RNS/P separates late."""
    ch = invitro_channel()
    grid = RNSP().march_grid(ch)
    r = solve_rnsp(grid.x_m, 0.0, grid.h_m, 3.75e-5, width_m=ch.width_m, inlet="flat",
                   n_eta=100, eta_clustering=0.0, newton_tol=1e-8, reversed_flow="sweeps")
    assert r.sweeps > 10
    x_ref = np.append(np.array(NS_INVITRO_RE100["x_mm"]) * 1e-3, r.x_m[-1])
    p_ref = np.append(NS_INVITRO_RE100["p_Pa"], NS_INVITRO_RE100["p_end_Pa"])
    drop = -NS_INVITRO_RE100["p_end_Pa"]
    err = np.abs(np.interp(x_ref, r.x_m, r.pressure_Pa) - p_ref) / drop
    assert err.max() < 0.05, err
    assert r.reattachment_x_m is None
    assert r.separation_x_m is not None
    assert 0.0 < r.separation_x_m * 1e3 - NS_INVITRO_RE100["separation_mm"] < 1.0


@pytest.mark.slow
def test_sweeps_are_second_order_in_xi() -> None:
    """The swept solution of the strong bump on ℓ/5, ℓ/10, ℓ/20 steps: observed order of the
    pressure at 20 h0 and of the reattachment point ≥ 1.8 (measured 2.41 and 2.56; BDF2 both
    ways), reattachment 17.41, 17.02, 16.95 h0."""
    p20, reatt = [], []
    for pts in (5, 10, 20):
        xi, gap = strong_bump(points_per_ell=pts)
        r = scaled_channel(xi, gap, reynolds=RE, n_eta=40, reversed_flow="sweeps",
                           sweep_tol=1e-12)
        xh = r.x_m / r.reference_gap_m
        p = r.pressure_scaled - np.interp(-4.0, xh, r.pressure_scaled)
        p20.append(float(np.interp(20.0, xh, p)))
        assert r.reattachment_x_m is not None
        reatt.append(r.reattachment_x_m / r.reference_gap_m)
    for v in (p20, reatt):
        assert np.log2(abs(v[0] - v[1]) / abs(v[1] - v[2])) > 1.8, v
    assert reatt[-1] == pytest.approx(16.95, abs=0.01)


@pytest.mark.slow
def test_recovery_model_crosses_the_invitro_bubble() -> None:
    """``RNSP(downstream="recovery", reversed_flow="sweeps")`` on the rigid in-vitro channel
    at 50 Pa: the root find converges (its marches warm-started), the pressure recovers to ps
    at the outlet, and against the jet the flow rate is 3.8 % higher and the throat suction
    1.58× (measured 0.22899 against 0.22066 L/s, −10.67 against −6.75 Pa)."""
    ch = invitro_channel()
    rec = RNSP(downstream="recovery", reversed_flow="sweeps", eta_clustering=0.0,
               pressure_drop_rtol=1e-9).solve(ch, 50.0)
    jet = RNSP().solve(ch, 50.0)
    assert rec.pressure_Pa[-1] == pytest.approx(0.0, abs=1e-6)
    assert rec.flow_rate_m3_s / jet.flow_rate_m3_s == pytest.approx(1.038, abs=0.005)
    assert np.min(rec.pressure_Pa) / np.min(jet.pressure_Pa) == pytest.approx(1.58, abs=0.02)
    assert rec.extras["marches"] <= 8
