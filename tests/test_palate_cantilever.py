"""A plane-strain cantilever through the palate pipeline (polyline → resampling → gmsh →
Taylor–Hood solid → CurvedWall load), against beam theory and a fine reference.

The flap is a rectangle L × t, its root face ``x = 0`` attached (clamped), its upper face the
airway surface loaded by a uniform pressure p through :class:`CurvedWall`'s load operator,
facing a flat wall above it. The tip deflection is the displacement of the node at
``(L, t/2)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from airwayfsi.coupling.curved_wall import CurvedWall
from airwayfsi.geometry.contour import smooth_and_resample
from airwayfsi.geometry.mesh import mesh_contour
from airwayfsi.io.inputs import read_contour
from airwayfsi.solid import ElasticMaterial, LinearElasticSolid

E, NU, P = 1.0e4, 0.3, 1.0


def tip_deflection(tmp: Path, length_mm: float, thickness_mm: float, size_mm: float) -> float:
    """u_y (m) at the middle of the tip face under the pressure P on the upper face."""
    path = tmp / f"flap-{length_mm}-{thickness_mm}.csv"
    path.write_text("x_mm,y_mm,boundary\n"
                    f"0,0,other\n{length_mm},0,other\n{length_mm},{thickness_mm},airway\n"
                    f"0,{thickness_mm},attached\n0,0,\n")
    contour = smooth_and_resample(read_contour(path), size_mm * 1e-3)
    mesh = mesh_contour(contour, size_mm * 1e-3, size_mm * 1e-3)
    solid = LinearElasticSolid(mesh, ElasticMaterial(E, NU), clamped=["attached"])
    y_wall = (thickness_mm + 2.0) * 1e-3
    opposite = np.array([[-5e-3, (length_mm + 5.0) * 1e-3], [y_wall, y_wall]])
    wall = CurvedWall(solid, "airway", opposite, (0.0, thickness_mm * 1e-3), 0.01,
                      polygon_m=contour.points_m, reference_boundaries=["other"])
    state = wall.state(np.full(wall.x_m.size, P))
    pts, _, dofs_y = solid.boundary_nodes("other")
    tip = np.array([length_mm, 0.5 * thickness_mm]) * 1e-3
    k = int(np.argmin(np.hypot(*(pts - tip[:, None]))))
    assert np.hypot(*(pts[:, k] - tip)) < 1e-9
    # the load is −p n on the upper face: the flap bends down, and the gap opens (d < 0)
    d = wall.displacement(np.full(wall.x_m.size, P))
    assert np.all(d <= 1e-15) and d[-1] < 0
    return float(state.displacement[dofs_y[k]])


def test_slender_flap_matches_beam_theory(tmp_path: Path) -> None:
    """L/t = 20: within 0.1 % of Euler–Bernoulli q L⁴/(8 E' I), E' = E/(1 − ν²) (0.0003 %,
    0.067 % and 0.092 % measured at h = t/2, t/4, t/8), within 0.3 % of Timoshenko
    (+ q L²/(2 κ G t), κ = 5/6; 0.19–0.29 %), and converging: successive changes shrink
    by > 2×."""
    length, thick = 20.0, 1.0
    e_prime = E / (1 - NU**2)
    inertia = (thick * 1e-3) ** 3 / 12
    euler = P * (length * 1e-3) ** 4 / (8 * e_prime * inertia)
    shear = P * (length * 1e-3) ** 2 / (2 * (5 / 6) * E / (2 * (1 + NU)) * thick * 1e-3)
    sizes = [0.5, 0.25, 0.125]
    tips = np.array([-tip_deflection(tmp_path, length, thick, h) for h in sizes])
    assert np.all(np.abs(tips / euler - 1) < 1e-3)
    assert np.all(np.abs(tips / (euler + shear) - 1) < 3e-3)
    changes = np.abs(np.diff(tips))
    assert changes[1] < 0.5 * changes[0]


def test_stubby_flap_converges_to_a_fine_reference(tmp_path: Path) -> None:
    """L/t = 2 (beam theory does not apply): errors against h = t/32 fall with an observed
    order above 1.3 (the clamped corners are singular) and are below 0.2 % at h = t/8."""
    ref = tip_deflection(tmp_path, 2.0, 1.0, 1 / 32)
    sizes = np.array([0.5, 0.25, 0.125])
    errors = np.array([abs(tip_deflection(tmp_path, 2.0, 1.0, h) / ref - 1) for h in sizes])
    orders = np.log(errors[:-1] / errors[1:]) / np.log(2.0)
    assert np.all(orders > 1.3), orders
    assert errors[-1] < 2e-3
