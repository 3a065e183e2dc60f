"""The reproduction report: a reduced run asserts every claim and every section."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.config import config_from_dict
from airwayfsi.reproduce import QUICK, reproduce
from airwayfsi.reproduce.runs import first_exceeding

SECTIONS = ["## Table 1: the paper's parameters and the values used", "## Assumptions",
            "## Claims of the paper, checked", "## Results at Table 1",
            "## Sensitivity (in-vitro, Δp = 600 Pa)",
            "## The paper's linear solid against a large-deformation solid",
            "## Beyond the paper: closure (apnea) and the critical closing pressure",
            "## The in-vitro setup as built (beyond the paper)", "## Figures",
            "## Mesh, grids and solver", "## Versions"]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    """The quick reproduction from an empty operator cache of its own (other tests fill the
    session's: a case takes a cached compliance operator when there is one, which agrees with
    a direct solve to round-off, not to the bit)."""
    import os

    out = tmp_path_factory.mktemp("repro") / "report"
    old = os.environ.get("AIRWAYFSI_CACHE_DIR")
    os.environ["AIRWAYFSI_CACHE_DIR"] = str(tmp_path_factory.mktemp("repro-cache"))
    try:
        numbers = reproduce(out, QUICK)
    finally:
        if old is None:
            os.environ.pop("AIRWAYFSI_CACHE_DIR", None)
        else:
            os.environ["AIRWAYFSI_CACHE_DIR"] = old
    return out, numbers


def test_every_claim_is_checked(quick_run: tuple[Path, dict[str, object]]) -> None:
    """The narrowing and the flow-rate deficit must hold for every case run. Flow limitation
    is judged as physiologists do (the normalised slope falls below 0.1, or φ has a maximum):
    its verdict is reported with the slope and must agree with the sweep's own verdict; it is a
    finding, not a requirement (at the paper's stiffness the in-vitro curve never flattens).
    The Bernoulli-vs-RNS/P comparison is reported either way with its numbers."""
    _, numbers = quick_run
    claims = numbers["claims"]
    assert isinstance(claims, list) and len(claims) >= 6
    assert not numbers["skipped"], numbers["skipped"]
    for c in claims:
        if "narrows as Δp grows" in c.statement or "falls below the rigid one" in c.statement:
            assert c.holds, f"{c.statement}: {c.evidence}"
        if "flow limitation (hypopnea)" in c.statement:
            assert "normalised slope" in c.evidence
            assert c.holds == c.evidence.startswith("flow-limited (hypopnea)")
        assert "%" in c.evidence or "Pa" in c.evidence


def test_the_collapse_regime_is_reported_with_the_case_api_numbers(
        quick_run: tuple[Path, dict[str, object]]) -> None:
    """The apnea section's numbers are those of ``Case.passive_pcrit``/``Case.pcrit`` on the
    same cases; the in-vitro cylinder closes in none of the searches; the velum closes as the
    nasal pressure falls; with contact its closed branch ends below the open one's end."""
    import airwayfsi as af
    from airwayfsi.config import config_from_dict

    out, numbers = quick_run
    rows = {r["case"]: r for r in numbers["apnea"]}  # type: ignore[union-attr]
    assert list(rows) == ["in-vitro, Bernoulli", "in-vitro, Bernoulli, E = 5000 Pa",
                          "soft palate, Bernoulli",
                          "soft palate, Bernoulli, first-order wall with contact"]
    vitro = rows["in-vitro, Bernoulli"]
    assert vitro["passive_pcrit_Pa"] is None and vitro["clinical_pcrit_Pa"] is None
    assert vitro["closing_pressure_drop_Pa"] is None
    assert rows["in-vitro, Bernoulli, E = 5000 Pa"]["closes"] is False
    palate = af.build_case(config_from_dict({"case": "palate"}))
    pal = rows["soft palate, Bernoulli"]
    assert pal["passive_pcrit_Pa"] == pytest.approx(palate.passive_pcrit().pressure_Pa,
                                                    rel=1e-12)
    # the velum's open branch ends at a fold, where whether a state converges depends on the
    # round-off of its compliance operator (computed on one BLAS thread in the reproduction's
    # parallel run, on the default threads here): −176.93 or −176.85 Pa
    assert pal["clinical_pcrit_Pa"] == pytest.approx(palate.pcrit().pressure_Pa, abs=0.2)
    assert pal["passive_pcrit_Pa"] < pal["clinical_pcrit_Pa"] < pal["starling_pcrit_Pa"] < 0
    contact = rows["soft palate, Bernoulli, first-order wall with contact"]
    assert contact["reopening_Pa"] < contact["clinical_pcrit_Pa"]
    md = (out / "report.md").read_text()
    assert "no steady state over" in md and "negative effort dependence" in md
    slug = "apnea_soft-palate_bernoulli_first-order-wall-with-contact"
    for name in (f"{slug}_pcrit.png", f"{slug}_closed.png", f"{slug}_closed.csv",
                 "apnea_soft-palate_bernoulli_flow_curve.csv"):
        assert (out / name).is_file(), name
    with (out / f"{slug}_closed.csv").open() as fh:
        closed = list(csv.DictReader(fh))
    assert max(float(r["contact_pressure_Pa"]) for r in closed) > 0
    assert min(float(r["h_m"]) for r in closed) >= 0


def test_linear_and_large_deformation_solids_side_by_side(
        quick_run: tuple[Path, dict[str, object]]) -> None:
    """Both Bernoulli cases with the linear and the neo-Hookean solid: in vitro at the paper's
    E they agree to 1e-4 of the narrowing (quick mesh: 0.008 % at 1200 Pa) and do not part by
    1 % down to E = 10 kPa (0.30 %, 14 % narrowing); the palate narrows less with large
    deformations (3.2 % at Table 1, coarse sweep) and the two part below Table 1's 70 Pa."""
    out, numbers = quick_run
    solids = {(c["case"], c["parameter"]): c for c in numbers["solid_models"]}  # type: ignore
    assert set(solids) == {("in-vitro, Bernoulli", "pressure_drop_Pa"),
                           ("in-vitro, Bernoulli", "youngs_modulus_Pa"),
                           ("soft palate, Bernoulli", "pressure_drop_Pa")}
    vitro = solids["in-vitro, Bernoulli", "pressure_drop_Pa"]
    assert vitro["parting"] is None and 0 < vitro["largest_difference"] < 1e-4
    soft = solids["in-vitro, Bernoulli", "youngs_modulus_Pa"]
    assert soft["values"][-1] == 1e4 and soft["narrowing_linear"][-1] > 0.1
    assert soft["parting"] is None and 1e-3 < soft["largest_difference"] < 5e-3
    palate = solids["soft palate, Bernoulli", "pressure_drop_Pa"]
    assert palate["parting"] is not None and 0 < palate["parting"] < 70
    at_70 = palate["values"].index(70.0)
    assert palate["narrowing_large"][at_70] < palate["narrowing_linear"][at_70]
    assert 0.02 < palate["largest_difference"] < 0.05
    md = (out / "report.md").read_text()
    assert "they part by 1 % at Δp ≈" in md and "](solid_models.png)" in md
    assert (out / "solid_models.png").is_file()
    with (out / "solids_soft-palate_bernoulli_pressure_drop_Pa.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["pressure_drop_Pa"]) for r in rows] == palate["values"]
    assert {r["outcome_neo-hookean"] for r in rows} == {"converged"}


def test_first_exceeding_interpolates_from_the_last_value_within() -> None:
    x = np.array([0.0, 10.0, 20.0, 30.0])
    assert first_exceeding(x, np.array([0.0, 0.005, -0.015, 0.03]), 0.01) == pytest.approx(15.0)
    assert first_exceeding(x, np.array([0.0, 0.005, np.nan, 0.015]), 0.01) == pytest.approx(
        20.0)  # from the last finite value
    assert first_exceeding(x, np.array([0.02, 0.0, 0.0, 0.0]), 0.01) == 0.0
    assert first_exceeding(x, np.array([0.0, 0.01, -0.01, np.nan]), 0.01) is None
    e = np.array([1e5, 1e4])
    assert first_exceeding(e, np.array([0.0, 0.02]), 0.01, log=True) == pytest.approx(
        np.sqrt(1e9))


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


def test_two_runs_give_identical_files(quick_run: tuple[Path, dict[str, object]],
                                       tmp_path: Path) -> None:
    """A second run, in its own process through the command line, writes byte-identical CSVs
    (subfolders included) and numbers.json. It starts from an empty operator cache, as the
    first did: with ``coupling.operator = "auto"`` a case takes a cached compliance operator
    when there is one, and the two paths agree to round-off, not to the bit."""
    import os

    out, _ = quick_run
    again = tmp_path / "again"
    env = {**os.environ, "AIRWAYFSI_CACHE_DIR": str(tmp_path / "cache")}
    r = subprocess.run([sys.executable, "-m", "airwayfsi", "reproduce", "--quick", "--out",
                        str(again)], capture_output=True, text=True, timeout=900, env=env)
    assert r.returncode == 0, r.stderr
    files = sorted(p.relative_to(out) for p in out.rglob("*.csv"))
    assert Path("palate_table1/contour.csv") in files and len(files) >= 9
    assert files == sorted(p.relative_to(again) for p in again.rglob("*.csv"))
    for f in [*files, Path("numbers.json")]:
        assert (again / f).read_bytes() == (out / f).read_bytes(), f


def test_rigid_flow_rate_is_the_closed_form(quick_run: tuple[Path, dict[str, object]]) -> None:
    """Not from the code: with rigid walls Bernoulli's flow rate at Table 1 is
    φ = A_s sqrt(2Δp / (ρ(1 − A_s²/A0²))), A_s = c·w·hc, A0 = w(2R + hc) (the fluid grid has a
    node at the cylinder's top)."""
    _, numbers = quick_run
    row = numbers["in-vitro, Bernoulli"]
    assert isinstance(row, dict)
    r, hc, w, dp, c, rho = 0.0125, 1.1e-3, 0.025, 600.0, 1.05, 1.2
    a_s, a_0 = c * w * hc, w * (2 * r + hc)
    phi = a_s * math.sqrt(2 * dp / (rho * (1 - (a_s / a_0) ** 2)))
    assert row["flow_rate_rigid_m3_s"] == pytest.approx(phi, rel=1e-12)


COARSE = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3, "refine_distance_m": 3e-3}}


