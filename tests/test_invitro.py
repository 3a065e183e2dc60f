"""The coupled in-vitro case (Table 1 of the paper) on the finite-element wall."""

from __future__ import annotations

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict


@pytest.mark.parametrize("geometry", ["exact", "linearised"])
def test_compliance_operator_equals_the_sparse_solve(geometry: str) -> None:
    """The dense compliance path and a sparse solve give the same response."""
    base = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}, "wall": {"geometry": geometry}}
    dense_case = af.build_case(config_from_dict({**base, "coupling": {"operator": "compliance"}}))
    direct_case = af.build_case(config_from_dict({**base, "coupling": {"operator": "direct"}}))
    rng = np.random.default_rng(1)
    n = dense_case.wall.state_size
    for z in (np.zeros(n), rng.normal(size=n) * 1e-6):
        sol = dense_case.fluid.solve(dense_case.wall.channel(z), 600.0)
        dense = dense_case.wall.response(sol, z)
        sparse = direct_case.wall.response(sol, z)
        assert np.max(np.abs(dense - sparse)) <= 1e-10 * np.max(np.abs(sparse))


def test_table1_converges_and_narrows(coarse_case: af.Case) -> None:
    sol = coarse_case.solve()
    assert sol.converged and sol.residuals[-1] < 1e-9  # the default tolerance
    # measured: 6 iterations with Aitken from ω = 0.5
    assert sol.iterations <= 8
    assert sol.constriction_height_rest_m == pytest.approx(1.1e-3, rel=1e-12)
    narrowing = 1 - sol.constriction_height_m / sol.constriction_height_rest_m
    # a small fraction of a percent at E = 8e5 Pa (model-defaults §1): measured 0.186 %
    assert 1e-3 < narrowing < 3e-3
    assert sol.fluid.flow_rate_m3_s < sol.rigid.flow_rate_m3_s
    assert sol.fluid.separation_x_m is not None and sol.fluid.separation_x_m > 0
    # the pressure at the constriction is about p0 − c²Δp (model-defaults §5): −61 Pa
    i = int(np.argmin(np.abs(sol.x_m)))
    assert sol.rigid.pressure_Pa[i] == pytest.approx(600 - 1.05**2 * 600, abs=2.0)


def test_direct_and_compliance_operators_give_the_same_state() -> None:
    base = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}
    a = af.build_case(config_from_dict({**base, "coupling": {"operator": "direct"}})).solve()
    b = af.build_case(config_from_dict({**base, "coupling": {"operator": "compliance"}})).solve()
    assert b.constriction_height_m == pytest.approx(a.constriction_height_m, rel=1e-12)
    assert np.max(np.abs(a.displacement_m - b.displacement_m)) < 1e-9 * np.max(
        np.abs(a.displacement_m))


def test_narrowing_scales_inversely_with_stiffness() -> None:
    """Linear solid, small load effect on the flow: (hc − h) ∝ 1/E to within a few percent."""
    base = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}
    d = []
    for e in (8e5, 4e5):
        sol = af.build_case(config_from_dict({**base, "material": {"youngs_modulus_Pa": e}})
                            ).solve()
        d.append(sol.constriction_height_rest_m - sol.constriction_height_m)
    assert d[1] / d[0] == pytest.approx(2.0, rel=0.05)


def test_sweep_shows_flow_limitation(coarse_case: af.Case) -> None:
    dps = np.linspace(100, 1200, 6)
    res = coarse_case.sweep(dps)
    assert all(p.converged for p in res.points)
    ratio = res.column("constriction_height_ratio")
    assert np.all(np.diff(ratio) < 0)
    q, q_rigid = res.column("flow_rate_m3_s"), res.column("flow_rate_rigid_m3_s")
    assert np.all(q < q_rigid)
    assert np.all(np.diff(q / q_rigid) < 0)  # the deformable curve bends away from the rigid one
    # a continued point needs fewer iterations than a cold start
    cold = coarse_case.solve(float(dps[-1]))
    assert res.points[-1].iterations <= cold.iterations


def test_soft_wall_reports_closure_not_a_state() -> None:
    """The paper's first-order model at E = 1 kPa, 600 Pa: the (safe) iterations drive the gap
    to zero and closure is reported, not a state. At E = 2 kPa, which overshooting iterates used
    to report as closed, the steady state is open (h_c = 0.5008 mm; the same as 1 kPa at 300
    Pa, tests/test_safe_iterations.py)."""
    base = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}, "wall": {"geometry": "linearised"}}
    case = af.build_case(config_from_dict({**base, "material": {"youngs_modulus_Pa": 1e3}}))
    with pytest.raises(af.ClosureError, match="drive the gap to zero"):
        case.solve(600.0)
    open_ = af.build_case(config_from_dict({**base, "material": {"youngs_modulus_Pa": 2e3}}))
    assert open_.solve(600.0).constriction_height_m == pytest.approx(0.5008e-3, rel=1e-3)


@pytest.mark.parametrize("geometry", ["exact", "linearised"])
def test_every_case_checks_small_deformations(geometry: str) -> None:
    """In vitro too: at Table 1 the wall moves by 0.8 % of hc (no warning); at E = 5 kPa by more
    than hc itself. The gap warning names the first-order gap, so it is given for a linearised
    wall only; the strain warning holds for both, as the solid is linear either way."""
    base = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}, "wall": {"geometry": geometry}}
    stiff = af.build_case(config_from_dict(base))
    sol = stiff.solve()
    rep = stiff.report(sol, stiff.solid_state(sol))
    assert rep["warnings"] == []
    assert rep["small_deformation"]["max_displacement_over_gap"] == pytest.approx(0.008, abs=0.002)
    soft = af.build_case(config_from_dict({**base, "material": {"youngs_modulus_Pa": 5e3}}))
    sol = soft.solve()
    rep = soft.report(sol, soft.solid_state(sol))
    assert rep["small_deformation"]["max_displacement_over_gap"] > 1.0
    gap = [w for w in rep["warnings"] if "of the gap at rest" in w]
    assert len(gap) == (geometry == "linearised")
    assert all("outside its range" in w for w in rep["warnings"])
    assert any("validity.max_strain" in w for w in rep["warnings"])
    assert rep["small_deformation"]["gap_check_applies"] == (geometry == "linearised")
