"""RGB-D frames and point clouds of a switch plate on a wall, ray-cast analytically, with truth.

The scene: a wall facing world +x, and a rectangular plate (or a round knob) on it that stands
``protrusion_m`` proud. The camera looks at the plate's face from ``distance_m`` at ``angle_deg``
off the wall normal (a yaw about world +z). The true pose is the centre of the plate's face and
the wall's outward normal, in the world frame.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from spotlight._checks import check_in_range, check_positive
from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics
from spotlight.testing._raycast import (
    WALL_NORMAL,
    Box,
    DepthModel,
    camera_facing,
    check_depth_model,
    check_image_size,
    check_seed,
    image_box,
    render,
    to_world,
)
from spotlight.types import BBox, ElementPose, RGBDFrame

__all__ = ["DepthModel", "plane_points", "plate_points", "rgbd_frame"]


def _plate(plate_size_m: tuple[float, float], protrusion_m: float, shape: str) -> Box:
    if shape not in ("plate", "knob"):
        raise InvalidInputError(
            f"shape: expected 'plate' or 'knob', got {shape!r}", argument="shape"
        )
    if not isinstance(plate_size_m, tuple) or len(plate_size_m) != 2:
        raise InvalidInputError(
            f"plate_size_m: expected (width, height) in metres, got {plate_size_m!r}",
            argument="plate_size_m",
        )
    w, h = (check_in_range("plate_size_m", v, 0.005, 1.0) for v in plate_size_m)
    protrusion = check_in_range("protrusion_m", protrusion_m, 0.0, 0.2)
    return Box(w / 2, h / 2, protrusion, round=shape == "knob")


def rgbd_frame(
    *,
    distance_m: float = 0.5,
    angle_deg: float = 0.0,
    protrusion_m: float = 0.01,
    plate_size_m: tuple[float, float] = (0.08, 0.12),
    shape: Literal["plate", "knob"] = "plate",
    depth: DepthModel = "noisy",
    image_size: tuple[int, int] = (640, 480),
    hfov_deg: float = 60.0,
    seed: int = 0,
) -> tuple[RGBDFrame, ElementPose, BBox]:
    """A registered RGB-D frame of a switch plate on a wall, its true pose and its image box.

    Args:
        distance_m: Camera to the plate's face centre, metres (0.05–20).
        angle_deg: View angle off the wall normal, degrees (−80–80; a yaw about world +z).
        protrusion_m: How far the plate stands proud of the wall, metres (0–0.2).
        plate_size_m: (width, height) of the plate, metres; a knob's diameter is the width.
        shape: ``"plate"`` (a box) or ``"knob"`` (a cylinder).
        depth: The depth sensor: see :data:`DepthModel`.
        image_size: (width, height) of the colour image, pixels.
        hfov_deg: Horizontal field of view, degrees.
        seed: Seeds the image and depth noise; the same arguments give the same bytes.

    Returns:
        ``(frame, pose, box)``: the frame (depth in metres, 0 = missing; ``T_world_camera`` set),
        the true :class:`~spotlight.types.ElementPose` (face centre, outward normal; world
        frame) and the plate's tight :class:`~spotlight.types.BBox` in pixels.

    Raises:
        InvalidInputError: Naming the argument for impossible values (negative sizes, an unknown
            depth model, a plate outside the image).

    Examples:
        >>> frame, pose, box = rgbd_frame(distance_m=0.4, angle_deg=30, depth="spot")
        >>> frame.depth.shape
        (480, 640)
    """
    model = check_depth_model(depth)
    width, height = check_image_size(image_size)
    K = CameraIntrinsics.from_fov(width, height, hfov_deg=hfov_deg)
    plate = _plate(plate_size_m, protrusion_m, shape)
    face_centre = to_world(plate.face_centre)
    T_world_camera = camera_facing(distance_m, angle_deg, face_centre)
    box = image_box(plate, T_world_camera, K)
    frame = render([plate], T_world_camera, K, model, np.random.default_rng(check_seed(seed)))
    return frame, ElementPose(face_centre, WALL_NORMAL.copy()), box


def plane_points(
    n: int = 1000,
    *,
    extent_m: float = 0.2,
    noise_m: float = 0.001,
    outlier_fraction: float = 0.0,
    seed: int = 0,
) -> tuple[np.ndarray, ElementPose]:
    """(n, 3) points on a square patch of the wall (world frame, metres) and the plane's truth.

    ``outlier_fraction`` of the points are spread uniformly in a cube of side ``extent_m`` in
    front of the wall; the rest have Gaussian noise ``noise_m`` along the normal.
    """
    return _patch_points(n, extent_m, noise_m, outlier_fraction, seed, plate=None)


def plate_points(
    n: int = 1000,
    *,
    protrusion_m: float = 0.01,
    plate_size_m: tuple[float, float] = (0.08, 0.12),
    extent_m: float = 0.2,
    noise_m: float = 0.001,
    outlier_fraction: float = 0.0,
    seed: int = 0,
) -> tuple[np.ndarray, ElementPose]:
    """Like :func:`plane_points` with a plate standing ``protrusion_m`` proud in the middle.

    Points inside the plate's outline lie on its face. The truth is the face centre and the
    wall normal.
    """
    plate = _plate(plate_size_m, protrusion_m, "plate")
    return _patch_points(n, extent_m, noise_m, outlier_fraction, seed, plate=plate)


def _patch_points(
    n: int,
    extent_m: float,
    noise_m: float,
    outlier_fraction: float,
    seed: int,
    *,
    plate: Box | None,
) -> tuple[np.ndarray, ElementPose]:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 3:
        raise InvalidInputError(f"n: expected an integer >= 3, got {n!r}", argument="n")
    extent = check_positive("extent_m", extent_m)
    noise = check_positive("noise_m", noise_m, allow_zero=True)
    outliers = check_in_range("outlier_fraction", outlier_fraction, 0.0, 1.0)
    rng = np.random.default_rng(check_seed(seed))
    local = rng.uniform(-extent / 2, extent / 2, (n, 3))
    local[:, 2] = rng.normal(0.0, 1.0, n) * noise
    height = 0.0
    if plate is not None:
        height = plate.protrusion
        local[plate._inside(local[:, 0], local[:, 1]), 2] += height
    n_out = round(outliers * n)
    local[:n_out] = rng.uniform([-extent / 2] * 2 + [0.0], [extent / 2] * 3, (n_out, 3))
    return to_world(local), ElementPose(to_world(np.array([0.0, 0.0, height])), WALL_NORMAL.copy())
