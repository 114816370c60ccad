"""Small pure functions the Pipeline composes: target selection, crops, stand-off poses."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from spotlight._checks import as_array, check_positive
from spotlight._typing import Vec3
from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics, Transform, look_at
from spotlight.robot import InteractionOutcome, Robot, SE2Pose
from spotlight.types import BBox, ElementPose, MotionPrimitive, RGBDFrame

__all__ = [
    "base_pose_candidates",
    "close_up_distance",
    "drive_near",
    "execute_all",
    "gaze_pose",
    "horizontal_fov",
    "metric_size",
    "nearest_index",
    "stand_off_pose",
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


def stand_off_pose(pose: ElementPose, *, distance: float, angle: float = 0.0) -> SE2Pose:
    """Base pose ``distance`` m from an element, ``angle`` rad off its normal (about +z), facing it.

    Raises:
        InvalidInputError: If the normal is (nearly) vertical, so "in front" has no direction.
    """
    d = check_positive("distance", distance)
    n_xy = pose.normal[:2]
    norm = float(np.linalg.norm(n_xy))
    if norm < 1e-3:
        raise InvalidInputError(
            "pose: normal is vertical; no stand-off direction on the floor", argument="pose"
        )
    c, s = math.cos(angle), math.sin(angle)
    n_xy = np.array([c * n_xy[0] - s * n_xy[1], s * n_xy[0] + c * n_xy[1]]) / norm
    x, y = pose.center[:2] + d * n_xy
    return SE2Pose(float(x), float(y), math.atan2(-n_xy[1], -n_xy[0]))


def base_pose_candidates(
    pose: ElementPose,
    *,
    distance: float,
    scales: Sequence[float] = (1.0, 0.8, 1.2, 0.6, 0.45, 0.33),
    angles: Sequence[float] = (0.0, 0.3, -0.3, 0.6, -0.6, 0.9, -0.9, 1.2, -1.2),
    min_distance: float = 0.45,
) -> list[SE2Pose]:
    """Base poses facing an element, best first, so a blocked spot (a bed in front of a switch) has alternatives.

    Distances are ``distance × scales`` (at least ``min_distance``), angles off the normal in
    radians; candidates are ordered by their relative distance change plus their angle.
    """
    d = check_positive("distance", distance)
    pairs = {(max(min_distance, d * k), a) for k in scales for a in angles}
    ranked = sorted(pairs, key=lambda p: (abs(p[0] - d) / d + abs(p[1]), p[1] < 0, p[0]))
    return [stand_off_pose(pose, distance=r, angle=a) for r, a in ranked]


def gaze_pose(base: SE2Pose, target: Any, *, height: float, forward: float) -> Transform:
    """``T_world_camera`` of a hand camera held ``forward`` m ahead of the base at ``height`` m, looking at ``target``."""
    c, s = math.cos(base.yaw), math.sin(base.yaw)
    eye = np.array([base.x + forward * c, base.y + forward * s, check_positive("height", height)])
    return look_at(eye, as_array("target", target, (3,)))


def execute_all(
    robot: Robot, primitives: Sequence[MotionPrimitive], at: ElementPose, *, timeout_s: float
) -> list[InteractionOutcome]:
    """Execute primitives in order and stop at the first failure; one outcome per attempt."""
    outcomes = []
    for primitive in primitives:
        outcome = robot.execute(primitive, at=at, timeout_s=timeout_s)
        outcomes.append(outcome)
        if not outcome.ok:
            break
    return outcomes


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


def drive_near(
    robot: Robot, pose: ElementPose, *, distance: float, timeout_s: float = 30.0
) -> tuple[InteractionOutcome, SE2Pose]:
    """Move the base to the first reachable of :func:`base_pose_candidates`.

    Returns:
        The outcome of the last move tried (``ok`` when one succeeded) and its base pose.
    """
    for base in base_pose_candidates(pose, distance=distance):
        outcome = robot.move_base(base, timeout_s=timeout_s)
        if outcome.ok:
            break
    return outcome, base
