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
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") >= 5 and "<table>" in page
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
