"""Array type aliases shared by every module (one home for each).

``FloatArray`` is any float64 NumPy array; shapes and units are given where it is used
(``(N, 6)`` joints [rad], ``(4, 4)`` transforms).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["BoolArray", "FloatArray", "IntArray"]

#: float64 array of any shape.
FloatArray = NDArray[np.float64]
#: int64 array of any shape.
IntArray = NDArray[np.int64]
#: boolean array of any shape.
BoolArray = NDArray[np.bool_]
