"""Quasi-static fluid–structure coupling: walls, relaxation strategies and the fixed-point loop."""

from ..errors import ClosureError, ConvergenceError, CouplingError, FluidModelError
from .iteration import CoupledSolution, CouplingSettings, solve_coupled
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
