"""Relaxation strategies for the partitioned fixed-point iteration ``d ← d + ω r``.

A strategy sees the current iterate ``d_k`` and residual ``r_k = S(F(d_k)) − d_k`` (structure
response to the fluid load minus the iterate) and returns the next iterate. Strategies are
small stateful objects; ``reset()`` clears their history before a new solve.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..fluid.base import FloatArray


class Relaxation(Protocol):
    """A fixed-point update rule."""

    name: str

    def reset(self) -> None:
        """Forget the history (start of a new coupled solve)."""
        ...

    def update(self, d: FloatArray, r: FloatArray) -> FloatArray:
        """Next iterate from the iterate ``d`` and its residual ``r``; returns a new array."""
        ...


@dataclass
class ConstantRelaxation:
    """``d_{k+1} = d_k + ω r_k`` with a fixed ``0 < ω ≤ 1``."""

    omega: float = 0.5
    name: str = "constant"

    def __post_init__(self) -> None:
        if not 0 < self.omega <= 1:
            raise ValueError(f"relaxation must be in (0, 1], got {self.omega!r}")

    def reset(self) -> None:
        """Nothing to forget."""

    def update(self, d: FloatArray, r: FloatArray) -> FloatArray:
        """Under-relaxed step."""
        return d + self.omega * r


@dataclass
class AitkenRelaxation:
    """Aitken's dynamic relaxation (Irons–Tuck / Küttler–Wall form).

    ``ω_k = −ω_{k−1} · r_{k−1}·(r_k − r_{k−1}) / |r_k − r_{k−1}|²``, started from ``omega0`` and
    clipped to ``[−omega_max, omega_max]`` (a negative factor is legitimate for an oscillating
    fixed point map), then ``d_{k+1} = d_k + ω_k r_k``.
    """

    omega0: float = 0.5
    omega_max: float = 2.0
    name: str = "aitken"
    _omega: float = field(default=0.0, init=False, repr=False)
    _r_prev: FloatArray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not 0 < self.omega0 <= 1:
            raise ValueError(f"relaxation must be in (0, 1], got {self.omega0!r}")
        self.reset()

    def reset(self) -> None:
        """Start again from ``omega0``."""
        self._omega = self.omega0
        self._r_prev = None

    def update(self, d: FloatArray, r: FloatArray) -> FloatArray:
        """Aitken-relaxed step."""
        if self._r_prev is not None:
            dr = r - self._r_prev
            denom = float(dr @ dr)
            if denom > 0:
                omega = -self._omega * float(self._r_prev @ dr) / denom
                self._omega = float(np.clip(omega, -self.omega_max, self.omega_max))
        self._r_prev = r.copy()
        return d + self._omega * r


def make_relaxation(strategy: str, relaxation: float) -> Relaxation:
    """Build a strategy by name: ``"aitken"`` or ``"constant"``."""
    if strategy == "aitken":
        return AitkenRelaxation(omega0=relaxation)
    if strategy == "constant":
        return ConstantRelaxation(omega=relaxation)
    raise ValueError(f"coupling.strategy must be 'aitken' or 'constant', got {strategy!r}")
