"""Doors and drawers in the simulator: front boxes, executing opening trajectories, scene-graph glue.

The physics is kinematic and compliant: once the gripper closes on a handle, the grasped point
is rigidly attached to the door leaf (or drawer front), which can only turn about its true hinge
(or slide along its true rail) between its limits. Every gripper pose along the commanded path
(waypoints, densely interpolated) is compared with the closest pose the articulation allows; if
the gripper leaves that pose by more than ``tolerance`` metres, or twists against the handle by
more than ``twist_tolerance_deg``, the grasp slips and the motion fails with a reason. The front
keeps the opening it reached before the failure; a failed grasp moves nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from spotlight._checks import check_finite_number, check_in_range, check_positive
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
from spotlight.robot import InteractionOutcome, OutcomeStatus
from spotlight.scene_graph import SceneGraph, SceneNode
from spotlight.sim._models import Drawer, HandleElement, SwingDoor, World
from spotlight.types import BBox, MotionPrimitive, MotionType

__all__ = [
    "OpeningResult",
    "execute_opening",
    "follow_trajectory",
    "front_bbox",
    "front_corners",
    "true_articulation",
    "update_articulated_node",
]

TOLERANCE = 0.04
TWIST_TOLERANCE_DEG = 20.0
GRASP_TOLERANCE = 0.03
APPROACH_TOLERANCE_DEG = 45.0
MAX_STEP = 0.01
SPEED = 0.2


def _articulation_of(world: World, articulation_id: str) -> SwingDoor | Drawer:
    for d in world.doors:
        if d.door_id == articulation_id:
            return d
    for dr in world.drawers:
        if dr.drawer_id == articulation_id:
            return dr
    known = [d.door_id for d in world.doors] + [d.drawer_id for d in world.drawers]
    raise InvalidInputError(
        f"articulation_id: unknown {articulation_id!r}; known: {known}", argument="articulation_id"
    )


def front_corners(world: World, articulation_id: str) -> np.ndarray:
    """(4, 3) world corners of a door leaf's or drawer front's outer face, in its current state.

    Order: (bottom, top) at one side, then (bottom, top) at the other (door: hinge side first).

    Raises:
        InvalidInputError: For an id that is neither a door nor a drawer of ``world``.
    """
    art = _articulation_of(world, articulation_id)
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


@dataclass(frozen=True, slots=True)
class OpeningResult:
    """What executing an opening trajectory did.

    Attributes:
        outcome: Status and reason (``CONTACT_LOST`` for a missed grasp or a slip, ``STALLED``
            when the front hit its limit, ``SUCCESS`` otherwise).
        articulation_id: The door or drawer grasped (``""`` when no handle was grasped).
        handle_id: The handle grasped (``""`` when none).
        kind: ``"door"``, ``"drawer"`` or ``""``.
        start_state: Door angle (rad) or drawer extension (m) before.
        end_state: The same after (equal to ``start_state`` when nothing moved).
        max_deviation: Largest distance between the commanded gripper position and the pose the
            articulation allows, over the executed part of the path, m.
        max_twist: Largest rotation of the gripper against the handle, radians.
    """

    outcome: InteractionOutcome
    articulation_id: str = ""
    handle_id: str = ""
    kind: str = ""
    start_state: float = 0.0
    end_state: float = 0.0
    max_deviation: float = 0.0
    max_twist: float = 0.0

    @property
    def opened(self) -> float:
        """``end_state - start_state`` (rad for doors, m for drawers)."""
        return self.end_state - self.start_state


def _segment_distance(p: Vec3, h: HandleElement) -> float:
    ax = np.asarray(h.axis, np.float64)
    ax = ax / np.linalg.norm(ax)
    c = np.asarray(h.center, np.float64)
    t = float(np.clip((p - c) @ ax, -h.length / 2, h.length / 2))
    return float(np.linalg.norm(p - (c + t * ax)))


def _rot_angle(R: np.ndarray) -> float:
    return float(math.acos(max(-1.0, min(1.0, (float(np.trace(R)) - 1.0) / 2.0))))


def _rodrigues(axis: Vec3, angle: float) -> np.ndarray:
    out: np.ndarray = Rotation.from_rotvec(axis * angle).as_matrix()
    return out


def _dense_path(
    poses: list[Transform], max_step: float
) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(segment index, position, rotation) samples along the waypoints, ≤ ``max_step`` apart."""
    out: list[tuple[int, np.ndarray, np.ndarray]] = []
    for k in range(1, len(poses)):
        a, b = poses[k - 1], poses[k]
        dist = float(np.linalg.norm(b.translation - a.translation))
        turn = _rot_angle(a.rotation.T @ b.rotation)
        n = max(1, math.ceil(dist / max_step), math.ceil(turn / math.radians(2.0)))
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([a.rotation, b.rotation])))
        ts = np.arange(1, n + 1) / n
        rots = slerp(ts).as_matrix()
        for t, R in zip(ts, rots, strict=True):
            out.append((k, (1 - t) * a.translation + t * b.translation, R))
    return out


