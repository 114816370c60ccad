"""Input checks used once at public entry points; each raises InvalidInputError naming the argument."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from spotlight._typing import ImageU8
from spotlight.errors import InvalidInputError

__all__ = [
    "as_array",
    "as_rgb_image",
    "as_unit_vector",
    "check_config",
    "check_finite_number",
    "check_in_range",
    "check_positive",
]


def _describe(value: Any) -> str:
    if isinstance(value, np.ndarray):
        return f"array of shape {value.shape} and dtype {value.dtype}"
    return f"{type(value).__name__} {value!r}"[:120]


def as_array(
    name: str,
    value: Any,
    shape: Sequence[int | None],
    *,
    dtype: npt.DTypeLike = np.float64,
    finite: bool = True,
) -> npt.NDArray[Any]:
    """Convert ``value`` to an array of ``dtype`` and check its shape (``None`` = any size).

    Raises:
        InvalidInputError: Naming ``name`` if the value is not numeric, has the wrong shape,
            or (with ``finite``) holds NaN or inf.
    """
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name}: expected a numeric array of shape {_shape_str(shape)}, got {_describe(value)}",
            argument=name,
        ) from exc
    if arr.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)
    ):
        raise InvalidInputError(
            f"{name}: expected shape {_shape_str(shape)}, got {arr.shape}",
            argument=name,
            expected=_shape_str(shape),
            got=arr.shape,
        )
    if finite and np.issubdtype(arr.dtype, np.floating) and not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name}: must be finite, got NaN or inf", argument=name)
    return arr


def _shape_str(shape: Sequence[int | None]) -> str:
    return (
        "("
        + ", ".join("N" if s is None else str(s) for s in shape)
        + ("," if len(shape) == 1 else "")
        + ")"
    )


def as_rgb_image(
    name: str, image: Any, *, allow_gray: bool = True, allow_rgba: bool = True
) -> ImageU8:
    """Return ``image`` as a C-contiguous (H, W, 3) uint8 RGB array.

    Grayscale (H, W) or (H, W, 1) is replicated to three channels and RGBA drops alpha when allowed.

    Raises:
        InvalidInputError: If ``image`` is not a uint8 array of an accepted shape.
    """
    if not isinstance(image, np.ndarray):
        raise InvalidInputError(
            f"{name}: expected a numpy uint8 array, got {_describe(image)}", argument=name
        )
    if image.dtype != np.uint8:
        raise InvalidInputError(
            f"{name}: expected dtype uint8, got {image.dtype} (convert with np.clip(x, 0, 255).astype(np.uint8))",
            argument=name,
            expected="uint8",
            got=str(image.dtype),
        )
    if image.ndim == 2 and allow_gray:
        image = np.repeat(image[:, :, None], 3, axis=2)
    elif image.ndim == 3 and image.shape[2] == 1 and allow_gray:
        image = np.repeat(image, 3, axis=2)
    elif image.ndim == 3 and image.shape[2] == 4 and allow_rgba:
        image = image[:, :, :3]
    if image.ndim != 3 or image.shape[2] != 3:
        raise InvalidInputError(
            f"{name}: expected an (H, W, 3) RGB image, got shape {image.shape}",
            argument=name,
            expected="(H, W, 3)",
            got=image.shape,
        )
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise InvalidInputError(f"{name}: image is empty, shape {image.shape}", argument=name)
    return np.ascontiguousarray(image)


def as_unit_vector(
    name: str, value: Any, *, tol: float = 1e-6, normalise: bool = True
) -> npt.NDArray[np.float64]:
    """Return ``value`` as a finite (3,) float64 unit vector.

    Args:
        name: Argument name for error messages.
        value: Any 3-vector.
        tol: Allowed deviation of the norm from 1 when ``normalise`` is False.
        normalise: Rescale non-unit (but non-zero) vectors instead of rejecting them.

    Raises:
        InvalidInputError: For a wrong shape, non-finite values, a (near) zero vector, or a
            non-unit vector when ``normalise`` is False.
    """
    vec = as_array(name, value, (3,))
    norm = float(np.linalg.norm(vec))
    if norm < 1e-9:
        raise InvalidInputError(
            f"{name}: must be a non-zero vector, got {vec.tolist()}", argument=name
        )
    if not normalise and abs(norm - 1.0) > tol:
        raise InvalidInputError(
            f"{name}: must be a unit vector, got norm {norm:.6g}", argument=name
        )
    out: npt.NDArray[np.float64] = vec / norm
    return out


def check_finite_number(name: str, value: Any) -> float:
    """Return ``value`` as a finite float.

    Raises:
        InvalidInputError: If it is not a real number or is NaN/inf.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidInputError(f"{name}: expected a number, got {_describe(value)}", argument=name)
    out = float(value)
    if not np.isfinite(out):
        raise InvalidInputError(f"{name}: must be finite, got {out}", argument=name)
    return out


def check_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float that is > 0 (or >= 0 with ``allow_zero``).

    Raises:
        InvalidInputError: If the value is not a finite number of the right sign.
    """
    out = check_finite_number(name, value)
    if out < 0 or (out == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidInputError(f"{name}: must be {bound}, got {out}", argument=name)
    return out


def check_positive_int(name: str, value: Any) -> int:
    """Return ``value`` as an int >= 1 (a bool is not an integer here).

    Raises:
        InvalidInputError: If it is not a positive integer.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidInputError(f"{name}: must be a positive integer, got {value!r}", argument=name)
    return int(value)


def check_in_range(name: str, value: Any, low: float, high: float) -> float:
    """Return ``value`` as a float in the closed interval [low, high].

    Raises:
        InvalidInputError: If it is not a finite number in the interval.
    """
    out = check_finite_number(name, value)
    if not low <= out <= high:
        raise InvalidInputError(f"{name}: must be in [{low}, {high}], got {out}", argument=name)
    return out


_C = TypeVar("_C")


def check_config(value: Any, cls: type[_C], name: str = "config") -> _C:
    """Return ``value`` if it is a ``cls`` (an operator's pydantic config).

    Raises:
        InvalidInputError: Naming ``name`` if it is anything else (a dict, None, another config).
    """
    if not isinstance(value, cls):
        raise InvalidInputError(
            f"{name}: expected a {cls.__name__}, got {_describe(value)}",
            argument=name,
            expected=cls.__name__,
            got=type(value).__name__,
        )
    return value
