"""Reduced fluid models: a shared interface and the models that implement it."""

from .base import Channel, FluidModel, FluidSolution
from .bernoulli import Bernoulli, find_separation

__all__ = ["Bernoulli", "Channel", "FluidModel", "FluidSolution", "find_separation"]
