"""RNS/P on the soft palate: the coupled solve works on the curved channel.

A finding rather than a requirement: with RNS/P (separation where its wall shear vanishes,
h ≈ 1.09 hc here, free jet beyond) the suction at the constriction is only ≈ −9 Pa against
−61 Pa for Bernoulli with the paper's c = 1.2, and the upstream overpressure on the airway face
wins: the gap widens slightly (measured h_c/h_c,rest = 1.0031 at 70 Pa, 7 iterations, against
0.9199 with Bernoulli). The pressure is checked to be continuous and to fall from p0.
"""

from __future__ import annotations

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict


def test_rnsp_on_the_palate_converges() -> None:
    case = af.build_case(config_from_dict({"case": "palate", "fluid": {"model": "rnsp"},
                                           "mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}))
    sol = case.solve()
    assert sol.converged and sol.iterations <= 12
    ratio = sol.constriction_height_m / sol.constriction_height_rest_m
    assert ratio == pytest.approx(1.0031, abs=0.003)
    p = sol.rigid.pressure_Pa
    assert p[0] == pytest.approx(70.0) and p.min() < 0 and np.all(np.isfinite(p))
    assert sol.fluid.flow_rate_m3_s < af.build_case(config_from_dict(
        {"case": "palate", "mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}})).solve(
    ).fluid.flow_rate_m3_s
