"""Small pure functions the Pipeline composes: target selection, image-to-metric sizes, borders."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from spotlight._checks import as_array, check_positive
from spotlight._typing import Vec3
from spotlight.geometry import CameraIntrinsics
from spotlight.types import BBox, ElementPose, RGBDFrame

__all__ = [
    "close_up_distance",
    "horizontal_fov",
    "metric_size",
    "nearest_index",
    "target_point",
    "touches_border",
]


def target_point(target: Any) -> Vec3:
    """World point of a target given as an ``ElementPose``, an object with ``.pose``, or a (3,) point.

    Raises:
        InvalidInputError: If ``target`` is none of these.
    """
    if isinstance(target, ElementPose):
        return target.center
    pose = getattr(target, "pose", None)
    if isinstance(pose, ElementPose):
        return pose.center
    return as_array("target", target, (3,))


def nearest_index(points: Sequence[Vec3], point: Vec3, *, radius: float) -> int | None:
    """Index of the point nearest ``point`` within ``radius`` metres, or ``None`` if there is none."""
    if not points:
        return None
    d = np.linalg.norm(np.asarray(points, dtype=np.float64) - point, axis=1)
    i = int(np.argmin(d))
    return i if d[i] <= radius else None


def metric_size(frame: RGBDFrame, bbox: BBox, center_world: Any) -> float:
    """Larger side of ``bbox`` in metres at the depth of ``center_world`` (3,) in ``frame``'s camera."""
    z = float(frame.T_world_camera.inverse().apply(as_array("center_world", center_world, (3,)))[2])
    K = frame.intrinsics
    return float(max(bbox.width / K.fx, bbox.height / K.fy) * max(z, 0.0))


def horizontal_fov(intrinsics: CameraIntrinsics) -> float:
    """Horizontal field of view of a pinhole camera, radians."""
    return 2.0 * math.atan(intrinsics.width / (2.0 * intrinsics.fx))


def close_up_distance(size: float, fov: float, *, fill: float, minimum: float) -> float:
    """Camera distance at which an element ``size`` m wide spans ``fill`` of a ``fov``-rad view; at least ``minimum``."""
    check_positive("fill", fill)
    view_width = fill * 2.0 * math.tan(check_positive("fov", fov) / 2.0)
    return max(
        check_positive("minimum", minimum),
        check_positive("size", size, allow_zero=True) / view_width,
    )


def touches_border(bbox: BBox, shape: tuple[int, int], *, margin: float = 2.0) -> bool:
    """Whether ``bbox`` comes within ``margin`` px of the border of an image of ``shape`` (H, W): it may be cut."""
    H, W = shape
    return (
        bbox.x1 <= margin
        or bbox.y1 <= margin
        or bbox.x2 >= W - 1 - margin
        or bbox.y2 >= H - 1 - margin
    )
