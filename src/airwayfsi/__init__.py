"""airwayfsi: quasi-static airflow / soft-tissue interaction in the upper airway.

The layers (each imports only the ones above it; ``docs/architecture.md``)::

    errors, constants, _types        one exception hierarchy, constants, array types
    config, cache                    the master parameter list; the operator cache
    geometry | solid | fluid         physics: pure, independent of each other
    coupling                         walls, strategies, the coupled loop, sweeps, continuation
    plotting, io                     figures from results; files in and out
    cases                            configuration → a meshed, assembled case
    studies | reproduce              many cases; the paper's section 3 rebuilt
    cli                              parse, call the API, print

The public API::

    import airwayfsi as af
    config = af.load_config("invitro.toml")      # or af.Config() for the defaults
    case = af.build_case(config)                 # mesh, assemble, factorise (once)
    solution = case.solve()                      # coupled steady state at the configured Δp
    curve = case.sweep([100, 200, 400, 600])     # the same case at several Δp
"""

from ._version import __version__
from .cases import Case, build_case
from .config import Config, load_config
from .coupling import (
    CoupledSolution,
    CouplingSettings,
    FEWall,
    SweepPoint,
    SweepResult,
    WinklerWall,
    solve_coupled,
    sweep,
)
from .errors import (
    AirwayFSIError,
    ClosureError,
    ConfigError,
    ConvergenceError,
    CouplingError,
    GeometryError,
    InputError,
    SolveError,
)
from .fluid import RNSP, Bernoulli, Channel, FluidModel, FluidSolution, NavierStokes

__all__ = [
    "AirwayFSIError",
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
    "FluidModel",
    "FluidSolution",
    "GeometryError",
    "InputError",
    "NavierStokes",
    "RNSP",
    "SolveError",
    "SweepPoint",
    "SweepResult",
    "WinklerWall",
    "__version__",
    "build_case",
    "load_config",
    "solve_coupled",
    "sweep",
]
