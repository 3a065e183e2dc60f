"""The reproduction report: a reduced run asserts every claim and every section."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from airwayfsi.reproduce import ReproduceSettings, reproduce

QUICK = ReproduceSettings(sweep_points=5, mesh={"size_min_m": 4e-4, "size_max_m": 2e-3},
                          youngs_moduli_Pa=(5e4, 8e5), gaps_m=(0.8e-3, 1.1e-3),
                          separation_coefficients=(1.05, 1.2))
SECTIONS = ["## Table 1: the paper's parameters and the values used", "## Assumptions",
            "## Claims of the paper, checked", "## Results at Table 1",
            "## Sensitivity (in-vitro, Δp = 600 Pa)", "## Figures",
            "## Mesh, grids and solver", "## Versions"]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    out = tmp_path_factory.mktemp("repro") / "report"
    numbers = reproduce(out, QUICK)
    return out, numbers


def test_every_claim_is_checked(quick_run: tuple[Path, dict[str, object]]) -> None:
    """The paper's physical claims (narrowing, flow limitation) must hold for every case run;
    the Bernoulli-vs-RNS/P comparison is reported either way with its numbers (the paper's
    'significant quantitative difference' is a finding to test, not a requirement)."""
    _, numbers = quick_run
    claims = numbers["claims"]
    assert isinstance(claims, list) and len(claims) >= 2
    assert not numbers["skipped"], numbers["skipped"]
    for c in claims:
        if "narrows as Δp grows" in c.statement or "flow limitation" in c.statement:
            assert c.holds, f"{c.statement}: {c.evidence}"
        assert "%" in c.evidence or "Pa" in c.evidence


def test_report_has_every_section_and_figure(quick_run: tuple[Path, dict[str, object]]) -> None:
    out, _ = quick_run
    md = (out / "report.md").read_text()
    for s in SECTIONS:
        assert s in md, s
    for name in ("fig6_invitro_rest.png", "fig7_invitro_deformed.png",
                 "fig8_constriction_height.png", "fig9_flow_rate.png", "sensitivity.png"):
        assert (out / name).is_file() and f"]({name})" in md
    assert (out / "palate_table1" / "velum.png").is_file()  # the paper's figure 10
    assert "](palate_table1/velum.png)" in md
    assert (out / "palate_table1" / "contour.csv").is_file()
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") >= 7 and "<table>" in page
    with (out / "sensitivity.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {r["parameter"] for r in rows} == {"youngs_modulus_Pa", "gap_m",
                                              "separation_coefficient"}
    json.loads((out / "numbers.json").read_text())


def test_two_runs_give_identical_csvs(quick_run: tuple[Path, dict[str, object]],
                                      tmp_path: Path) -> None:
    out, _ = quick_run
    again = tmp_path / "again"
    reproduce(again, QUICK)
    for f in sorted(out.glob("*.csv")):
        assert (again / f.name).read_bytes() == f.read_bytes(), f.name


REFERENCE = Path(__file__).parent / "data" / "reproduction_reference.json"
REGEN = "AIRWAYFSI_REGEN_REFERENCE"


@pytest.mark.slow
def test_full_run_matches_stored_numbers(tmp_path: Path) -> None:
    """The key numbers of the full reproduction against stored values.

    After a deliberate change that moves them, re-store with
    ``AIRWAYFSI_REGEN_REFERENCE=1 python -m pytest tests/test_reproduce.py -k stored``
    and commit ``tests/data/reproduction_reference.json`` with a note saying why.
    """
    import os

    numbers = reproduce(tmp_path / "full")
    keys = ("constriction_height_ratio", "flow_rate_m3_s", "flow_rate_rigid_m3_s",
            "constriction_height_m", "sweep_max_ratio_drop")
    got = {case: {k: v[k] for k in keys} for case, v in numbers.items()
           if isinstance(v, dict) and "flow_rate_m3_s" in v}
    if os.environ.get(REGEN):
        REFERENCE.write_text(json.dumps(got, indent=2, sort_keys=True) + "\n")
        pytest.skip(f"reference re-stored in {REFERENCE}")
    ref = json.loads(REFERENCE.read_text())
    assert set(got) == set(ref), f"cases changed; re-store with {REGEN}=1"
    for case, vals in ref.items():
        for k, v in vals.items():
            # narrowing-sensitive quantities: 1e-6 of the narrowing; the rest 1e-9 relative
            if k in ("constriction_height_ratio", "sweep_max_ratio_drop"):
                tol = 1e-6 * max(abs(1 - ref[case]["constriction_height_ratio"]), 1e-6)
                assert got[case][k] == pytest.approx(v, abs=tol), (case, k)
            else:
                assert got[case][k] == pytest.approx(v, rel=1e-9), (case, k)
