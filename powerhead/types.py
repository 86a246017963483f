"""Array types shared by every layer: float arrays of any shape, in SI units unless named."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: A float64 array; the docstring of each function gives its shape, e.g. (N,) or (N, 3).
FloatArray = NDArray[np.float64]
