"""The passive critical closing pressure (``coupling/pcrit.py``): the uniform intraluminal
pressure, no flow, at which the lumen closes.

* Winkler wall ``h = h_rest + (p_l − p_t)/k``: Pcrit = p_t − k·h_c exactly (the issue's check).
* The palate, first-order wall: the gap is affine in p_l, so the state at Pcrit touches.
* The palate, exact wall: open just above Pcrit (gap closing continuously), no open state just
  below.
* The in-vitro cylinder is nearly incompressible and clamped on its lower half: a uniform
  pressure barely deforms it (the gap is 0.00109 m of 0.0011 m at −100 kPa), so the search
  reports the range in which it does not close.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.coupling import PcritError, WinklerWall, passive_pcrit, uniform_pressure_state

sys.path.insert(0, str(Path(__file__).parent))
from test_coupling_winkler import H0, H_IN, W, rest_gap  # noqa: E402


@pytest.mark.parametrize("tissue_Pa", [0.0, 250.0, -100.0])
@pytest.mark.parametrize("k", [5e5, 2e6])
def test_winkler_passive_pcrit_is_the_closed_form(tissue_Pa: float, k: float) -> None:
    x, hr = rest_gap()
    result = passive_pcrit(WinklerWall(x, hr, k, W, H_IN, reference_pressure_Pa=tissue_Pa))
    assert result.pressure_Pa == pytest.approx(tissue_Pa - k * H0, rel=1e-12)
    assert abs(result.closure_x_m) < 1e-12  # at the throat
    assert result.gap_unloaded_m == pytest.approx(H0 - tissue_Pa / k, rel=1e-12)


@pytest.fixture(scope="module")
def palate_cases() -> dict[str, af.Case]:
    return {g: af.build_case(config_from_dict({"case": "palate", "wall": {"geometry": g}}))
            for g in ("linearised", "exact")}


def test_palate_first_order_wall_touches_at_pcrit(palate_cases: dict[str, af.Case]) -> None:
    """Measured −226.43 Pa, at x = 36.4 mm."""
    case = palate_cases["linearised"]
    result = case.passive_pcrit()
    assert -230.0 < result.pressure_Pa < -220.0
    z, closed = uniform_pressure_state(case.wall, result.pressure_Pa)
    assert not closed
    assert abs(np.min(case.wall.channel(z).h_m)) < 1e-9 * result.gap_unloaded_m


def test_palate_exact_wall_closes_continuously(palate_cases: dict[str, af.Case]) -> None:
    """Measured −183.8 Pa at x = 35.2 mm (the first-order wall: −226.4 Pa): the velum's real
    motion, measured on its deformed surface, closes the airway at less suction."""
    case = palate_cases["exact"]
    result = case.passive_pcrit()
    assert -188.0 < result.pressure_Pa < -180.0
    h0 = result.gap_unloaded_m
    z, closed = uniform_pressure_state(case.wall, 0.98 * result.pressure_Pa)
    assert not closed and 0 < np.min(case.wall.channel(z).h_m) < 0.05 * h0
    _, closed = uniform_pressure_state(case.wall, 1.02 * result.pressure_Pa)
    assert closed


def test_a_lumen_that_does_not_close_names_the_range() -> None:
    case = af.build_case(config_from_dict({"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}))
    with pytest.raises(PcritError, match=r"from 0 down to -100000 Pa"):
        case.passive_pcrit()
    with pytest.raises(ValueError, match="lowest_Pa"):
        case.passive_pcrit(lowest_Pa=0.0)


def test_the_command_line_writes_the_passive_pcrit(tmp_path: Path) -> None:
    import json

    from typer.testing import CliRunner

    from airwayfsi.cli import app

    runner = CliRunner()
    case = tmp_path / "palate.toml"
    assert runner.invoke(app, ["init", "palate", "--out", str(case)]).exit_code == 0
    coarse = ["--set", "mesh.size_min_m=8e-4", "--set", "mesh.size_max_m=1.5e-3"]
    out = tmp_path / "res"
    r = runner.invoke(app, ["pcrit", str(case), "--out", str(out), "--points", "5", *coarse])
    assert r.exit_code == 0, r.output
    summary = json.loads((out / "summary.json").read_text())
    api = af.build_case(config_from_dict({"case": "palate", "mesh": {
        "size_min_m": 8e-4, "size_max_m": 1.5e-3}})).passive_pcrit()
    assert summary["passive_pcrit_Pa"] == pytest.approx(api.pressure_Pa, rel=1e-12)
    assert (out / "passive_pcrit.png").is_file() and (out / "config.json").is_file()
    rows = (out / "passive_curve.csv").read_text().splitlines()
    assert rows[0] == "intraluminal_pressure_Pa,smallest_gap_m,closed" and len(rows) == 6
    # the in-vitro cylinder does not close: exit 3, the range named, nothing written
    vitro = tmp_path / "iv.toml"
    assert runner.invoke(app, ["init", "invitro", "--out", str(vitro)]).exit_code == 0
    r = runner.invoke(app, ["pcrit", str(vitro), "--out", str(tmp_path / "no"), "--set",
                            "mesh.size_min_m=4e-4", "--set", "mesh.size_max_m=2e-3"])
    assert r.exit_code == 3 and "down to -100000 Pa" in r.output
    assert not (tmp_path / "no").exists()
    r = runner.invoke(app, ["pcrit", str(vitro), "--lowest", "10", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--lowest" in r.output
