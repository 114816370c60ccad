"""Array type aliases; the shape lives in the comment and the docstrings."""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt

__all__ = [
    "BoolArray",
    "DepthF32",
    "FloatArray",
    "ImageU8",
    "Mat3",
    "Mat4",
    "PointsF64",
    "Vec3",
]

ImageU8: TypeAlias = npt.NDArray[np.uint8]  # (H, W, 3) RGB
DepthF32: TypeAlias = npt.NDArray[np.float32]  # (H, W) metres; 0 or NaN = no measurement
PointsF64: TypeAlias = npt.NDArray[np.float64]  # (N, 3)
Vec3: TypeAlias = npt.NDArray[np.float64]  # (3,)
Mat3: TypeAlias = npt.NDArray[np.float64]  # (3, 3), e.g. K or R
Mat4: TypeAlias = npt.NDArray[np.float64]  # (4, 4) homogeneous
BoolArray: TypeAlias = npt.NDArray[np.bool_]  # masks
FloatArray: TypeAlias = npt.NDArray[np.float64]  # any shape
