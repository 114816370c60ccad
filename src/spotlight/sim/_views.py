"""Camera poses around elements: frontal views and random views for datasets and tests."""

from __future__ import annotations

from typing import Any

import numpy as np

from spotlight._checks import check_finite_number, check_positive
from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform, look_at, orthonormal_basis, rotation_about_axis
from spotlight.sim._models import World

__all__ = ["look_at_element", "random_camera_pose"]


def look_at_element(
    world: World,
    element_id: str,
    *,
    distance: float = 0.6,
    yaw_deg: float = 0.0,
    pitch_deg: float = 0.0,
    offset: Any = (0.0, 0.0, 0.0),
) -> Transform:
    """``T_world_camera`` of a camera looking at an element's centre from ``distance`` metres.

    Args:
        world: The world.
        element_id: Element to look at.
        distance: Metres from the element centre along the viewing direction.
        yaw_deg: Rotation of the viewpoint about the vertical through the element (degrees).
        pitch_deg: Elevation of the viewpoint above the element's normal (degrees).
        offset: (3,) world offset added to the looked-at point.

    Raises:
        InvalidInputError: For an unknown element or a non-positive distance.
    """
    e = world.element(element_id)
    dist = check_positive("distance", distance)
    n = np.asarray(e.normal, np.float64)
    lat, _, n = orthonormal_basis(n)
    d = rotation_about_axis(np.array([0.0, 0.0, 1.0]), np.deg2rad(yaw_deg)) @ (
        rotation_about_axis(lat, -np.deg2rad(pitch_deg)) @ n
    )
    target = np.asarray(e.center) + np.asarray(offset, np.float64)
    return look_at(target + dist * d, target)


def random_camera_pose(
    center: Any,
    normal: Any,
    rng: np.random.Generator,
    *,
    distance: tuple[float, float] = (0.3, 3.0),
    max_angle_deg: float = 60.0,
    roll_deg: float = 8.0,
    aim_jitter: float = 0.3,
    min_height: float | None = None,
) -> Transform:
    """A random camera in front of a surface point, looking roughly at it.

    Args:
        center: (3,) world point.
        normal: (3,) outward normal at ``center``.
        rng: Random generator.
        distance: (min, max) viewing distance, metres (log-uniform).
        max_angle_deg: Largest angle between the viewing direction and the normal.
        roll_deg: Standard deviation of the camera roll, degrees.
        aim_jitter: Aim point jitter as a fraction of the distance × tan(half fov).
        min_height: Lowest world z of the camera, metres (a lower draw is lifted to it, which
            keeps the camera above the floor); ``None``: no limit.

    Returns:
        ``T_world_camera`` (OpenCV camera frame).

    Raises:
        InvalidInputError: For a bad ``rng``, ``distance`` or ``min_height``.
    """
    if not isinstance(rng, np.random.Generator):
        raise InvalidInputError("rng: expected a numpy.random.Generator", argument="rng")
    lo, hi = distance
    if not 0 < lo <= hi:
        raise InvalidInputError(
            f"distance: need 0 < min <= max, got {distance}", argument="distance"
        )
    floor = None if min_height is None else check_finite_number("min_height", min_height)
    c = np.asarray(center, np.float64)
    lat, ver, n = orthonormal_basis(normal)
    dist = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    ang = np.deg2rad(max_angle_deg) * np.sqrt(rng.uniform(0, 1))
    phi = rng.uniform(0, 2 * np.pi)
    d = np.cos(ang) * n + np.sin(ang) * (np.cos(phi) * lat + 0.6 * np.sin(phi) * ver)
    d /= np.linalg.norm(d)
    eye = c + dist * d
    if floor is not None and eye[2] < floor:
        eye[2] = floor
    jitter = aim_jitter * dist * 0.5 * rng.uniform(-1, 1, 2)
    target = c + jitter[0] * lat + jitter[1] * ver
    T = look_at(eye, target).matrix.copy()
    roll = rotation_about_axis(np.array([0.0, 0.0, 1.0]), np.deg2rad(rng.normal(0, roll_deg)))
    T[:3, :3] = T[:3, :3] @ roll
    return Transform(T, "world", "camera")
