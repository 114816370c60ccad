"""RGB-D frames of a swing door and of a drawer with their handles, and their true motion.

The door leaf or drawer front is a slab standing proud of a wall facing world +x (see
:mod:`spotlight.testing._raycast`); the handle stands on its face. The truth is the motion
primitive that opens it: for a door a ``ROTATION`` about the hinge, oriented so that a positive
angle swings the leaf towards the camera (the leaf is pulled open); for a drawer a
``TRANSLATION`` along the front's outward normal through the handle's centre.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from spotlight._checks import check_in_range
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
from spotlight.types import BBox, MotionPrimitive, MotionType, RGBDFrame

__all__ = ["HandleShape", "door_frame", "drawer_frame"]

#: ``lever``: a horizontal bar on a short post; ``bar``: a vertical pull bar; ``knob``: a round
#: knob; ``pull``: a wide, flat drawer pull.
HandleShape = Literal["lever", "bar", "knob", "pull"]

_LEAF_THICKNESS_M = 0.03  # how far the leaf or front stands proud of the wall
_HANDLE_INSET_M = 0.09  # a door handle's centre from the leaf's free edge
_UP = np.array([0.0, 0.0, 1.0])


def _handle(shape: str, x: float, y: float) -> Box:
    """The handle box centred at ``(x, y)`` on the leaf's face."""
    sizes = {  # half width, half height, protrusion
        "lever": (0.06, 0.01, 0.06),
        "bar": (0.012, 0.15, 0.05),
        "knob": (0.03, 0.03, 0.06),
        "pull": (0.08, 0.012, 0.035),
    }
    if shape not in sizes:
        raise InvalidInputError(
            f"handle: expected one of {list(sizes)}, got {shape!r}", argument="handle"
        )
    half_w, half_h, protrusion = sizes[shape]
    return Box(half_w, half_h, protrusion, shape == "knob", x, y, _LEAF_THICKNESS_M)


def _frame_of(
    front: Box,
    handle: Box,
    *,
    distance_m: float,
    angle_deg: float,
    depth: str,
    image_size: tuple[int, int],
    hfov_deg: float,
    seed: int,
) -> tuple[RGBDFrame, BBox, BBox]:
    model = check_depth_model(depth)
    width, height = check_image_size(image_size)
    K = CameraIntrinsics.from_fov(width, height, hfov_deg=hfov_deg)
    T_world_camera = camera_facing(distance_m, angle_deg, to_world(front.face_centre))
    boxes = [front, handle]
    rng = np.random.default_rng(check_seed(seed))
    frame = render(boxes, T_world_camera, K, model, rng)
    return frame, image_box(front, T_world_camera, K), image_box(handle, T_world_camera, K)


