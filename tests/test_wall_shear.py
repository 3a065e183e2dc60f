"""Wall shear stress applied to the solid as a tangential traction (the paper's future work)."""

from __future__ import annotations

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict

# the wall shear traction is implemented for the first-order wall (the exact-geometry wall
# refuses it, tested below)
COARSE = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}, "wall": {"geometry": "linearised"}}


def test_uniform_shear_gives_the_projected_force(coarse_case: af.Case) -> None:
    """τ = 1 Pa along the upper half of the cylinder, downstream: the total force per unit
    depth is ∫ t̂ ds = (2R, 0) for the half circle (t̂_x = n_y, and ∫ n_y ds = 2R)."""
    solid = coarse_case.solid
    r = coarse_case.geometry.radius_m
    x = np.linspace(-r, r, 401)
    g = solid.boundary_shear_operator("wetted", x)
    f = g @ np.ones(x.size)
    b = solid.basis_u
    fx = f[b.nodal_dofs[0]].sum() + f[b.facet_dofs[0]].sum()
    fy = f[b.nodal_dofs[1]].sum() + f[b.facet_dofs[1]].sum()
    assert fx == pytest.approx(2 * r, rel=1e-6)
    assert abs(fy) < 1e-6 * r


def test_rnsp_wall_shear_changes_the_narrowing_only_slightly() -> None:
    """Measured at Δp = 600 Pa: the shear (peak 10.4 Pa against a 660 Pa pressure range)
    increases the narrowing by 0.61 % (2.0506 → 2.0632 µm on the default mesh, 2.0424 →
    2.0549 µm on this coarse one) and changes the flow rate by 1e-5 relative."""
    out = {}
    for shear in (False, True):
        cfg = config_from_dict({**COARSE, "fluid": {"model": "rnsp", "apply_wall_shear": shear}})
        case = af.build_case(cfg)
        sol = case.solve()
        out[shear] = sol.constriction_height_rest_m - sol.constriction_height_m
        assert sol.converged
        if shear:
            state = case.solid_state(sol)
            assert np.all(np.isfinite(state.displacement))
    change = abs(out[True] - out[False]) / out[False]
    assert 0 < change < 0.05


def test_bernoulli_has_no_shear_to_apply() -> None:
    cfg = config_from_dict({**COARSE, "fluid": {"apply_wall_shear": True}})
    a = af.build_case(cfg).solve()
    b = af.build_case(config_from_dict(COARSE)).solve()
    assert a.constriction_height_m == pytest.approx(b.constriction_height_m, rel=1e-12)


def test_shear_with_the_exact_geometry_is_rejected_not_ignored() -> None:
    with pytest.raises(af.ConfigError, match="apply_wall_shear"):
        config_from_dict({"fluid": {"model": "rnsp", "apply_wall_shear": True}})


def test_shear_on_the_palate_is_rejected_not_ignored() -> None:
    with pytest.raises(af.ConfigError, match="apply_wall_shear"):
        config_from_dict({"case": "palate", "fluid": {"model": "rnsp", "apply_wall_shear": True}})
