"""The paper's fig. 8 question: does pressure recovery behind the throat explain the
"significant quantitative difference" between Bernoulli and RNS/P?

For each pressure drop, the rigid in-vitro channel (Table 1 geometry) is solved with Bernoulli,
RNS/P with the jet leaving at separation (``rnsp_downstream = "jet"``) and RNS/P marched
through the whole separated region to the outlet (``"recovery"`` with the swept reversed-flow
convection, ``rnsp_reversed_flow = "sweeps"``); each wall pressure loads the linear solid once
(one wall response, no feedback), giving the **one-way** reduction of the constriction height.
At Table 1 the narrowing is 0.19 % of hc, so the coupled narrowing is within about 0.1 % of the
one-way one (``benchmarks/RESULTS.md`` §16: 2.3050 µm coupled against 2.3076 µm one-way with
recovery at 600 Pa). Both RNS/P variants use the uniform cross-channel grid
(``rnsp_eta_clustering = 0``: the sweeps fail at the outlet on the clustered one above about
200 Pa). A swept recovery solve takes about a minute at 600 Pa, so this comparison is opt-in
(:attr:`~airwayfsi.reproduce.ReproduceSettings.recovery`, ``airwayfsi reproduce --recovery``).

Pure computation: a configuration in, dataclasses out.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..cases import build_case
from ..config import config_from_dict
from ..errors import AirwayFSIError

#: The three fluid models compared, as ``[fluid]`` settings.
MODELS: dict[str, dict[str, Any]] = {
    "Bernoulli": {"model": "bernoulli"},
    "RNS/P, jet": {"model": "rnsp", "rnsp_downstream": "jet", "rnsp_eta_clustering": 0.0},
    "RNS/P, recovery": {"model": "rnsp", "rnsp_downstream": "recovery",
                        "rnsp_reversed_flow": "sweeps", "rnsp_eta_clustering": 0.0,
                        "rnsp_pressure_tolerance": 1e-10},
}


@dataclass(frozen=True)
class RecoveryRow:
    """One model at one pressure drop.

    Attributes
    ----------
    model : str
        A key of :data:`MODELS`.
    pressure_drop_Pa : float
        Δp (Pa).
    flow_rate_m3_s : float
        Rigid-channel flow rate (m³/s); NaN if the model failed.
    throat_pressure_Pa : float
        Smallest wall pressure of the rigid channel (Pa, gauge).
    one_way_reduction_m : float
        ``h_c,rest − h_c`` of the wall under that pressure (m), one wall response.
    seconds : float
        The fluid solve's wall time (s).
    note : str
        Why a model failed (empty otherwise).
    """

    model: str
    pressure_drop_Pa: float
    flow_rate_m3_s: float
    throat_pressure_Pa: float
    one_way_reduction_m: float
    seconds: float
    note: str = ""


def _height(wall: Any, state: np.ndarray) -> float:
    """The constriction height (m): the continuous deformed surface's minimum on an
    exact-geometry wall, the smallest station gap otherwise."""
    if hasattr(wall, "constriction"):
        return float(wall.constriction(state)[1])
    return float(np.min(wall.channel(state).h_m))


def recovery_comparison(base: dict[str, Any], pressure_drops_Pa: Sequence[float],
                        progress: Callable[[str], None] = lambda _m: None
                        ) -> list[RecoveryRow]:
    """Every model of :data:`MODELS` at every pressure drop on the in-vitro case ``base`` (a
    configuration as a dict; its ``[fluid]`` model keys are replaced)."""
    rows: list[RecoveryRow] = []
    for name, fluid in MODELS.items():
        data = {**base, "fluid": {**base.get("fluid", {}), **fluid}}
        case = build_case(config_from_dict(data))
        zero = np.zeros(case.wall.state_size)
        channel = case.wall.channel(zero)
        h_rest = _height(case.wall, zero)
        for dp in pressure_drops_Pa:
            progress(f"fig. 8 question: {name} at {dp:g} Pa")
            t0 = time.perf_counter()
            try:
                sol = case.fluid.solve(channel, float(dp), case.config.fluid.outlet_pressure_Pa)
                z = case.wall.response(sol, zero)
                h = _height(case.wall, z)
                rows.append(RecoveryRow(name, float(dp), float(sol.flow_rate_m3_s),
                                        float(np.min(sol.pressure_Pa)), float(h_rest - h),
                                        time.perf_counter() - t0))
            except AirwayFSIError as err:
                rows.append(RecoveryRow(name, float(dp), float("nan"), float("nan"),
                                        float("nan"), time.perf_counter() - t0,
                                        f"{type(err).__name__}: {err}"))
    return rows
