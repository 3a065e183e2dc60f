"""The default meshes are mesh-converged: the coupled narrowing at Table 1 within 0.2 % of the
finest mesh of a refinement family, with every size varied (``docs/mesh_study.py`` prints the
tables quoted in ``docs/assumptions.md``).

Where a clamped boundary meets a loaded one the displacement behaves like ``r^½``; without the
corner grading (``mesh.corner_size_m = 0``) the default in-vitro mesh is 0.5 % off.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from airwayfsi.geometry import InVitroGeometry, mesh_invitro
from airwayfsi.geometry.mesh import corner_size_field

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _study() -> ModuleType:
    spec = importlib.util.spec_from_file_location("mesh_study", DOCS / "mesh_study.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_grading_refines_towards_the_junctions() -> None:
    """Elements near (±R, R) are as small as the grading asks: h ≤ 1.5·max(h0, g·r)."""
    g = InVitroGeometry()
    mesh = mesh_invitro(g, 2e-4, 1.5e-3, 3e-3, corner_size_m=2e-5, corner_grading=0.4)
    p = mesh.p[:, mesh.t]  # (2, 3, nt)
    centroid = p.mean(axis=1)
    size = np.max(np.hypot(*(p - np.roll(p, 1, axis=1))), axis=0)
    r = np.min([np.hypot(centroid[0] - x, centroid[1] - g.radius_m)
                for x in (-g.radius_m, g.radius_m)], axis=0)
    near = r < 5e-3
    want = corner_size_field(r[near], 2e-5, 0.4, 1.5e-3)
    assert np.all(size[near] <= 1.5 * want + 1e-12)
    assert np.min(size) < 4e-5
    plain = mesh_invitro(g, 2e-4, 1.5e-3, 3e-3)
    assert mesh.nelements < 1.5 * plain.nelements  # the grading is cheap


@pytest.mark.slow
@pytest.mark.parametrize("case", ["invitro", "palate"])
def test_default_mesh_is_within_0p2_percent_of_the_finest(case: str) -> None:
    """Family to 1/4 of every size: the default within 0.2 % of the finest (measured 0.08 % in
    vitro, 0.001 % on the palate), the family's last step smaller than its first (converging),
    and each size varied alone moves the narrowing by less than 0.2 %; without the corner
    grading the in-vitro mesh is more than 0.3 % off (measured 0.52 %)."""
    mod = _study()
    rows = {label: value for label, over in mod.variations(case) + mod.family(case, 3)
            for value in [mod.narrowing(case, over)[1]]}
    finest = rows["all sizes × 1/4"]
    default = rows["default"]
    assert abs(default / finest - 1) < 2e-3, rows
    steps = [abs(rows["all sizes × 1/2"] - default), abs(finest - rows["all sizes × 1/2"])]
    assert steps[1] < steps[0] or steps[1] < 1e-4 * finest, rows
    for label, value in rows.items():
        if label in ("default", "no corner grading") or label.startswith("all sizes"):
            continue
        assert abs(value / default - 1) < 2e-3, (label, rows)
    if case == "invitro":
        assert abs(rows["no corner grading"] / finest - 1) > 3e-3, rows
        # the coupled narrowing's observed order over the family (measured 2.8; on the
        # palate the steps are already at the 1e-4 % level, below what an order can show)
        assert np.log2(steps[0] / steps[1]) > 2.0, rows
