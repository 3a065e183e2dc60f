"""Study points that share a geometry share one case: the compliance of a linear solid
rescaled as 1/E, the fluid changed without a rebuild (``Case.reconfigured``), points grouped
into batches (``studies.grid``). Every number equals that of a case built for the point."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import airwayfsi as af
from airwayfsi.cases import reusable_keys
from airwayfsi.config import config_from_dict, with_overrides
from airwayfsi.errors import ConfigError
from airwayfsi.studies import StudyResult, parameter_study
from airwayfsi.studies import grid as grid_module

COARSE = {"mesh": {"size_min_m": 4e-4, "size_max_m": 2e-3}}
BASE = config_from_dict(COARSE)
GRID = {"geometry.gap_m": [0.8e-3, 1.1e-3], "material.youngs_modulus_Pa": [1e5, 8e5, 3e6],
        "fluid.separation_coefficient": [1.05, 1.3], "fluid.pressure_drop_Pa": [250.0, 600.0]}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("geometry", ["exact", "linearised"])
def test_a_case_rescaled_to_another_modulus_equals_a_fresh_build(geometry: str) -> None:
    base = with_overrides(BASE, {"wall.geometry": geometry})
    built = af.build_case(base)
    built.ensure_compliance()
    c0 = np.array(built.wall.compliance)
    for params in ({"material.youngs_modulus_Pa": 1e5, "fluid.pressure_drop_Pa": 300.0},
                   {"material.youngs_modulus_Pa": 3e6, "fluid.separation_coefficient": 1.3,
                    "fluid.tissue_pressure_Pa": 40.0}):
        cfg = with_overrides(base, params)
        case = built.reconfigured(cfg)
        fresh = af.build_case(cfg)
        a, b = case.solve(), fresh.solve()
        assert a.iterations == b.iterations
        assert _rel(a.state_m, b.state_m) <= 1e-10
        assert a.fluid.flow_rate_m3_s == pytest.approx(b.fluid.flow_rate_m3_s, rel=1e-10)
        sa, sb = case.solid_state(a), fresh.solid_state(b)
        assert _rel(sa.displacement, sb.displacement) <= 1e-10
        assert sa.pressure is not None and sb.pressure is not None
        assert _rel(sa.pressure, sb.pressure) <= 1e-10
    # the built case is left as it was
    assert np.array_equal(built.wall.compliance, c0)
    assert built.config == base and built.displacement_scale == 1.0


def test_what_needs_a_rebuild_is_refused_and_never_reused() -> None:
    built = af.build_case(BASE)
    with pytest.raises(ValueError, match=r"geometry\.gap_m need build_case"):
        built.reconfigured(with_overrides(BASE, {"geometry.gap_m": 0.8e-3}))
    keys = reusable_keys(BASE)
    assert "material.youngs_modulus_Pa" in keys and "fluid.pressure_drop_Pa" in keys
    assert "geometry.gap_m" not in keys and "fluid.apply_wall_shear" not in keys
    direct = with_overrides(BASE, {"coupling.operator": "direct"})
    assert "material.youngs_modulus_Pa" not in reusable_keys(direct)
    assert not reusable_keys(with_overrides(BASE, {"material.model": "neo-hookean"}))
    assert not reusable_keys(with_overrides(BASE, {"wall.geometry": "linearised",
                                                   "fluid.model": "rnsp",
                                                   "fluid.apply_wall_shear": True}))
    palate_cfg = config_from_dict({"case": "palate", "wall": {"geometry": "linearised"}})
    palate = reusable_keys(palate_cfg)
    assert {"fluid.pressure_drop_Pa", "material.youngs_modulus_Pa",
            "fluid.separation_coefficient"} <= palate
    assert "fluid.tissue_pressure_Pa" not in palate  # the builder gives it to the wall
    assert "material.youngs_modulus_Pa" not in reusable_keys(
        with_overrides(palate_cfg, {"coupling.operator": "direct"}))
    # a reconfigured c is checked as the builder checks it: the upstream channel wider than
    # the jet c·hc
    velum = af.build_case(palate_cfg)
    h_c = float(np.min(velum.wall.h_rest_m))
    narrow = with_overrides(palate_cfg, {"palate.inlet_height_m": 1.25 * h_c})
    velum = af.build_case(narrow)
    velum.reconfigured(with_overrides(narrow, {"fluid.separation_coefficient": 1.2}))
    with pytest.raises(ConfigError, match=r"palate\.inlet_height_m .* must exceed c·hc"):
        velum.reconfigured(with_overrides(narrow, {"fluid.separation_coefficient": 1.3}))


def test_points_are_grouped_by_geometry_and_cut_into_batches() -> None:
    todo = list(enumerate(grid_module.grid_points(GRID)))
    out = grid_module.batches(BASE, todo, 5)
    assert sorted(i for b in out for i, _ in b) == list(range(len(todo)))
    for b in out:
        assert len(b) <= 5 and len({p["geometry.gap_m"] for _, p in b}) == 1
        assert [i for i, _ in b] == sorted(i for i, _ in b)
    assert [len(b) for b in out] == [4] * 6  # 12 points a gap, in 3 even parts
    gaps = [b[0][1]["geometry.gap_m"] for b in out]
    assert gaps == [0.8e-3, 1.1e-3] * 3  # the groups in turn
    assert len(grid_module.batches(BASE, todo, 100)) == 2
    bad = [(0, {"geometry.gap_m": -1.0})]  # a point that is not valid is a batch alone
    assert grid_module.batches(BASE, bad + todo[:2], 10) == [bad, todo[:2]]


def _fields(result: StudyResult) -> list[tuple[Any, ...]]:
    return [(p.index, p.parameters, p.outcome, p.message,
             {k: v for k, v in p.results.items() if k != "seconds"}) for p in result.points]


def _assert_close(a: StudyResult, b: StudyResult, rtol: float) -> None:
    assert len(a.points) == len(b.points)
    for p, q in zip(a.points, b.points, strict=True):
        assert (p.index, p.parameters, p.outcome) == (q.index, q.parameters, q.outcome)
        assert p.results.keys() == q.results.keys()
        for k, v in p.results.items():
            w = q.results[k]
            if k == "seconds" or (v is None and w is None):
                continue
            assert v is not None and w is not None, (p.index, k)
            assert math.isclose(v, w, rel_tol=rtol, abs_tol=0.0), (p.index, k, v, w)


def test_the_batched_study_equals_a_case_built_for_every_point(
        monkeypatch: pytest.MonkeyPatch) -> None:
    builds: list[float] = []
    real = grid_module.build_case

    def counting(cfg: Any) -> af.Case:
        builds.append(cfg.geometry.gap_m)
        return real(cfg)

    monkeypatch.setattr(grid_module, "build_case", counting)
    fast = parameter_study(BASE, GRID)
    assert sorted(builds) == [0.8e-3, 1.1e-3]  # one case a geometry, 24 points
    assert not grid_module._CASES  # a serial study forgets its cases
    builds.clear()
    slow = parameter_study(BASE, GRID, reuse=False)
    assert len(builds) == 24
    assert sum(p.outcome == "converged" for p in fast.points) == 24
    _assert_close(fast, slow, 1e-10)


def test_serial_local_cluster_and_a_scheduler_give_identical_batched_numbers() -> None:
    from distributed import LocalCluster

    grid = {"geometry.gap_m": [0.8e-3, 1.1e-3], "material.youngs_modulus_Pa": [1e5, 3e6],
            "fluid.pressure_drop_Pa": [250.0, 400.0, 600.0]}
    serial = parameter_study(BASE, grid)
    seen: list[int] = []
    local = parameter_study(BASE, grid, workers=2, batch=4,
                            progress=lambda p: seen.append(p.index))
    assert sorted(seen) == list(range(12))  # every point reported once
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        remote = parameter_study(BASE, grid, scheduler=cluster.scheduler_address, batch=5)
    assert local.scheduler == "dask (2 workers)"
    assert _fields(serial) == _fields(local) == _fields(remote)


def test_a_resumed_batched_study_on_dask_runs_only_the_missing_points() -> None:
    grid = {"material.youngs_modulus_Pa": [1e5, 8e5], "fluid.pressure_drop_Pa": [250.0, 600.0]}
    full = parameter_study(BASE, grid)
    seen: list[int] = []
    resumed = parameter_study(BASE, grid, workers=2, batch=1, done=full.points[1:3],
                              progress=lambda p: seen.append(p.index))
    assert sorted(seen) == [0, 3]
    assert _fields(resumed) == _fields(full)


def test_without_the_operator_cache_every_process_builds_the_same_numbers() -> None:
    """Each process builds its own compliance (one sparse solve per column, which does not
    depend on the BLAS threads: a Dask worker has one, this process as many as cores)."""
    base = with_overrides(BASE, {"coupling.cache": False})
    grid = {"geometry.gap_m": [0.8e-3, 1.1e-3], "material.youngs_modulus_Pa": [1e5, 3e6],
            "fluid.pressure_drop_Pa": [250.0, 600.0]}
    serial = parameter_study(base, grid)
    local = parameter_study(base, grid, workers=2, batch=2)
    assert _fields(serial) == _fields(local)


@pytest.mark.parametrize("data", [COARSE, {**COARSE, "wall": {"geometry": "linearised"}},
                                  {"case": "palate"}])
def test_the_compliance_by_columns_is_the_walls_own(data: dict[str, Any]) -> None:
    case = af.build_case(config_from_dict(data))
    build = grid_module._compliance_by_columns(case)
    assert build is not None
    own = case.wall.compliance_matrix()
    assert _rel(build(), own) <= 1e-11