def narrowing(sol: af.CoupledSolution) -> float:
    return 1.0 - sol.constriction_height_m / sol.constriction_height_rest_m


def test_narrowing_does_not_depend_on_the_width() -> None:
    """Not from the code: the wall pressure depends on h/H0 only and the solid is plane strain,
    so doubling w leaves the narrowing unchanged and doubles φ (exact to round-off)."""
    a = af.build_case(config_from_dict(COARSE)).solve()
    b = af.build_case(config_from_dict({**COARSE, "geometry": {"width_m": 0.05}})).solve()
    assert narrowing(b) == pytest.approx(narrowing(a), rel=1e-10)
    assert b.fluid.flow_rate_m3_s == pytest.approx(2 * a.fluid.flow_rate_m3_s, rel=1e-12)


def test_narrowing_is_invariant_under_scaling_every_length() -> None:
    """Not from the code: R, hc, w and the mesh sizes × k at the same Δp and E: the pressure is
    unchanged, the displacement ∝ p R/E scales with k, so the narrowing d/hc is unchanged and
    φ ∝ k² (gmsh makes the same mesh, scaled)."""
    k = 2.0
    scaled = {"geometry": {"radius_m": 0.0125 * k, "gap_m": 1.1e-3 * k, "width_m": 0.025 * k},
              "mesh": {**{name: v * k for name, v in COARSE["mesh"].items()},
                       "corner_size_m": af.Config().mesh.corner_size_m * k}}
    a = af.build_case(config_from_dict(COARSE)).solve()
    b = af.build_case(config_from_dict(scaled)).solve()
    assert narrowing(b) == pytest.approx(narrowing(a), rel=1e-10)
    assert b.fluid.flow_rate_m3_s == pytest.approx(k**2 * a.fluid.flow_rate_m3_s, rel=1e-12)


