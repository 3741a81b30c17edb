"""Array type aliases shared by every module (one definition, imported everywhere)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
"""A float64 array (metres, radians, seconds: the unit is in the variable's name)."""

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]
