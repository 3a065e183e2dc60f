"""The runs of the reproduction: each case at Table 1 with its Δp sweep, and the sensitivity
panel. Pure computation (no files); :mod:`.report` writes what they give."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..cases import Case, build_case
from ..config import Config, config_from_dict
from ..coupling import CoupledSolution, SweepResult
from ..errors import CouplingError


@dataclass(frozen=True)
class ReproduceSettings:
    """What to run and how finely.

    Attributes
    ----------
    sweep_points : int
        Δp values per sweep (from 0 to ``sweep_max_factor`` × Table 1's Δp).
    sweep_max_factor : float
        Sweep range as a multiple of Table 1's Δp.
    mesh : dict
        Overrides of the ``[mesh]`` section (e.g. coarse meshes for a quick check).
    youngs_moduli_Pa, gaps_m, separation_coefficients : tuples
        Sensitivity panel values (in-vitro, at Table 1's Δp).
    rnsp : bool
        Include RNS/P (when the package has it).
    palate : bool
        Include the soft palate (when the package has it).
    """

    sweep_points: int = 13
    sweep_max_factor: float = 2.0
    mesh: dict[str, float] = field(default_factory=dict)
    youngs_moduli_Pa: tuple[float, ...] = (2e4, 5e4, 1e5, 2e5, 4e5, 8e5, 1.6e6)
    gaps_m: tuple[float, ...] = (0.5e-3, 0.8e-3, 1.1e-3, 1.5e-3, 2.0e-3)
    separation_coefficients: tuple[float, ...] = (1.0, 1.05, 1.1, 1.2)
    rnsp: bool = True
    palate: bool = True


#: A smoke test of the whole reproduction (``airwayfsi reproduce --quick``): coarse meshes,
#: five sweep points, two values per sensitivity panel.
QUICK = ReproduceSettings(sweep_points=5, mesh={"size_min_m": 4e-4, "size_max_m": 2e-3},
                          youngs_moduli_Pa=(5e4, 8e5), gaps_m=(0.8e-3, 1.1e-3),
                          separation_coefficients=(1.05, 1.2))


@dataclass
class CaseRun:
    """One case of the reproduction: its configuration, the built case, the Table 1 state and
    the Δp sweep (from 0 to ``sweep_max_factor`` × Table 1's Δp), with the wall time (s)."""

    name: str
    config: Config
    case: Case
    table1: CoupledSolution
    sweep: SweepResult
    seconds: float


def run_case(name: str, cfg: Config, settings: ReproduceSettings,
              progress: Callable[[str], None]) -> CaseRun:
    t0 = time.perf_counter()
    progress(f"{name}: meshing and assembling")
    case = build_case(cfg)
    dp1 = cfg.fluid.pressure_drop_Pa
    dps = np.linspace(0.0, settings.sweep_max_factor * dp1, settings.sweep_points)
    progress(f"{name}: sweep of {len(dps)} pressure drops")
    sweep = case.sweep(dps)
    # Table 1's Δp is one of the sweep points (0, dp1/6, …, dp1, …): reuse its state
    at_dp1 = [p.solution for p in sweep.points if p.pressure_drop_Pa == dp1 and p.solution]
    if at_dp1:
        sol = at_dp1[0]
    else:
        progress(f"{name}: Table 1 point")
        sol = case.solve(dp1)
    return CaseRun(name, cfg, case, sol, sweep, time.perf_counter() - t0)


def sensitivity(base: Config, settings: ReproduceSettings,
                 progress: Callable[[str], None]) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    data = base.model_dump()
    panels: list[tuple[str, str, str, tuple[float, ...]]] = [
        ("youngs_modulus_Pa", "material", "youngs_modulus_Pa", settings.youngs_moduli_Pa),
        ("gap_m", "geometry", "gap_m", settings.gaps_m),
        ("separation_coefficient", "fluid", "separation_coefficient",
         settings.separation_coefficients),
    ]
    for label, section, key, values in panels:
        progress(f"sensitivity to {label}")
        for v in values:
            d = json.loads(json.dumps(data))
            d[section][key] = v
            cfg = config_from_dict(d)
            row: dict[str, Any] = {"parameter": label, "value": v}
            try:
                sol = build_case(cfg).solve()
                row.update(outcome="converged",
                           constriction_height_m=sol.constriction_height_m,
                           constriction_height_ratio=sol.constriction_height_m
                           / sol.constriction_height_rest_m,
                           flow_rate_m3_s=sol.fluid.flow_rate_m3_s,
                           flow_rate_rigid_m3_s=sol.rigid.flow_rate_m3_s,
                           iterations=sol.iterations)
            except CouplingError as err:
                row.update(outcome=err.outcome, constriction_height_m=np.nan,
                           constriction_height_ratio=np.nan, flow_rate_m3_s=np.nan,
                           flow_rate_rigid_m3_s=np.nan, iterations=err.iterations)
            rows.append(row)
    return rows