@pytest.mark.parametrize("mesh", [COARSE, {}])
def test_default_tolerance_is_converged(mesh: dict[str, dict[str, float]]) -> None:
    """The default displacement tolerance 1e-9 gives the constriction height of a 1e-12 solve
    to 1e-12 relative (docs/assumptions.md; measured 4e-16 coarse, 0 default mesh)."""
    a = af.build_case(config_from_dict(mesh)).solve()
    b = af.build_case(config_from_dict({**mesh, "coupling": {
        "tolerance_displacement": 1e-12, "operator": "compliance"}})).solve()
    assert a.constriction_height_m == pytest.approx(b.constriction_height_m, rel=1e-12)
    assert a.fluid.flow_rate_m3_s == pytest.approx(b.fluid.flow_rate_m3_s, rel=1e-12)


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


@pytest.mark.parametrize("model", ["linear", "neo-hookean"])
def test_the_state_at_a_modulus_is_the_state_at_a_scaled_pressure_drop(model: str) -> None:
    """Not from the code: with stresses homogeneous of degree 1 in E (fixed ν) and the
    Bernoulli pressure ∝ Δp at a fixed shape, the narrowing at (E, Δp) is the one at
    (E/4, Δp/4), each solved from rest on its own case (to the coupling tolerance; measured
    9e-14 linear, 0 neo-Hookean on the coarse mesh). The viscous loss (∝ φ ∝ √Δp), an outlet
    pressure or another case's loads break it, and :func:`scales_with_modulus` says so."""
    from airwayfsi.reproduce.runs import scales_with_modulus

    def narrowing_at(e: float, dp: float, **fluid: object) -> float:
        cfg = config_from_dict({**COARSE, "material": {"model": model, "youngs_modulus_Pa": e},
                                "fluid": {"pressure_drop_Pa": dp, **fluid}})
        return narrowing(af.build_case(cfg).solve())

    a, b = narrowing_at(2e4, 600.0), narrowing_at(5e3, 150.0)
    assert a > 0.05 and b == pytest.approx(a, rel=1e-9)
    assert scales_with_modulus(config_from_dict(COARSE))
    viscous = config_from_dict({**COARSE, "fluid": {"viscous_loss": True}})
    assert not scales_with_modulus(viscous)
    assert not scales_with_modulus(config_from_dict({"case": "palate"}))
    assert not scales_with_modulus(config_from_dict({**COARSE, "fluid": {
        "outlet_pressure_Pa": -100.0}}))


