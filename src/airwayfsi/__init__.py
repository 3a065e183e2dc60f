"""airwayfsi: quasi-static airflow / soft-tissue interaction in the upper airway.

The public API::

    import airwayfsi as af
    config = af.load_config("invitro.toml")      # or af.Config() for the defaults
    case = af.build_case(config)                 # mesh, assemble, factorise (once)
    solution = case.solve()                      # coupled steady state at the configured Δp
    curve = case.sweep([100, 200, 400, 600])     # the same case at several Δp
"""

from ._version import __version__
from .cases import Case, build_case
from .config import Config, ConfigError, load_config
from .coupling import (
    ClosureError,
    ConvergenceError,
    CoupledSolution,
    CouplingError,
    CouplingSettings,
    FEWall,
    WinklerWall,
    solve_coupled,
)
from .fluid import Bernoulli, Channel, FluidSolution
from .fluid.rnsp_model import RNSP
from .study import SweepPoint, SweepResult, sweep

__all__ = [
    "Bernoulli",
    "Case",
    "Channel",
    "ClosureError",
    "Config",
    "ConfigError",
    "ConvergenceError",
    "CoupledSolution",
    "CouplingError",
    "CouplingSettings",
    "FEWall",
    "FluidSolution",
    "RNSP",
    "SweepPoint",
    "SweepResult",
    "WinklerWall",
    "__version__",
    "build_case",
    "load_config",
    "solve_coupled",
    "sweep",
]
