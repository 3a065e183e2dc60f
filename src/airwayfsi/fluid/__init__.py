"""Fluid models: the interface (:mod:`.base`) and the models that implement it.

=====================  ================================================================
:class:`Bernoulli`     quasi-1D Bernoulli with jet separation at ``A = c·Ac`` (eqs. 1–2)
:class:`RNSP`          Reduced Navier–Stokes / Prandtl, with a Bernoulli inlet region (eq. 3)
:class:`NavierStokes`  steady 2D Navier–Stokes reference on a rigid channel (slow)
=====================  ================================================================

A new model is one module here implementing :class:`FluidModel`.
"""

from .base import Channel, FluidModel, FluidSolution, Jacobian, JacobianKind
from .bernoulli import Bernoulli, find_separation
from .navier_stokes import NavierStokes
from .rnsp import RNSP

__all__ = [
    "RNSP",
    "Bernoulli",
    "Channel",
    "FluidModel",
    "FluidSolution",
    "Jacobian",
    "JacobianKind",
    "NavierStokes",
    "find_separation",
]