def test_moduli_scan_is_the_solves_from_rest() -> None:
    """The reproduction's Young's-modulus scan (one case at the smallest modulus swept over
    Δp·E_min/E, each point from the last) gives the narrowings of one case per modulus solved
    from rest, to the coupling tolerance (measured ≤ 8e-12 relative on the coarse mesh, ≤ 1.2e-10
    on the default one over the reproduction's six moduli)."""
    from airwayfsi.reproduce import runs

    cfg = config_from_dict(COARSE)
    moduli = np.array([2e5, 1e4])
    for model in ("linear", "neo-hookean"):
        n, outcomes = runs.moduli_scan(cfg, model, moduli)
        assert outcomes == ["converged"] * 2
        for e, got in zip(moduli, n, strict=True):
            d = cfg.model_dump()
            d["material"].update(model=model, youngs_modulus_Pa=float(e))
            ref = narrowing(af.build_case(config_from_dict(d)).solve())
            assert got == pytest.approx(ref, rel=1e-8), (model, e)
    assert n[-1] > 0.1  # 10 kPa: a large deformation


def test_the_setup_as_built_and_its_effective_modulus(
        quick_run: tuple[Path, dict[str, object]]) -> None:
    """The thin (0.3 mm) shell narrows by 15 % at 5 Pa and has no open state at Table 1; the
    2 mm one by 5.3 % at 600 Pa; the thin one of large-deformation latex by 6.3 % at 5 Pa and
    35 % at 600 Pa; the solid cylinder at the effective modulus (about 77 Pa)
    narrows at 5 Pa as the thin shell does, to the root find's tolerance (the modulus is
    found on the E0 cylinder at a scaled Δp: this checks the scaling too)."""
    out, numbers = quick_run
    s = numbers["setup_as_built"]
    assert isinstance(s, dict)
    thin = next(x for x in s["variants"] if "0.3 mm" in x["label"])
    thick = next(x for x in s["variants"] if "2 mm" in x["label"])
    large = next(x for x in s["variants"] if "large-deformation" in x["label"])
    assert len(s["variants"]) == 4  # the quick run: no 3D tube
    assert 0.14 < thin["narrowing"][1] < 0.16 and thin["narrowing"][2] is None
    assert 0.045 < thick["narrowing"][2] < 0.06
    # the large-deformation thin shell: 6.3 % at 5 Pa, open at Table 1 (35 %)
    assert 0.05 < large["narrowing"][1] < 0.08 and 0.30 < large["narrowing"][2] < 0.40
    assert s["large_deformation_match_Pa"] == 5.0
    # stiffer than the linear shell's effective cylinder, still far softer than the latex
    assert s["effective_modulus_Pa"] < s["large_deformation_effective_modulus_Pa"] < 8e4
    assert len(s["large_deformation_pre_pressure"]) == 2
    e_eff = s["effective_modulus_Pa"]
    assert 50.0 < e_eff < 110.0
    case = af.build_case(config_from_dict({"mesh": dict(QUICK.mesh),
                                           "material": {"youngs_modulus_Pa": e_eff}}))
    sol = case.solve(5.0)
    got = 1 - sol.constriction_height_m / sol.constriction_height_rest_m
    assert got == pytest.approx(thin["narrowing"][1], rel=1e-6)
    assert (out / "setup_as_built.png").is_file() and (out / "setup_as_built.csv").is_file()
    md = (out / "report.md").read_text()
    assert "effective modulus E = " in md
    assert "The solid cylinder matches the large-deformation shell at Δp = 5 Pa" in md


@pytest.mark.slow
def test_pressure_recovery_answers_the_fig8_question() -> None:
    """At 10 Pa on the rigid in-vitro channel: RNS/P with the jet narrows the channel (one way)
    within 3 % of Bernoulli; with pressure recovery through the separated region by about 15 %
    more (measured +14.6 % on the default mesh, benchmarks/RESULTS.md §16)."""
    from airwayfsi.reproduce.recovery import recovery_comparison
    from airwayfsi.reproduce.report import recovery_section

    rows = recovery_comparison({}, (10.0,))
    by = {r.model: r for r in rows}
    assert not any(r.note for r in rows), [r.note for r in rows]
    b = by["Bernoulli"].one_way_reduction_m
    assert b > 0
    assert abs(by["RNS/P, jet"].one_way_reduction_m / b - 1) < 0.03
    assert 0.10 < by["RNS/P, recovery"].one_way_reduction_m / b - 1 < 0.20
    text = "\n".join(recovery_section(rows))
    assert "with pressure recovery behind the throat, +1" in text
