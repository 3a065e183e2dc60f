"""Every example runs and gives its key number (examples double as tests)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest

EXAMPLES = Path(__file__).parents[1] / "examples"


def load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_ex01_invitro_table1() -> None:
    mod = load("ex01_invitro_table1")
    assert mod.solution.converged
    assert mod.narrowing == pytest.approx(1.856e-3, rel=0.01)  # measured 0.1856 %


def test_ex02_flow_limitation_soft_tube() -> None:
    mod = load("ex02_flow_limitation_soft_tube")
    assert all(p.converged for p in mod.curve.points)
    # the flow rate peaks inside the range (measured 0.6228 L/s at 650 Pa) and then falls
    assert mod.limitation["interior"] is True
    assert mod.limitation["pressure_drop_at_max_flow_Pa"] == pytest.approx(650.0, abs=60.0)
    lim = mod.limitation
    assert lim["verdict"] == "flow-limited (hypopnea)"
    assert lim["onset_Pa"] == pytest.approx(312.0, abs=2.0)
    assert lim["plateau_Pa"] == pytest.approx(561.0, abs=2.0)
    at_600 = list(mod.curve.column("pressure_drop_Pa")).index(600.0)
    narrowing = 1 - mod.curve.column("constriction_height_ratio")[at_600]
    assert narrowing == pytest.approx(0.32, abs=0.005)  # the docstring's 32 % (0.319 measured)
    # the exact wall: no peak, flow limitation only begins (onset 404 Pa, slope ≥ 0.31)
    exact = mod.limitation_exact
    assert all(p.converged for p in mod.curve_exact.points)
    assert exact["verdict"] == "flow limitation begins" and exact["interior"] is False
    assert exact["onset_Pa"] == pytest.approx(404.0, abs=2.0)
    assert exact["min_normalised_slope"] == pytest.approx(0.31, abs=0.01)


@pytest.mark.slow
def test_ex03_bernoulli_vs_rnsp_channel() -> None:
    mod = load("ex03_bernoulli_vs_rnsp_channel")
    d = mod.drops
    assert d["rnsp"] == pytest.approx(d["navier-stokes"], rel=0.05)  # measured −0.1 %
    assert d["bernoulli"] < 0.2 * d["navier-stokes"]  # inviscid: misses the friction