def _unit(v: Any) -> Vec3:
    a = np.asarray(v, np.float64)
    out: Vec3 = a / np.linalg.norm(a)
    return out


def execute_opening(
    world: World,
    waypoints: Sequence[Transform | Any],
    *,
    tolerance: float = TOLERANCE,
    twist_tolerance_deg: float = TWIST_TOLERANCE_DEG,
    grasp_tolerance: float = GRASP_TOLERANCE,
    approach_tolerance_deg: float = APPROACH_TOLERANCE_DEG,
    max_step: float = MAX_STEP,
    speed: float = SPEED,
) -> OpeningResult:
    """Grasp the handle at ``waypoints[0]`` and drag its door or drawer along the waypoints.

    The gripper (``T_world_gripper``, x = approach direction, as
    :func:`spotlight.articulated.gripper_frame`) closes at ``waypoints[0]``; it must be within
    ``grasp_tolerance`` of a handle bar and approach it within ``approach_tolerance_deg`` of the
    handle's inward normal, else nothing moves. The grasped point then stays on the leaf/front;
    the path between waypoints is a straight line (positions) with slerped rotations, sampled
    every ``max_step`` metres (and 2°). At each sample the front takes the opening nearest to the
    gripper (within its limits ``[0, max_angle]`` / ``[0, max_extension]``) and the world is
    updated to it at the end (or at the failure).

    Args:
        world: The world; its door angle / drawer extension changes.
        waypoints: ≥ 2 gripper poses, the first being the grasp
            (``opening_trajectory(..., include_grasp=True)``).
        tolerance: Largest gripper offset from the pose the articulation allows, m.
        twist_tolerance_deg: Largest rotation of the gripper against the grasped handle, degrees.
        grasp_tolerance: Largest distance from ``waypoints[0]`` to the handle bar, m.
        approach_tolerance_deg: Largest angle between the gripper's x axis and −normal of the
            handle, degrees.
        max_step: Sampling step along the path, m.
        speed: Gripper speed for ``duration_s``, m/s.

    Returns:
        An :class:`OpeningResult` (its ``outcome`` is what :func:`follow_trajectory` returns).

    Raises:
        InvalidInputError: Fewer than 2 waypoints, a non-rigid waypoint, a bad tolerance.
    """
    if not isinstance(world, World):
        raise InvalidInputError(
            f"world: expected a World, got {type(world).__name__}", argument="world"
        )
    if isinstance(waypoints, (str, bytes)) or not isinstance(waypoints, Sequence):
        raise InvalidInputError("waypoints: expected a sequence of poses", argument="waypoints")
    poses = [as_transform(w, f"waypoints[{k}]") for k, w in enumerate(waypoints)]
    if len(poses) < 2:
        raise InvalidInputError(
            f"waypoints: need the grasp pose and at least one more, got {len(poses)}",
            argument="waypoints",
        )
    tol = check_positive("tolerance", tolerance)
    twist_tol = math.radians(check_in_range("twist_tolerance_deg", twist_tolerance_deg, 0.0, 180.0))
    grasp_tol = check_positive("grasp_tolerance", grasp_tolerance)
    cos_app = math.cos(
        math.radians(check_in_range("approach_tolerance_deg", approach_tolerance_deg, 0.0, 90.0))
    )
    step = check_positive("max_step", max_step)
    v = check_positive("speed", speed)
    length = sum(
        float(np.linalg.norm(poses[k].translation - poses[k - 1].translation))
        for k in range(1, len(poses))
    )
    duration = length / v

    # grasp
    p0, R0 = poses[0].translation.copy(), poses[0].rotation.copy()
    handles = world.handles
    if not handles:
        return OpeningResult(
            InteractionOutcome(OutcomeStatus.CONTACT_LOST, "no handle in the world")
        )
    dists = [_segment_distance(p0, h) for h in handles]
    h = handles[int(np.argmin(dists))]
    d0 = min(dists)
    if d0 > grasp_tol:
        return OpeningResult(
            InteractionOutcome(
                OutcomeStatus.CONTACT_LOST,
                f"missed the grasp: the nearest handle {h.element_id!r} is {d0 * 100:.1f} cm from "
                f"waypoint 0 (grasp tolerance {grasp_tol * 100:.1f} cm); nothing moved",
            )
        )
    approach = float(R0[:, 0] @ -_unit(h.normal))
    if approach < cos_app:
        ang = math.degrees(math.acos(max(-1.0, min(1.0, approach))))
        return OpeningResult(
            InteractionOutcome(
                OutcomeStatus.CONTACT_LOST,
                f"missed the grasp: the gripper approaches {h.element_id!r} at {ang:.0f}° from "
                f"its normal (tolerance {math.degrees(math.acos(cos_app)):.0f}°); nothing moved",
            )
        )
    art = _articulation_of(world, h.articulation_id)
    is_door = isinstance(art, SwingDoor)
    start = float(art.angle) if isinstance(art, SwingDoor) else float(art.extension)
    upper = float(art.max_angle) if isinstance(art, SwingDoor) else float(art.max_extension)
    if isinstance(art, SwingDoor):
        axis = _unit(art.hinge_axis)
        hinge = np.asarray(art.hinge_origin, np.float64)
        sign = art.opening_sign
        r0 = p0 - hinge
        r0p = r0 - (r0 @ axis) * axis
        if np.linalg.norm(r0p) < 1e-3:
            return OpeningResult(
                InteractionOutcome(OutcomeStatus.FAILED, "the grasp is on the hinge axis")
            )
    else:
        axis = _unit(art.axis)
    aid = art.door_id if isinstance(art, SwingDoor) else art.drawer_id
    name = "door" if is_door else "drawer"

    state, phi_prev = start, 0.0
    max_dev = max_twist = 0.0
    outcome = InteractionOutcome(OutcomeStatus.SUCCESS, duration_s=duration)
    for seg, p, R in _dense_path(poses, step):
        if isinstance(art, SwingDoor):
            r = p - hinge
            rp = r - (r @ axis) * axis
            phi = math.atan2(float(axis @ np.cross(r0p, rp)), float(r0p @ rp))
            phi += 2 * math.pi * round((phi_prev - phi) / (2 * math.pi))  # unwrap
            phi_prev = phi
            want = start + sign * phi
            new = min(max(want, 0.0), upper)
            M = _rodrigues(axis, sign * (new - start))
            expect_p, expect_R = hinge + M @ r0, M @ R0
        else:
            want = start + float((p - p0) @ axis)
            new = min(max(want, 0.0), upper)
            expect_p, expect_R = p0 + (new - start) * axis, R0
        dev = float(np.linalg.norm(p - expect_p))
        twist = _rot_angle(expect_R.T @ R)
        where = f"between waypoints {seg - 1} and {seg}"
        if dev > tol:
            limited = new != want
            if limited:
                limit = "closed position" if want < 0 else "end stop"
                outcome = InteractionOutcome(
                    OutcomeStatus.STALLED,
                    f"the {name} {aid!r} is at its {limit} {where}; the gripper would need "
                    f"{dev * 100:.1f} cm beyond it (tolerance {tol * 100:.1f} cm)",
                    duration_s=duration,
                )
            else:
                path = "hinge arc" if is_door else "pull line"
                outcome = InteractionOutcome(
                    OutcomeStatus.CONTACT_LOST,
                    f"the grasp slipped off {h.element_id!r} {where}: the gripper is "
                    f"{dev * 100:.1f} cm off the {name}'s {path} (tolerance {tol * 100:.1f} cm)",
                    duration_s=duration,
                )
            break
        if twist > twist_tol:
            outcome = InteractionOutcome(
                OutcomeStatus.CONTACT_LOST,
                f"the grasp slipped off {h.element_id!r} {where}: the gripper twisted "
                f"{math.degrees(twist):.0f}° against the handle "
                f"(tolerance {math.degrees(twist_tol):.0f}°)",
                duration_s=duration,
            )
            break
        state = new
        max_dev, max_twist = max(max_dev, dev), max(max_twist, twist)
    if isinstance(art, SwingDoor):
        world.set_door_angle(aid, state)
    else:
        world.set_drawer_extension(aid, state)
    return OpeningResult(outcome, aid, h.element_id, name, start, state, max_dev, max_twist)


