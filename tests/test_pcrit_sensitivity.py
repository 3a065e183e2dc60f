"""The clinical Pcrit's sensitivity (``studies/pcrit_sensitivity.py``, ``airwayfsi pcrit
--sensitivity``), on the first-order velum (coarse mesh), the downstream held at −600 Pa.

What a clinician expects, asserted: a softer velum is more collapsible (higher Pcrit), a
stiffer one less; a wider airway (the pharyngeal wall 1 mm further) less collapsible; more
tissue pressure more collapsible — by about the added pressure, since it acts on the velum's
other faces as a lower intraluminal pressure would; the separation coefficient c does not
move it (below 0.5 Pa for c ± 0.1: as the airway closes the flow that separates vanishes). And
the variation with E doubled and the
downstream pressure doubled is the exact double of the base (a linear wall moves by p/E).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.studies.pcrit_sensitivity import pcrit_sensitivity, variations

BASE = {"case": "palate", "wall": {"geometry": "linearised"},
        "mesh": {"size_min_m": 8e-4, "size_max_m": 1.5e-3}}


def test_pcrit_moves_as_a_clinician_expects() -> None:
    cfg = config_from_dict(BASE)
    base, rows = pcrit_sensitivity(cfg)
    assert base.pcrit_Pa is not None
    by = {r.label: r for r in rows}
    assert len(rows) == len(variations(cfg)) == 7
    assert all(r.pcrit_Pa is not None for r in rows), [r.note for r in rows]
    e = cfg.material.youngs_modulus_Pa
    soft, stiff = by[f"E × 0.5 ({0.5 * e:g} Pa)"], by[f"E × 2 ({2 * e:g} Pa)"]
    assert soft.pcrit_Pa > base.pcrit_Pa > stiff.pcrit_Pa  # type: ignore[operator]
    wide = by["pharyngeal wall 1 mm further"]
    assert wide.pcrit_Pa < base.pcrit_Pa  # type: ignore[operator]
    ps = cfg.fluid.outlet_pressure_Pa  # the palate's tissue pressure defaults to ps
    up, down = by[f"tissue pressure {ps + 50:+g} Pa"], by[f"tissue pressure {ps - 50:+g} Pa"]
    assert up.pcrit_Pa > base.pcrit_Pa > down.pcrit_Pa  # type: ignore[operator]
    assert 25.0 < up.pcrit_Pa - base.pcrit_Pa < 75.0  # type: ignore[operator]
    # the jet's separation does not move it: at closure there is no flow to separate
    c = cfg.fluid.separation_coefficient
    for v in (c - 0.1, c + 0.1):
        assert abs(by[f"c = {v:.3g}"].pcrit_Pa - base.pcrit_Pa) < 0.5  # type: ignore[operator]
    # the exact scaling of a linear wall
    doubled = af.build_case(config_from_dict({**BASE, "material": {"youngs_modulus_Pa": 2 * e}}))
    assert doubled.pcrit(-1200.0).pressure_Pa == pytest.approx(2 * base.pcrit_Pa, rel=1e-6)
    # a built case reused for E and c (``Case.reconfigured``) gives the rebuilt cases' Pcrit
    built = af.build_case(cfg)
    known = built.pcrit()
    again, reused = pcrit_sensitivity(cfg, base=known, built=built)
    assert again.pcrit_Pa == known.pressure_Pa == pytest.approx(base.pcrit_Pa, rel=1e-9)
    for r, rebuilt in zip(reused, rows, strict=True):
        assert r.label == rebuilt.label
        assert r.pcrit_Pa == pytest.approx(rebuilt.pcrit_Pa, rel=1e-6), r.label


def test_the_command_line_writes_the_sensitivity(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from airwayfsi.cli import app

    runner = CliRunner()
    case = tmp_path / "palate.toml"
    assert runner.invoke(app, ["init", "palate", "--out", str(case)]).exit_code == 0
    sets = ["--set", "mesh.size_min_m=8e-4", "--set", "mesh.size_max_m=1.5e-3",
            "--set", "wall.geometry='linearised'"]
    out = tmp_path / "res"
    r = runner.invoke(app, ["pcrit", str(case), "--kind", "clinical", "--sensitivity",
                            "--out", str(out), *sets])
    assert r.exit_code == 0, r.output
    summary = json.loads((out / "summary.json").read_text())
    sens = summary["pcrit_sensitivity"]
    assert sens["base_pcrit_Pa"] == pytest.approx(summary["clinical"]["pcrit_Pa"], rel=1e-12)
    assert len(sens["variations"]) == 7
    assert (out / "pcrit_sensitivity.png").is_file()
    rows = (out / "pcrit_sensitivity.csv").read_text().splitlines()
    assert rows[0].startswith("parameter,variation,pcrit_Pa,change_Pa") and len(rows) == 8
    r = runner.invoke(app, ["pcrit", str(case), "--kind", "passive", "--sensitivity",
                            "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--sensitivity" in r.output


@pytest.mark.parametrize("geometry", ["exact", "linearised"])
def test_a_palate_reconfigured_to_another_modulus_keeps_its_reference_pressure(
        geometry: str) -> None:
    """The palate's faces away from the airway carry p_ref (here a tissue pressure of 30 Pa):
    the wall keeps its response to it, which another E scales as it scales the compliance.
    The reconfigured velum's steady state is the rebuilt one's (without the scaling of that
    response it is not: the narrowing 25 % below the rebuilt one's, 16.7 % against 22.2 %)."""
    data = {"case": "palate", "wall": {"geometry": geometry},
            "mesh": {"size_min_m": 8e-4, "size_max_m": 1.5e-3},
            "fluid": {"tissue_pressure_Pa": 30.0}}
    cfg = config_from_dict(data)
    built = af.build_case(cfg)
    built.solve()
    other = config_from_dict({**data, "material": {"youngs_modulus_Pa": 2.5e4}})
    a, b = built.reconfigured(other).solve(), af.build_case(other).solve()
    assert a.converged and b.converged
    assert a.constriction_height_m == pytest.approx(b.constriction_height_m, rel=1e-8)
    assert a.fluid.flow_rate_m3_s == pytest.approx(b.fluid.flow_rate_m3_s, rel=1e-8)
