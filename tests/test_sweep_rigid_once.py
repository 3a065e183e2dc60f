"""A sweep solves each point's rigid channel once: the rigid flow rate it reports and the one
of the point's coupled solution are the same solve (``coupling/sweep.py``'s ``_RigidOnce``),
and the sweep's numbers are those of solving it twice, to the bit.

Mutation tried: the remembered solve returned for every channel (not only the rigid one at the
point's Δp): the states differ and the test fails.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.fluid.base import Channel, FluidModel, FluidSolution, Jacobian, JacobianKind

#: the module (``airwayfsi.coupling.sweep`` is the package's function of that name)
sweep_module = importlib.import_module("airwayfsi.coupling.sweep")
COARSE = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3, "refine_distance_m": 3e-3}}


@dataclass
class Counting:
    """A fluid model that counts its solves on the rest shape, per Δp."""

    fluid: FluidModel
    rest: Channel
    rigid_solves: dict[float, int] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.fluid.name

    @property
    def jacobian_kind(self) -> JacobianKind:
        return self.fluid.jacobian_kind

    def solve(self, channel: Channel, pressure_drop_Pa: float,
              outlet_pressure_Pa: float = 0.0) -> FluidSolution:
        if np.array_equal(channel.h_m, self.rest.h_m):
            self.rigid_solves[pressure_drop_Pa] = self.rigid_solves.get(pressure_drop_Pa, 0) + 1
        return self.fluid.solve(channel, pressure_drop_Pa, outlet_pressure_Pa)

    def solve_flow_rate(self, channel: Channel, flow_rate_m3_s: float,
                        outlet_pressure_Pa: float = 0.0) -> FluidSolution:
        return self.fluid.solve_flow_rate(channel, flow_rate_m3_s, outlet_pressure_Pa)

    def pressure_jacobian(self, channel: Channel, pressure_drop_Pa: float,
                          outlet_pressure_Pa: float = 0.0) -> Jacobian:
        return self.fluid.pressure_jacobian(channel, pressure_drop_Pa, outlet_pressure_Pa)


@pytest.mark.parametrize("model", ["bernoulli", "rnsp"])
def test_each_rigid_channel_is_solved_once(model: str, monkeypatch: pytest.MonkeyPatch) -> None:
    case = af.build_case(config_from_dict({**COARSE, "fluid": {"model": model}}))
    rest = case.wall.channel(np.zeros(case.wall.state_size))
    dps = np.linspace(0.0, 1200.0, 4)

    def run() -> tuple[af.SweepResult, Counting]:
        fluid = Counting(case.fluid, rest)
        return sweep_module.sweep(case.wall, fluid, dps), fluid

    once, counted_once = run()
    monkeypatch.setattr(sweep_module, "_RigidOnce", lambda fluid, *_: fluid)
    twice, counted_twice = run()
    # once per point; without, at least twice (more where an iterate sits at rest: at Δp = 0,
    # and from the first predictor, the rest shape scaled)
    assert counted_once.rigid_solves == dict.fromkeys(dps.tolist(), 1)
    assert min(counted_twice.rigid_solves.values()) == 2
    for a, b in zip(once.points, twice.points, strict=True):
        assert a.converged and b.converged
        assert a.solution is not None and b.solution is not None
        assert np.array_equal(a.solution.state_m, b.solution.state_m)
        assert a.flow_rate_m3_s == b.flow_rate_m3_s
        assert a.flow_rate_rigid_m3_s == b.flow_rate_rigid_m3_s
        assert a.solution.rigid.flow_rate_m3_s == a.flow_rate_rigid_m3_s
        assert a.iterations == b.iterations