def follow_trajectory(
    world: World,
    waypoints: Sequence[Transform | Any],
    *,
    tolerance: float = TOLERANCE,
    twist_tolerance_deg: float = TWIST_TOLERANCE_DEG,
    grasp_tolerance: float = GRASP_TOLERANCE,
    approach_tolerance_deg: float = APPROACH_TOLERANCE_DEG,
    max_step: float = MAX_STEP,
    speed: float = SPEED,
) -> InteractionOutcome:
    """Execute an opening trajectory in ``world``; the outcome of :func:`execute_opening`.

    Examples:
        >>> from spotlight import sim
        >>> from spotlight.articulated import opening_trajectory
        >>> world = sim.make_world("apartment")
        >>> art = sim.true_articulation(world, "door_kitchen")
        >>> out = sim.follow_trajectory(world, opening_trajectory(art, include_grasp=True))
        >>> out.ok, round(world.door("door_kitchen").angle, 3)
        (True, 1.571)
    """
    return execute_opening(
        world,
        waypoints,
        tolerance=tolerance,
        twist_tolerance_deg=twist_tolerance_deg,
        grasp_tolerance=grasp_tolerance,
        approach_tolerance_deg=approach_tolerance_deg,
        max_step=max_step,
        speed=speed,
    ).outcome


def true_articulation(world: World, articulation_id: str) -> Articulation:
    """The ground-truth :class:`~spotlight.articulated.Articulation` of a door or drawer, as it is now.

    Same conventions as :func:`spotlight.articulated.estimate_articulation`: a door's axis is
    oriented so that a positive rotation opens it and its origin is the foot of the handle centre
    on the hinge; a drawer's axis is its pull direction through the handle centre.

    Raises:
        InvalidInputError: For an id that is neither a door nor a drawer of ``world``.
    """
    art = _articulation_of(world, articulation_id)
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
