"""The Young's modulus from an observed deformed contour (``studies/inverse.py``).

Synthetic in-vitro case (coarse mesh, Δp = 600 Pa): the deformed wetted surface computed at
E = 50 kPa, every third fluid station taken as the observation (25 points, narrowing 3 %).
Noise-free, Gauss–Newton from 200 kPa recovers E to 1e-8 (the issue asks 1 %); with Gaussian
noise of 2 µm (seeded), the 95 % interval contains the truth.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from airwayfsi.config import config_from_dict
from airwayfsi.errors import ConfigError
from airwayfsi.io.inputs import write_polyline_csv
from airwayfsi.studies import deformed_surface, estimate_modulus
from airwayfsi.studies.inverse import contour_distances

COARSE = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}
E_TRUE = 5e4


@pytest.fixture(scope="module")
def observed() -> np.ndarray:
    surface, _, _ = deformed_surface(config_from_dict(COARSE), E_TRUE)
    return surface[:, ::3]


def test_noise_free_contour_gives_the_modulus(observed: np.ndarray) -> None:
    est = estimate_modulus(config_from_dict(COARSE), observed, initial_Pa=2e5)
    assert est.youngs_modulus_Pa == pytest.approx(E_TRUE, rel=1e-8)  # measured 4e-11
    assert est.iterations <= 8 and est.residual_rms_m < 1e-12  # measured 5, 2.8e-15 m
    lo, hi = est.interval_Pa
    assert (hi - lo) / E_TRUE < 1e-6  # no noise: the interval shrinks to round-off


@pytest.mark.slow
def test_noisy_contour_interval_contains_the_modulus(observed: np.ndarray) -> None:
    """σ = 2 µm: measured E = 50.14 kPa, 95 % interval 49.58–50.71 kPa, rms 2.0 µm."""
    rng = np.random.default_rng(1)
    noisy = observed + rng.normal(scale=2e-6, size=observed.shape)
    est = estimate_modulus(config_from_dict(COARSE), noisy, initial_Pa=2e5)
    lo, hi = est.interval_Pa
    assert lo < E_TRUE < hi
    assert 0.002 < (hi - lo) / (2 * est.youngs_modulus_Pa) < 0.05
    assert est.residual_rms_m == pytest.approx(2e-6, rel=0.3)


def test_signed_distance_to_a_polyline() -> None:
    line = np.array([[0.0, 1.0, 2.0], [0.0, 0.0, 0.0]])
    d = contour_distances(line, np.array([[0.5, 1.5], [0.2, -0.3]]), side=1.0)
    np.testing.assert_allclose(d, [0.2, -0.3])


def test_bad_inputs_are_refused(observed: np.ndarray) -> None:
    with pytest.raises(ValueError, match=r"\(2, m\)"):
        estimate_modulus(config_from_dict(COARSE), observed[:, :1])
    with pytest.raises(ConfigError, match="exact"):
        estimate_modulus(config_from_dict({**COARSE, "wall": {"geometry": "linearised"}}),
                         observed)


def test_the_command_line_estimates_the_modulus(tmp_path: Path, observed: np.ndarray) -> None:
    from typer.testing import CliRunner

    from airwayfsi.cli import app

    runner = CliRunner()
    cfg = tmp_path / "invitro.toml"
    assert runner.invoke(app, ["init", "invitro", "--out", str(cfg)]).exit_code == 0
    contour = tmp_path / "observed.csv"
    write_polyline_csv(contour, observed)
    r = runner.invoke(app, ["inverse", str(cfg), "--contour", str(contour), "--initial", "2e5",
                            "--out", str(tmp_path / "o"), "--set", "mesh.size_min_m=4e-4",
                            "--set", "mesh.size_max_m=2e-3"])
    assert r.exit_code == 0, r.output
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    # the CSV keeps 1 nm: E within 1e-4
    assert summary["youngs_modulus_Pa"] == pytest.approx(E_TRUE, rel=1e-4)
    for name in ("residuals.csv", "fitted_surface.csv", "modulus_fit.png", "config.json"):
        assert (tmp_path / "o" / name).is_file()
    r = runner.invoke(app, ["inverse", str(cfg), "--contour", str(contour), "--initial", "-1",
                            "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--initial" in r.output