def door_frame(
    *,
    width_m: float = 0.8,
    height_m: float = 2.0,
    hinge: Literal["left", "right"] = "left",
    handle: HandleShape = "lever",
    distance_m: float = 2.2,
    angle_deg: float = 0.0,
    depth: DepthModel = "noisy",
    image_size: tuple[int, int] = (640, 480),
    hfov_deg: float = 70.0,
    seed: int = 0,
) -> tuple[RGBDFrame, MotionPrimitive, BBox, BBox]:
    """A swing door seen from the front, with its true hinge and the leaf's and handle's boxes.

    Args:
        width_m: Leaf width, metres (0.3–1.5).
        height_m: Leaf height, metres (0.5–2.5); the leaf's bottom is at the floor.
        hinge: Which edge carries the hinge, as the camera sees it.
        handle: The handle's shape (:data:`HandleShape`), 1.0 m above the floor near the free edge.
        distance_m: Camera to the leaf's centre, metres.
        angle_deg: View angle off the leaf's normal, degrees (a yaw about world +z).
        depth: The depth sensor (:data:`~spotlight.testing.DepthModel`).
        image_size: (width, height) of the image, pixels.
        hfov_deg: Horizontal field of view, degrees.
        seed: Seeds the sensor noise; the same arguments give the same bytes.

    Returns:
        ``(frame, hinge, leaf_box, handle_box)``: ``hinge`` is a ``ROTATION`` primitive whose
        axis (±z) opens the door towards the camera for a positive angle and whose origin lies on
        the hinge line at the leaf's face (world frame).

    Raises:
        InvalidInputError: Naming the argument for impossible values.
    """
    if hinge not in ("left", "right"):
        raise InvalidInputError(
            f"hinge: expected 'left' or 'right', got {hinge!r}", argument="hinge"
        )
    w = check_in_range("width_m", width_m, 0.3, 1.5)
    h = check_in_range("height_m", height_m, 0.5, 2.5)
    floor = -float(to_world(np.zeros(3))[2])  # the wall frame's y of the floor
    leaf = Box(w / 2, h / 2, _LEAF_THICKNESS_M, y=floor + h / 2)
    side = -1.0 if hinge == "left" else 1.0
    knob = _handle(handle, -side * (w / 2 - _HANDLE_INSET_M), floor + 1.0)
    frame, leaf_box, handle_box = _frame_of(
        leaf,
        knob,
        distance_m=distance_m,
        angle_deg=angle_deg,
        depth=depth,
        image_size=image_size,
        hfov_deg=hfov_deg,
        seed=seed,
    )
    hinge_point = to_world(np.array([side * w / 2, leaf.y, _LEAF_THICKNESS_M]))
    lever = to_world(knob.face_centre) - hinge_point
    axis = _UP if np.dot(np.cross(_UP, lever), WALL_NORMAL) > 0 else -_UP
    truth = MotionPrimitive(MotionType.ROTATION, axis.copy(), hinge_point, label="hinge")
    return frame, truth, leaf_box, handle_box


def drawer_frame(
    *,
    width_m: float = 0.6,
    height_m: float = 0.2,
    sill_m: float = 0.6,
    handle: HandleShape = "pull",
    distance_m: float = 1.0,
    angle_deg: float = 0.0,
    depth: DepthModel = "noisy",
    image_size: tuple[int, int] = (640, 480),
    hfov_deg: float = 70.0,
    seed: int = 0,
) -> tuple[RGBDFrame, MotionPrimitive, BBox, BBox]:
    """A drawer front with a centred handle, its true pull and the front's and handle's boxes.

    Args:
        width_m: Front width, metres (0.2–1.5).
        height_m: Front height, metres (0.08–0.8).
        sill_m: Height of the front's bottom edge above the floor, metres (0–2).
        handle: The handle's shape (:data:`HandleShape`).
        distance_m: Camera to the front's centre, metres.
        angle_deg: View angle off the front's normal, degrees.
        depth: The depth sensor (:data:`~spotlight.testing.DepthModel`).
        image_size: (width, height) of the image, pixels.
        hfov_deg: Horizontal field of view, degrees.
        seed: Seeds the sensor noise.

    Returns:
        ``(frame, pull, front_box, handle_box)``: ``pull`` is a ``TRANSLATION`` along the
        front's outward normal through the handle's face centre (world frame).

    Raises:
        InvalidInputError: Naming the argument for impossible values.
    """
    w = check_in_range("width_m", width_m, 0.2, 1.5)
    h = check_in_range("height_m", height_m, 0.08, 0.8)
    sill = check_in_range("sill_m", sill_m, 0.0, 2.0)
    floor = -float(to_world(np.zeros(3))[2])
    front = Box(w / 2, h / 2, _LEAF_THICKNESS_M, y=floor + sill + h / 2)
    pull = _handle(handle, 0.0, front.y)
    frame, front_box, handle_box = _frame_of(
        front,
        pull,
        distance_m=distance_m,
        angle_deg=angle_deg,
        depth=depth,
        image_size=image_size,
        hfov_deg=hfov_deg,
        seed=seed,
    )
    truth = MotionPrimitive(
        MotionType.TRANSLATION, WALL_NORMAL.copy(), to_world(pull.face_centre), label="pull"
    )
    return frame, truth, front_box, handle_box
