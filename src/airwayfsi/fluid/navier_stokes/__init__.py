"""The steady 2D Navier–Stokes reference for rigid channels (:mod:`.solver`), and the same as a
fluid model (:class:`NavierStokes`, :mod:`.model`)."""

from .model import NavierStokes
from .solver import (
    NavierStokesBracketError,
    NavierStokesConvergenceError,
    NavierStokesResult,
    WallInterpolation,
    solve_navier_stokes,
    solve_navier_stokes_pressure_drop,
)

__all__ = [
    "NavierStokes",
    "NavierStokesBracketError",
    "NavierStokesConvergenceError",
    "NavierStokesResult",
    "WallInterpolation",
    "solve_navier_stokes",
    "solve_navier_stokes_pressure_drop",
]
