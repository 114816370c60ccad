"""Doors and drawers in the simulator: front boxes, their true articulation, scene-graph glue.

Executing an opening (the grasp dragging a front) is physics, in ``_physics``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from spotlight._checks import check_finite_number
from spotlight._typing import Vec3
from spotlight.articulated import (
    Articulation,
    ArticulationKind,
    ArticulationQuality,
    HandleAxis,
    gripper_roll,
)
from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics, Transform, as_transform, orthonormal_basis
from spotlight.scene_graph import SceneGraph, SceneNode
from spotlight.sim._models import HandleElement, SwingDoor, World
from spotlight.sim._physics import articulation_of
from spotlight.types import BBox, MotionPrimitive, MotionType

__all__ = [
    "front_bbox",
    "front_corners",
    "true_articulation",
    "update_articulated_node",
]


def front_corners(world: World, articulation_id: str) -> np.ndarray:
    """(4, 3) world corners of a door leaf's or drawer front's outer face, in its current state.

    Order: (bottom, top) at one side, then (bottom, top) at the other (door: hinge side first).

    Raises:
        InvalidInputError: For an id that is neither a door nor a drawer of ``world``.
    """
    art = articulation_of(world, articulation_id)
    if isinstance(art, SwingDoor):
        along, _, ax = art.leaf_frame()
        o = np.asarray(art.hinge_origin, np.float64)
        return np.array(
            [o + a * art.width * along + b * art.height * ax for a in (0, 1) for b in (0, 1)]
        )
    lat, ver, _ = orthonormal_basis(art.axis)
    c = art.front_center()
    w, h = art.front_size
    return np.array([c + a * w / 2 * lat + b * h / 2 * ver for a in (-1, 1) for b in (-1, 1)])


def front_bbox(
    world: World,
    articulation_id: str,
    T_world_camera: Transform | Any,
    intrinsics: CameraIntrinsics,
) -> BBox | None:
    """Ground-truth image box of a door leaf / drawer front (the projection of its corners).

    The renderer's :class:`~spotlight.sim.ElementTruth` covers handles only; this is the box a
    door/drawer detector should give. It ignores occlusion and is clipped to the image.

    Returns:
        The box in continuous pixel coordinates, or ``None`` when a corner is behind the camera
        or the box misses the image.
    """
    T = as_transform(T_world_camera, "T_world_camera")
    if not isinstance(intrinsics, CameraIntrinsics):
        raise InvalidInputError("intrinsics: expected a CameraIntrinsics", argument="intrinsics")
    uv = intrinsics.project(T.inverse().apply(front_corners(world, articulation_id)))
    if not np.all(np.isfinite(uv)):
        return None
    x1 = max(float(uv[:, 0].min()), -0.5)
    y1 = max(float(uv[:, 1].min()), -0.5)
    x2 = min(float(uv[:, 0].max()), intrinsics.width - 0.5)
    y2 = min(float(uv[:, 1].max()), intrinsics.height - 0.5)
    if x2 <= x1 or y2 <= y1:
        return None
    return BBox(x1, y1, x2, y2)


def _unit(v: Any) -> Vec3:
    a = np.asarray(v, np.float64)
    out: Vec3 = a / np.linalg.norm(a)
    return out


def true_articulation(world: World, articulation_id: str) -> Articulation:
    """The ground-truth :class:`~spotlight.articulated.Articulation` of a door or drawer, as it is now.

    Same conventions as :func:`spotlight.articulated.estimate_articulation`: a door's axis is
    oriented so that a positive rotation opens it and its origin is the foot of the handle centre
    on the hinge; a drawer's axis is its pull direction through the handle centre.

    Raises:
        InvalidInputError: For an id that is neither a door nor a drawer of ``world``.
    """
    art = articulation_of(world, articulation_id)
    h = world.element(art.handle_id)
    if not isinstance(h, HandleElement):  # pragma: no cover - worlds validate handle ids
        raise InvalidInputError(f"{articulation_id!r} has no handle", argument="articulation_id")
    center = np.asarray(h.center, np.float64)
    bar = _unit(h.axis)
    up = np.array([0.0, 0.0, 1.0])
    if bar @ up < 0 or (abs(bar @ up) < 1e-6 and bar[np.argmax(np.abs(bar))] < 0):
        bar = -bar
    handle = HandleAxis(bar, float(h.length), 2 * float(h.bar_radius), False)
    roll = gripper_roll(bar, up)
    corners = front_corners(world, articulation_id)
    mid = corners.mean(axis=0)
    width = float(np.linalg.norm(corners[2] - corners[0]))
    side = _unit(corners[2] - corners[0])
    ecc = float((center - mid) @ side) / width
    quality = ArticulationQuality(1.0, 0, 0, ecc)
    normal = _unit(h.normal)
    if isinstance(art, SwingDoor):
        axis = _unit(art.hinge_axis) * art.opening_sign
        o = np.asarray(art.hinge_origin, np.float64)
        foot = o + ((center - o) @ axis) * axis
        prim = MotionPrimitive(MotionType.ROTATION, axis, foot, label="door swing")
        lever = float(np.linalg.norm(center - foot))
        direction = 1 if axis @ up >= 0 else -1
        return Articulation(
            ArticulationKind.DOOR, prim, center, normal, lever, direction, handle, roll, quality
        )
    prim = MotionPrimitive(MotionType.TRANSLATION, _unit(art.axis), center, label="drawer pull")
    return Articulation(
        ArticulationKind.DRAWER, prim, center, normal, 0.0, 1, handle, roll, quality
    )


def update_articulated_node(
    graph: SceneGraph,
    node_id: str,
    *,
    state: float,
    articulation: Articulation | None = None,
) -> SceneNode:
    """Give a door/drawer node its opening ``state`` and (optionally) its estimated articulation.

    With ``articulation`` the node gets ``primitives = (articulation.primitive,)``, the handle
    pose as ``pose`` and ``articulation_kind`` / ``lever`` attributes. Pass the articulation *as
    it is now*: after an opening by ``Δ``, ``spotlight.articulated.apply_opening(art, Δ)``.

    Args:
        graph: The scene graph (changed in place).
        node_id: The door or drawer node.
        state: Door angle (radians) or drawer extension (metres), ≥ 0.
        articulation: The estimate, if any.

    Returns:
        The new node record.

    Raises:
        InvalidInputError: Unknown node, negative/non-finite state, wrong types.
    """
    s = check_finite_number("state", state)
    if s < 0:
        raise InvalidInputError(f"state: must be >= 0, got {s}", argument="state")
    changes: dict[str, Any] = {"state": s}
    if articulation is not None:
        if not isinstance(articulation, Articulation):
            raise InvalidInputError(
                f"articulation: expected an Articulation, got {type(articulation).__name__}",
                argument="articulation",
            )
        old = graph.node(node_id)
        changes["primitives"] = (articulation.primitive,)
        changes["pose"] = articulation.handle_pose
        changes["attributes"] = {
            **old.attributes,
            "articulation_kind": articulation.kind.value,
            "lever": float(articulation.lever),
        }
    return graph.update_node(node_id, **changes)
