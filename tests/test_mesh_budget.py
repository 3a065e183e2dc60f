"""The triangle-count estimate that guards against meshes too fine to run (before gmsh runs)."""

from __future__ import annotations

import numpy as np
import pytest

from airwayfsi.geometry import InVitroGeometry, mesh_contour, mesh_invitro
from airwayfsi.geometry.contour import smooth_and_resample
from airwayfsi.geometry.mesh import estimate_triangles, size_field
from airwayfsi.geometry.palate import default_velum


def disk(g: InVitroGeometry) -> np.ndarray:
    th = np.linspace(0.0, 2.0 * np.pi, 181)[:-1]
    return np.vstack([g.radius_m * np.cos(th), g.radius_m * (1.0 + np.sin(th))])


@pytest.mark.parametrize(("size_min", "size_max"), [(2e-4, 1.5e-3), (4e-4, 2e-3),
                                                    (2e-4, 7.5e-4)])
def test_estimate_is_close_to_gmsh_in_vitro(size_min: float, size_max: float) -> None:
    g = InVitroGeometry()
    n = mesh_invitro(g, size_min, size_max, 3e-3).nelements
    est = estimate_triangles(disk(g), size_min, size_max, (0.0, 2 * g.radius_m), 3e-3)
    assert 0.95 < n / est < 1.15  # measured 1.05-1.10


@pytest.mark.parametrize(("corner_size", "grading"), [(2e-5, 0.4), (5e-6, 0.4), (2e-5, 0.1)])
def test_estimate_counts_the_corner_grading(corner_size: float, grading: float) -> None:
    g = InVitroGeometry()
    corners = [(-g.radius_m, g.radius_m), (g.radius_m, g.radius_m)]
    n = mesh_invitro(g, 2e-4, 1.5e-3, 3e-3, corner_size, grading).nelements
    est = estimate_triangles(disk(g), 2e-4, 1.5e-3, (0.0, 2 * g.radius_m), 3e-3,
                             corner_points_m=corners, corner_size_m=corner_size,
                             corner_grading=grading)
    assert 0.9 < n / est < 1.15  # measured 0.93-1.10 (a slow grading leaves the disk: over)


def test_estimate_is_close_to_gmsh_on_the_velum() -> None:
    contour = smooth_and_resample(default_velum(), 2e-4)
    for refine in ((0.019, -0.011), (0.02, -0.02)):  # the constriction, and near the tip
        n = mesh_contour(contour, 4e-4, 1e-3, refine, 5e-3).nelements
        est = estimate_triangles(contour.points_m, 4e-4, 1e-3, refine, 5e-3)
        assert 0.95 < n / est < 1.15


def test_a_refinement_zone_below_the_grid_is_still_counted() -> None:
    g = InVitroGeometry()
    est = estimate_triangles(disk(g), 1e-7, 1e-3, (0.0, 2 * g.radius_m), 1e-5)
    # half the disk of radius 1e-5 at size 1e-7: π(1e-5)²/2 / (√3/4 · 1e-14) ≈ 3.6e4, at least
    assert est > 3.6e4


def test_size_field_is_the_threshold_of_gmsh() -> None:
    d = np.array([0.0, 1.0, 2.5, 4.0, 9.0])
    np.testing.assert_allclose(size_field(d, 1.0, 4.0, 1.0), [1.0, 1.0, 2.5, 4.0, 4.0])
