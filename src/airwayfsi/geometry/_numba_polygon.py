"""Numba kernel of the pairwise nearest-segment search of :func:`~.polygon.closest_points`.

The same arithmetic as ``polygon._nearest_segments_pairwise`` (the NumPy path, which the tests
compare it with), one point at a time without the ``(k, m)`` temporaries: for each point, the
squared distance to every segment ``a_j + t·ab_j`` (``t`` clipped to [0, 1]), then the first
segment within round-off (1e-12 relative) of the smallest. A segment whose bounding box is
farther than the best distance so far (by more than 1e-9 relative, far above round-off) cannot
be that segment and is passed over; the search for each point starts from the last point's
segment. A coupled solve on an exact-geometry wall asks this of ~150 stations and a
~120-segment wall thousands of times (the collapse searches of the reproduction: 6,800
times).

Private; compiled for one explicit signature on first import and cached on disk like the RNS/P
kernels (:mod:`airwayfsi.kernels`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit, types

_F1 = types.float64[::1]
_I1 = types.int64[::1]
#: (px, py, ax, ay, abx, aby, ll, d2 scratch (m,), out (k,)) -> None
SIGNATURE = types.void(_F1, _F1, _F1, _F1, _F1, _F1, _F1, _F1, _I1)


def _compile(fn: Callable[..., Any]) -> Any:
    """``njit`` for :data:`SIGNATURE`, cached on disk when numba finds a writable location."""
    try:
        return njit(SIGNATURE, cache=True)(fn)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return njit(SIGNATURE)(fn)


@njit(inline="always")
def _pair(px: float, py: float, ax: float, ay: float, abx: float, aby: float,
          ll: float) -> float:
    """The squared distance from a point to the segment ``a + t·ab``, as the NumPy path
    computes it (inlined into the kernel, in this file: numba's cache sees its changes)."""
    dx = px - ax
    dy = py - ay
    t = (dx * abx + dy * aby) / ll
    t = min(max(t, 0.0), 1.0)
    rx = dx - t * abx
    ry = dy - t * aby
    return rx * rx + ry * ry


def _nearest(px: np.ndarray, py: np.ndarray, ax: np.ndarray, ay: np.ndarray,
             abx: np.ndarray, aby: np.ndarray, ll: np.ndarray, d2: np.ndarray,
             out: np.ndarray) -> None:
    m = ax.size
    if m == 0:
        return
    lo_x = np.minimum(ax, ax + abx)
    hi_x = np.maximum(ax, ax + abx)
    lo_y = np.minimum(ay, ay + aby)
    hi_y = np.maximum(ay, ay + aby)
    start = 0
    for i in range(px.size):
        # the last point's segment first: a near bound, so that most segments are passed
        # over on their bounding box (a lower bound of the distance, no division)
        best = _pair(px[i], py[i], ax[start], ay[start], abx[start], aby[start], ll[start])
        skip = best * (1.0 + 1e-9)
        for j in range(m):
            bx = max(lo_x[j] - px[i], 0.0, px[i] - hi_x[j])
            by = max(lo_y[j] - py[i], 0.0, py[i] - hi_y[j])
            if bx * bx + by * by > skip:  # farther than the best by more than round-off
                d2[j] = np.inf
                continue
            d = _pair(px[i], py[i], ax[j], ay[j], abx[j], aby[j], ll[j])
            d2[j] = d
            if d < best:
                best = d
                skip = best * (1.0 + 1e-9)
        limit = best * (1.0 + 1e-12)
        out[i] = 0
        for j in range(m):
            if d2[j] <= limit:
                out[i] = j
                break
        start = out[i]


nearest = _compile(_nearest)
