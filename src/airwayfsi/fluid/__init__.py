"""Reduced fluid models: a shared interface and the models that implement it."""

from .base import Channel, FluidModel, FluidSolution
from .bernoulli import Bernoulli, find_separation
from .rnsp_model import RNSP

__all__ = ["RNSP", "Bernoulli", "Channel", "FluidModel", "FluidSolution", "find_separation"]
