"""Quasi-static fluid–structure coupling: walls, relaxation strategies and the fixed-point loop."""

from .iteration import (
    ClosureError,
    ConvergenceError,
    CoupledSolution,
    CouplingError,
    CouplingSettings,
    FluidModelError,
    solve_coupled,
)
from .relaxation import AitkenRelaxation, ConstantRelaxation, Relaxation, make_relaxation
from .wall import FEWall, Wall, WinklerWall

__all__ = [
    "AitkenRelaxation",
    "ClosureError",
    "ConstantRelaxation",
    "ConvergenceError",
    "CoupledSolution",
    "CouplingError",
    "CouplingSettings",
    "FEWall",
    "FluidModelError",
    "Relaxation",
    "Wall",
    "WinklerWall",
    "make_relaxation",
    "solve_coupled",
]
