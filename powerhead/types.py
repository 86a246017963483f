"""Array types shared by every layer: float arrays of any shape, in SI units unless named."""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

#: The unit of a margin: m (lengths, distances), rad (angles), m/s and m/s² (leg rates). Each
#: table of margins declares its rows' units beside their names.
Unit = Literal["m", "rad", "m/s", "m/s2"]

#: A float64 array; the docstring of each function gives its shape, e.g. (N,) or (N, 3).
FloatArray = NDArray[np.float64]
