"""Array type aliases shared by every layer (no dependencies)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: A float64 array; docstrings give its shape and unit.
FloatArray = NDArray[np.float64]
