"""The dense compliance operators from the Schur complement on the wetted dofs, against one
factorised solve per column (what they replace)."""

from __future__ import annotations

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.coupling.exact_wall import ExactFEWall

COARSE = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}


def test_flexibility_is_the_block_of_the_inverse() -> None:
    case = af.build_case(config_from_dict(COARSE))
    solid = case.solid
    wall = case.wall
    assert isinstance(wall, ExactFEWall)
    dofs = np.concatenate([wall.chain.dofs_x, wall.chain.dofs_y])
    f = np.zeros(solid.ndofs)
    f[: solid.ndofs_u] = np.random.default_rng(1).standard_normal(solid.ndofs_u)
    before = solid.solve(f).displacement  # the default factorisation
    flex = solid.flexibility(dofs)
    loads = np.zeros((solid.ndofs, dofs.size))
    loads[dofs, np.arange(dofs.size)] = 1.0
    brute = solid.solve_many(loads)[dofs]
    scale = np.max(np.abs(brute))
    assert np.max(np.abs(flex - brute)) < 1e-10 * scale
    np.testing.assert_allclose(flex, flex.T, atol=1e-10 * scale)  # K is symmetric
    # the clamped ends of the chain carry no displacement
    fixed = np.isin(dofs, solid.dirichlet_dofs)
    assert fixed.any() and np.all(flex[fixed] == 0) and np.all(flex[:, fixed] == 0)
    # the interface-last factorisation now solves everything, as the default one did
    after = solid.solve(f).displacement
    assert np.linalg.norm(after - before) < 1e-10 * np.linalg.norm(before)
    assert solid.n_factorizations == 2


@pytest.mark.parametrize("data", [
    {**COARSE, "wall": {"geometry": "linearised"}},
    {**COARSE, "wall": {"geometry": "linearised"}, "fluid": {"model": "rnsp",
                                                             "apply_wall_shear": True}},
    {**COARSE, "wall": {"geometry": "exact"}},
    {"case": "palate", "mesh": {"size_min_m": 8e-4, "size_max_m": 1.5e-3},
     "wall": {"geometry": "linearised"}},
], ids=["invitro-linearised", "invitro-shear", "invitro-exact", "palate-linearised"])
def test_compliance_matches_one_solve_per_column(data: dict) -> None:
    wall = af.build_case(config_from_dict({**data, "coupling": {"cache": False}})).wall
    c = wall.compliance_matrix()
    brute = wall.sampling @ wall.solid.solve_many(wall.load_operator.toarray())
    assert np.max(np.abs(c - brute)) < 1e-9 * np.max(np.abs(brute))
    shear = getattr(wall, "shear_operator", None)
    if shear is not None:
        from airwayfsi.coupling.walls import interface_compliance

        cs = interface_compliance(wall.solid, wall.sampling, shear)
        bs = wall.sampling @ wall.solid.solve_many(shear.toarray())
        assert np.max(np.abs(cs - bs)) < 1e-9 * np.max(np.abs(bs))
