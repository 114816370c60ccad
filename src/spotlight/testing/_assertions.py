"""Assertions with tolerances in metres, degrees, pixels and IoU that say what differs.

A failure names each quantity that is off, by how much, against which tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from spotlight._checks import check_positive
from spotlight.types import BBox, ElementPose, MotionPrimitive

__all__ = ["assert_boxes_close", "assert_pose_close", "assert_primitives_equal"]


def _fail_if(problems: list[str], what: str, actual: object, expected: object) -> None:
    """Raise one AssertionError listing ``problems`` (if any) with both values."""
    if problems:
        raise AssertionError(
            f"{what} differ: "
            + "; ".join(problems)
            + f"\n  actual:   {actual}\n  expected: {expected}"
        )


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    cos = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def assert_pose_close(
    actual: ElementPose,
    expected: ElementPose,
    *,
    center_m: float = 0.005,
    angle_deg: float = 2.0,
) -> None:
    """Assert that two element poses agree within ``center_m`` metres and ``angle_deg`` degrees.

    Raises:
        AssertionError: Saying which of the two is off, by how much, against which tolerance.

    Examples:
        >>> p = ElementPose(np.zeros(3), np.array([1.0, 0, 0]))
        >>> assert_pose_close(p, ElementPose(np.array([0.001, 0, 0]), np.array([1.0, 0.01, 0])))
    """
    tol_c, tol_a = check_positive("center_m", center_m), check_positive("angle_deg", angle_deg)
    off_c = actual.distance_to(expected)
    off_a = math.degrees(actual.angle_to(expected))
    problems = []
    if not off_c <= tol_c:
        problems.append(f"centre off by {off_c * 1e3:.2f} mm (tolerance {tol_c * 1e3:g} mm)")
    if not off_a <= tol_a:
        problems.append(f"normal off by {off_a:.2f}° (tolerance {tol_a:g}°)")
    _fail_if(problems, "poses", actual, expected)


def assert_boxes_close(
    actual: BBox,
    expected: BBox,
    *,
    px: float | None = 2.0,
    iou: float | None = None,
) -> None:
    """Assert that two boxes agree: every edge within ``px`` pixels and/or IoU ≥ ``iou``.

    Pass ``px=None`` to check the IoU only.

    Raises:
        AssertionError: Naming each edge that is off (and by how many pixels) or the IoU.
    """
    problems = []
    if px is not None:
        tol = check_positive("px", px, allow_zero=True)
        for edge in ("x1", "y1", "x2", "y2"):
            off = getattr(actual, edge) - getattr(expected, edge)
            if not abs(off) <= tol:
                problems.append(f"{edge} off by {off:+.2f} px (tolerance {tol:g} px)")
    if iou is not None:
        need = check_positive("iou", iou)
        got = actual.iou(expected)
        if not got >= need:
            problems.append(f"IoU {got:.3f} < {need:g}")
    _fail_if(problems, "boxes", actual, expected)


def assert_primitives_equal(
    actual: Sequence[MotionPrimitive],
    expected: Sequence[MotionPrimitive],
    *,
    origin_m: float = 1e-6,
    angle_deg: float = 1e-4,
    check_labels: bool = True,
) -> None:
    """Assert that two motion-primitive sequences match, item by item.

    Each pair needs the same type (and label), axes within ``angle_deg`` degrees and origins
    within ``origin_m`` metres.

    Raises:
        AssertionError: Naming the first index and field that differ.
    """
    tol_o, tol_a = check_positive("origin_m", origin_m), check_positive("angle_deg", angle_deg)
    actual, expected = list(actual), list(expected)
    if len(actual) != len(expected):
        raise AssertionError(f"primitives differ: {len(actual)} against {len(expected)} expected")
    for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
        problems = []
        if a.type is not e.type:
            problems.append(f"type {a.type.value!r} != {e.type.value!r}")
        if check_labels and a.label != e.label:
            problems.append(f"label {a.label!r} != {e.label!r}")
        off_a = _angle_deg(a.axis, e.axis)
        if not off_a <= tol_a:
            problems.append(f"axis off by {off_a:.4g}° (tolerance {tol_a:g}°)")
        off_o = float(np.linalg.norm(a.origin - e.origin))
        if not off_o <= tol_o:
            problems.append(f"origin off by {off_o * 1e3:.3g} mm (tolerance {tol_o * 1e3:g} mm)")
        if problems:
            raise AssertionError(f"primitive {i} differs: " + "; ".join(problems))
