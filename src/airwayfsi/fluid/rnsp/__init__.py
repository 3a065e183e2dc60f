"""RNS/P (Reduced Navier–Stokes / Prandtl): the march at a given flow rate and the coupled model.

* :mod:`.march`: :func:`solve_rnsp` marches the RNS/P equations through a slender channel at
  a given flow rate (NumPy, or the numba kernel of :mod:`._numba`);
  :func:`solve_rnsp_pressure_drop` finds the flow rate of a pressure drop;
* :mod:`.model`: :class:`RNSP`, the fluid model of the coupling (a Bernoulli inlet region, the
  RNS/P march, a free jet past separation).
"""

from .march import (
    Backend,
    InletKind,
    RNSPBracketError,
    RNSPConvergenceError,
    RNSPResult,
    solve_rnsp,
    solve_rnsp_pressure_drop,
)
from .model import RNSP, Downstream, MarchGrid, separation_points, wall_shear

__all__ = [
    "RNSP",
    "Backend",
    "Downstream",
    "InletKind",
    "MarchGrid",
    "RNSPBracketError",
    "RNSPConvergenceError",
    "RNSPResult",
    "separation_points",
    "solve_rnsp",
    "solve_rnsp_pressure_drop",
    "wall_shear",
]
