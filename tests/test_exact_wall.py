"""The exact-geometry wall (``wall.geometry = "exact"``): the fluid sees the displaced surface.

Kinematics against rigid motions (whose exact gaps are known in closed form), the follower
load against the closed-form resultant and moment of a uniform pressure, the analytic Jacobian
against central differences, and the consistency with the first-order wall: the two agree to
first order, so their narrowings differ by O(d²) (a fitted slope of 2 over three stiffnesses).
"""

from __future__ import annotations

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.coupling.exact_wall import ExactFEWall, FlatWall, PolylineWall

COARSE = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}


@pytest.fixture(scope="module")
def case() -> af.Case:
    c = af.build_case(config_from_dict(COARSE))
    assert isinstance(c.wall, ExactFEWall)
    return c


def _rigid(wall: ExactFEWall, shift: tuple[float, float] = (0.0, 0.0), angle: float = 0.0,
           centre: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """The state of a rigid motion of the chain: rotation by ``angle`` about ``centre``, then
    a translation (exact, not linearised)."""
    x = wall.chain.points_m - np.asarray(centre)[:, None]
    c, s = np.cos(angle), np.sin(angle)
    moved = np.vstack([c * x[0] - s * x[1], s * x[0] + c * x[1]]) + np.asarray(centre)[:, None]
    u = moved + np.asarray(shift)[:, None] - wall.chain.points_m
    return np.concatenate([u[0], u[1]])


def test_a_vertical_translation_closes_the_gap_by_exactly_its_size(case: af.Case) -> None:
    wall = case.wall
    assert isinstance(wall, ExactFEWall)
    hc = case.config.geometry.gap_m
    for delta in (1e-6, 1e-4, 5e-4):
        z = _rigid(wall, (0.0, delta))
        np.testing.assert_allclose(wall.channel(z).h_m, wall.h_rest_m - delta, rtol=0,
                                   atol=1e-15)
        np.testing.assert_allclose(wall.gap_reduction(z), delta, rtol=0, atol=1e-15)
        assert wall.constriction(z)[1] == pytest.approx(hc - delta, abs=1e-12)


def test_a_horizontal_translation_moves_the_constriction_and_keeps_its_height(
        case: af.Case) -> None:
    """Exact: the same surface, shifted; the first-order gap ``d = u_y − y′u_x`` of the
    linearised wall changes by ``−y′δ`` at every station instead."""
    wall = case.wall
    assert isinstance(wall, ExactFEWall)
    hc = case.config.geometry.gap_m
    x0, h0 = wall.constriction(np.zeros(wall.state_size))
    assert h0 == pytest.approx(hc, abs=1e-12) and x0 == pytest.approx(0.0, abs=1e-9)
    delta = 3e-4
    z = _rigid(wall, (delta, 0.0))
    x1, h1 = wall.constriction(z)
    assert h1 == pytest.approx(hc, abs=1e-12)
    assert x1 == pytest.approx(delta, abs=1e-9)
    np.testing.assert_allclose(wall.channel(z).h_m, wall.h_rest_m, atol=1e-15)
    np.testing.assert_allclose(wall.channel(z).x_m, wall.x_m + delta, atol=1e-15)
    # the first-order wall on the same mesh reads a gap change of −y′δ (as large as δ·|y′|)
    lin = af.build_case(config_from_dict({**COARSE, "wall": {"geometry": "linearised"}})).wall
    assert isinstance(lin, af.FEWall)
    u = np.zeros(case.solid.ndofs_u)
    u[wall.chain.dofs_x] = delta
    d = lin.sampling @ u
    slope = case.geometry.wall_slope(lin.x_m)
    np.testing.assert_allclose(d, -slope * delta, atol=1e-15)
    assert np.max(np.abs(d)) > 0.5 * delta


def test_the_constriction_is_continuous_as_the_surface_turns(case: af.Case) -> None:
    """A rigid rotation of the cylinder about its centre maps it onto itself: the narrowest
    gap of the continuous P2 surface stays hc (to the interpolation error of the circle), while
    the narrowest *station* swings by up to (node spacing)²/(8R) as nodes pass the top."""
    wall = case.wall
    assert isinstance(wall, ExactFEWall)
    r = case.config.geometry.radius_m
    hc = case.config.geometry.gap_m
    pts = wall.chain.points_m
    top = int(np.argmin(wall.h_rest_m))
    i = int(wall.stations[top])
    spacing = float(np.arctan2(pts[0, i + 1] - pts[0, i], r))  # angle to the next node
    angles = np.linspace(0.0, spacing, 9)
    heights, stations, xs = [], [], []
    for a in angles:
        z = _rigid(wall, angle=-a, centre=(0.0, r))
        x, h = wall.constriction(z)
        heights.append(h)
        xs.append(x)
        stations.append(float(np.min(wall.channel(z).h_m)))
    swing_continuous = np.ptp(heights)
    swing_stations = np.ptp(stations)
    assert swing_stations > 0.5 * (spacing * r) ** 2 / (8 * r)
    assert swing_continuous < 1e-2 * swing_stations
    assert max(abs(h - hc) for h in heights) < 1e-2 * swing_stations
    # the material points turn, the circle's top stays where it was
    assert max(abs(x) for x in xs) < 1e-3 * spacing * r


def test_the_follower_load_has_the_resultant_and_moment_of_a_uniform_pressure(
        case: af.Case) -> None:
    """``∫ −p n ds`` over the open deformed surface from P_a to P_b: force
    ``p (Δy, −Δx)`` and moment about the origin ``−p (|P_b|² − |P_a|²)/2`` (per unit depth),
    for any shape, as the P2 surface interpolates the nodes exactly."""
    wall = case.wall
    assert isinstance(wall, ExactFEWall)
    n = wall.n_nodes
    rng = np.random.default_rng(3)
    s = wall.chain.sigma_m / wall.chain.sigma_m[-1]
    bulge = np.concatenate([2e-4 * np.sin(np.pi * s), 5e-4 * np.sin(2 * np.pi * s)])
    for z in (np.zeros(2 * n), _rigid(wall, (1e-4, -2e-4), 0.05, (0.0, 0.0)),
              bulge + 1e-5 * rng.standard_normal(2 * n)):
        p = 123.0
        f = wall.forces(np.full(wall.stations.size, p), z)
        pts = wall.chain.points_m + np.vstack([z[:n], z[n:]])
        a, b = pts[:, 0], pts[:, -1]
        assert np.sum(f[:n]) == pytest.approx(p * (b[1] - a[1]), rel=1e-12, abs=1e-14)
        assert np.sum(f[n:]) == pytest.approx(-p * (b[0] - a[0]), rel=1e-12)
        moment = np.sum(pts[0] * f[n:] - pts[1] * f[:n])
        assert moment == pytest.approx(-p * (b @ b - a @ a) / 2, rel=1e-10)


def test_the_nodal_forces_are_the_load_matrix_times_the_pressure(case: af.Case) -> None:
    """``forces`` (summed edge by edge) equals ``G(z) E p`` from the assembled load matrix the
    Jacobian uses, for a deformed surface and a non-uniform pressure."""
    wall = case.wall
    assert isinstance(wall, ExactFEWall)
    rng = np.random.default_rng(5)
    z = 1e-4 * rng.standard_normal(wall.state_size)
    p = 100.0 * rng.standard_normal(wall.stations.size)
    ref = wall._load_matrix(z) @ (wall.extension @ p)
    np.testing.assert_allclose(wall.forces(p, z), ref, rtol=0,
                               atol=1e-13 * np.max(np.abs(ref)))


PALATE = {"case": "palate", "mesh": {"size_min_m": 8e-4, "size_max_m": 1.5e-3}}


@pytest.mark.parametrize(("data", "ceiling"), [
    ({**COARSE, "fluid": {"model": "bernoulli"}}, 1e-7),
    pytest.param({**COARSE, "fluid": {"model": "rnsp"}}, 1e-4, marks=pytest.mark.slow),
    ({**PALATE, "fluid": {"model": "bernoulli"}}, 1e-4),
    pytest.param({**PALATE, "fluid": {"model": "rnsp"}}, 1e-3, marks=pytest.mark.slow),
], ids=["invitro-bernoulli", "invitro-rnsp", "palate-bernoulli", "palate-rnsp"])
def test_the_jacobian_matches_central_differences(data: dict, ceiling: float) -> None:
    """At the coupled state at Table 1's Δp, ``∂z̃/∂z · v`` for the state itself, a smooth and
    a random direction, against central differences of the response (the exact Jacobian, with
    the fluid's ``∂p/∂s``: without it the RNS/P error is 0.6 in vitro and 0.3 on the palate,
    whose stations are measured along the gap's centreline; the ceilings are those of the
    central differences of an RNS/P march, 5e-5 on the pressure)."""
    c = af.build_case(config_from_dict({**data, "coupling": {"operator": "compliance"}}))
    wall = c.wall
    assert isinstance(wall, ExactFEWall)
    dp = c.config.fluid.pressure_drop_Pa
    z = c.solve().state_m
    jac = wall.response_jacobian(c.fluid, z, dp, c.config.fluid.outlet_pressure_Pa, exact=True)
    assert jac is not None

    def resp(state: np.ndarray) -> np.ndarray:
        return wall.response(c.fluid.solve(wall.channel(state), dp,
                                           c.config.fluid.outlet_pressure_Pa), state)

    rng = np.random.default_rng(0)
    smooth = np.concatenate([np.sin(np.pi * wall.chain.sigma_m / wall.chain.sigma_m[-1])] * 2)
    for v in (z / np.linalg.norm(z), smooth / np.linalg.norm(smooth),
              rng.standard_normal(z.size) / np.sqrt(z.size)):
        eps = 1e-3 * np.linalg.norm(z)
        fd = (resp(z + eps * v) - resp(z - eps * v)) / (2 * eps)
        assert np.linalg.norm(jac @ v - fd) < ceiling * np.linalg.norm(fd)


def test_the_exact_jacobian_where_the_stations_fold_back() -> None:
    """The soft tube (E = 5 kPa) at Δp = 3 kPa, near the end of its open branch: its rear
    flank overhangs, so that the last stations' x decreases (by up to 0.17 mm). The exact
    Jacobian (the continuation's, with ``∂p/∂s`` by central differences in the station
    positions) is still formed there, and matches central differences of the response."""
    c = af.build_case(config_from_dict({**COARSE, "material": {"youngs_modulus_Pa": 5e3},
                                        "coupling": {"operator": "compliance"}}))
    wall = c.wall
    assert isinstance(wall, ExactFEWall)
    dp = 3000.0
    z = c.solve(dp).state_m
    assert np.min(np.diff(wall.channel(z).x_m)) < -1e-5
    jac = wall.response_jacobian(c.fluid, z, dp, 0.0, exact=True)
    assert jac is not None

    def resp(state: np.ndarray) -> np.ndarray:
        return wall.response(c.fluid.solve(wall.channel(state), dp, 0.0), state)

    for v in (z / np.linalg.norm(z),
              np.random.default_rng(1).standard_normal(z.size) / np.sqrt(z.size)):
        eps = 1e-4 * np.linalg.norm(z)
        fd = (resp(z + eps * v) - resp(z - eps * v)) / (2 * eps)
        assert np.linalg.norm(jac @ v - fd) < 1e-6 * np.linalg.norm(fd)  # measured 1.5e-9, 8e-8


def test_a_flat_polyline_wall_gives_the_flat_walls_gaps(case: af.Case) -> None:
    """The closest-point opposite wall (the palate's) on a straight line y = H: the same gaps
    and constriction as the flat wall, also deformed (its bounded search on each edge finds
    the vertex of the P2 edge's y(t))."""
    wall = case.wall
    assert isinstance(wall, ExactFEWall)
    h_top = case.geometry.channel_height_m
    line = PolylineWall(np.array([[-0.1, 0.1], [h_top, h_top]]))
    poly = ExactFEWall(case.solid, "wetted", wall.chain.points_m[:, 0], line, wall.width_m,
                       wall.inlet_height_m, (float(wall.x_m[0]), float(wall.x_m[-1])))
    assert isinstance(wall.opposite, FlatWall)
    r = case.config.geometry.radius_m
    for z in (np.zeros(wall.state_size), _rigid(wall, (2e-5, 1e-4), -0.02, (0.0, r))):
        np.testing.assert_allclose(poly.channel(z).h_m, wall.channel(z).h_m, atol=1e-15)
        assert poly.constriction(z)[1] == pytest.approx(wall.constriction(z)[1], abs=1e-11)


def test_direct_and_compliance_operators_agree_and_newton_converges_quadratically() -> None:
    runs = {}
    for op, strategy in (("direct", "aitken"), ("compliance", "aitken"),
                         ("compliance", "newton")):
        c = af.build_case(config_from_dict({**COARSE, "coupling": {"operator": op,
                                                                   "strategy": strategy}}))
        runs[(op, strategy)] = c.solve()
    ref = runs[("direct", "aitken")]
    for sol in runs.values():
        assert sol.converged
        assert sol.constriction_height_m == pytest.approx(ref.constriction_height_m, rel=1e-11)
        assert sol.fluid.flow_rate_m3_s == pytest.approx(ref.fluid.flow_rate_m3_s, rel=1e-11)
    assert ref.iterations <= 6
    newton = runs[("compliance", "newton")]
    assert newton.iterations <= 4
    res = np.asarray(newton.residuals)
    assert res[-1] < 1e-9 and res[-2] < 1e-2 * res[-3]  # quadratic near the solution


def test_first_order_and_exact_walls_differ_at_second_order() -> None:
    """The narrowings of the two walls at 600 Pa agree to first order: their difference grows
    as the narrowing squared (fitted slope 2 ± 0.15 over E = 8e5, 4e5, 2e5 Pa), so the linear
    limit of the exact wall is the paper's wall."""
    narrow, diff = [], []
    for e in (8e5, 4e5, 2e5):
        d = {}
        for g in ("exact", "linearised"):
            s = af.build_case(config_from_dict({**COARSE, "material": {"youngs_modulus_Pa": e},
                                                "wall": {"geometry": g}})).solve()
            d[g] = s.constriction_height_rest_m - s.constriction_height_m
        narrow.append(d["linearised"])
        diff.append(abs(d["exact"] - d["linearised"]))
    slope = np.polyfit(np.log(narrow), np.log(diff), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.15)
    assert diff[0] < 2e-3 * narrow[0]


def test_a_point_across_a_polyline_wall_has_a_negative_gap() -> None:
    """The gap to a curved opposite wall is signed, so a crossing is seen as closure (an
    unsigned distance would call a crossed wall open)."""
    wall = PolylineWall(np.array([[0.0, 1.0, 2.0], [1.0, 1.2, 1.0]]))  # left of it: above
    pts = np.array([[0.5, 0.5, 1.5], [2.0, 0.5, 1.0]])
    h, _, e, _ = wall.gap(pts)
    assert h[0] > 0 and h[1] < 0 and h[2] < 0
    flipped = PolylineWall(wall.points_m, side=-1.0)
    np.testing.assert_allclose(flipped.gap(pts)[0], -h)
    # the direction (q − P)/h points towards the wall from the airway side: it flips with it
    np.testing.assert_allclose(e, flipped.gap(pts)[2] * -1)


def test_the_palate_sees_its_pharyngeal_wall_from_the_airway_side() -> None:
    case = af.build_case(config_from_dict({"case": "palate", "mesh": {
        "size_min_m": 8e-4, "size_max_m": 1.5e-3}}))
    z = np.zeros(case.wall.state_size)
    assert np.all(case.wall.channel(z).h_m > 0)
    # move the chain's nodes across the pharyngeal wall: the gap turns negative
    _, q = case.wall.interface(z)
    pts, _ = case.wall.interface(z)
    shift = 1.5 * (q - pts)
    n = case.wall.n_nodes
    z_cross = np.zeros(2 * n)
    z_cross[case.wall.stations] = shift[0]
    z_cross[n + case.wall.stations] = shift[1]
    assert np.all(case.wall.channel(z_cross).h_m < 0)
