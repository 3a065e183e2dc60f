"""Input checks shared by the channel-flow solvers (RNS/P, Navier–Stokes).

Each raises ``ValueError`` naming the argument and the allowed range.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .._types import FloatArray


def positive_float(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def nonnegative_float(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}") from None
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return v


def int_in(name: str, value: int, lo: int, hi: int) -> int:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | np.integer)
        or not (lo <= value <= hi)
    ):
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


def channel_walls(
    x_m: ArrayLike, y_lower_m: ArrayLike, y_upper_m: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    try:
        x = np.asarray(x_m, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("x_m must be a 1D array of numbers") from None
    if x.ndim != 1 or x.size < 2:
        raise ValueError(f"x_m must be a 1D array of at least 2 stations, got shape {x.shape}")
    walls = []
    for name, arr in (("y_lower_m", y_lower_m), ("y_upper_m", y_upper_m)):
        try:
            a = np.asarray(arr, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number or an array of numbers") from None
        if a.ndim == 0:
            a = np.full_like(x, float(a))
        if a.shape != x.shape:
            raise ValueError(
                f"{name} must be a scalar or have the shape of x_m {x.shape}, got {a.shape}"
            )
        walls.append(np.array(a))
    yl, yu = walls
    for name, a in (("x_m", x), ("y_lower_m", yl), ("y_upper_m", yu)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite everywhere")
    dx = np.diff(x)
    if np.any(dx <= 0.0):
        i = int(np.argmax(dx <= 0.0))
        raise ValueError(
            f"x_m must be strictly increasing (x_m[{i + 1}] = {x[i + 1]!r} <= x_m[{i}] = {x[i]!r})"
        )
    gap = yu - yl
    if np.any(gap <= 0.0):
        i = int(np.argmax(gap <= 0.0))
        raise ValueError(
            f"the gap y_upper_m - y_lower_m must be > 0 everywhere; at station {i} "
            f"(x = {x[i]!r} m) it is {gap[i]!r} m"
        )
    return np.array(x), yl, yu


def zero_crossings(x: FloatArray, s: FloatArray) -> tuple[float | None, float | None]:
    """First downward zero crossing of ``s`` (from > 0 to ≤ 0) and the next upward one."""
    neg = s <= 0.0
    down = np.flatnonzero(~neg[:-1] & neg[1:])
    if down.size == 0:
        return None, None
    i = int(down[0])
    x_sep = float(x[i] + (x[i + 1] - x[i]) * s[i] / (s[i] - s[i + 1]))
    up = np.flatnonzero(neg[i + 1 : -1] & ~neg[i + 2 :])
    if up.size == 0:
        return x_sep, None
    k = int(up[0]) + i + 1
    x_re = float(x[k] + (x[k + 1] - x[k]) * s[k] / (s[k] - s[k + 1]))
    return x_sep, x_re


def readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a
