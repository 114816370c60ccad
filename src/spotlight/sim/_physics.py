"""The simulator's physics: what a push, a turn or a dragged grasp does to the world.

Pure functions over a :class:`World` in its *true* frame; :class:`SimulatedRobot` maps its
commands (believed frame, with its execution errors) into that frame and calls them.

* Switches: a push presses a button, rocker half or casing; a turn works a knob or a lever.
* Drawers: a push along (against) the pull axis on the handle opens (closes) them.
* Doors and drawers under a grasp (the one path of :meth:`SimulatedRobot.follow_trajectory` and of
  :meth:`SimulatedRobot.execute` turning a door handle, :func:`execute_opening`): kinematic and
  compliant. Once the gripper closes on a handle, the grasped point is rigidly attached to the
  door leaf (or drawer front), which can only turn about its true hinge (or slide along its true
  rail) between its limits. Every gripper pose along the commanded path (waypoints, densely
  interpolated) is compared with the closest pose the articulation allows; if the gripper
  leaves that pose by more than ``tolerance`` metres, or twists against the handle by more than
  ``twist_tolerance_deg``, the grasp slips and the motion fails with a reason. The front keeps
  the opening it reached before the failure; a failed grasp moves nothing.
* The base: :func:`base_blocked` says why a footprint cannot stand somewhere.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from spotlight._checks import check_in_range, check_positive
from spotlight._typing import Vec3
from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform, as_transform, orthonormal_basis, rotation_about_axis
from spotlight.robot import InteractionOutcome, OutcomeStatus
from spotlight.sim._models import Button, Drawer, HandleElement, SwingDoor, SwitchElement, World

__all__ = [
    "OpeningResult",
    "articulation_of",
    "base_blocked",
    "door_handle_at",
    "execute_opening",
    "push",
    "turn",
    "turn_waypoints",
]

TOLERANCE = 0.04
TWIST_TOLERANCE_DEG = 20.0
GRASP_TOLERANCE = 0.03
APPROACH_TOLERANCE_DEG = 45.0
MAX_STEP = 0.01
SPEED = 0.2  # gripper speed along a dragged path, m/s
TURN_ANGLE = math.pi / 2  # how far a turn at a door handle drags it, rad
TURN_STEPS = 5


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def base_blocked(world: World, x: float, y: float) -> str:
    """Why the base footprint (0.3 m radius) cannot stand at ``(x, y)``; ``""`` when it can."""
    w = world
    if w.floor_bounds and not any(
        x0 <= x <= x1 and y0 <= y <= y1 for x0, y0, x1, y1 in w.floor_bounds
    ):
        return f"base target ({x:.2f}, {y:.2f}) is outside the floor map"
    r = 0.3
    for box in w.boxes:
        if box.center[2] - box.size[2] / 2 > 0.5 or box.name in ("floor",) or box.size[2] < 0.05:
            continue
        c, s = math.cos(-box.yaw), math.sin(-box.yaw)
        dx, dy = x - box.center[0], y - box.center[1]
        lx, ly = c * dx - s * dy, s * dx + c * dy
        qx = max(abs(lx) - box.size[0] / 2, 0.0)
        qy = max(abs(ly) - box.size[1] / 2, 0.0)
        if math.hypot(qx, qy) < r:
            return f"the footprint at ({x:.2f}, {y:.2f}) would hit {box.name!r}"
    for d in w.doors:
        c3, size, R = d.leaf_box()
        along = R[:2, 0] / (np.linalg.norm(R[:2, 0]) + 1e-12)
        rel = np.array([x, y]) - c3[:2]
        a = abs(float(rel @ along)) - size[0] / 2
        b = abs(float(rel @ np.array([-along[1], along[0]]))) - size[1] / 2
        if math.hypot(max(a, 0.0), max(b, 0.0)) < r:
            return f"the footprint at ({x:.2f}, {y:.2f}) would hit door {d.door_id!r}"
    return ""


def _nearest(
    world: World, p: np.ndarray, radius: float
) -> tuple[SwitchElement | HandleElement | None, float]:
    best, dbest = None, math.inf
    for e in world.elements:
        d = float(np.linalg.norm(np.asarray(e.center) - p))
        if d < dbest:
            best, dbest = e, d
    if dbest > radius:
        return None, dbest
    return best, dbest


def push(
    world: World, origin: np.ndarray, motion: np.ndarray, *, tolerance_deg: float
) -> tuple[OutcomeStatus, str]:
    """A push through ``origin`` along ``motion`` (true world frame): what it does to the nearest element.

    The world changes only when the status is ``SUCCESS`` (see :class:`SimulatedRobot`).
    """
    e, d = _nearest(world, origin, 0.15)
    if e is None:
        return (
            OutcomeStatus.CONTACT_LOST,
            f"no element at the contact point (nearest is {d * 100:.0f} cm away)",
        )
    if isinstance(e, HandleElement):
        return _push_handle(world, e, origin, motion, tolerance_deg)
    lat, ver, n = orthonormal_basis(np.asarray(e.normal))
    off = _angle_deg(motion, -n)
    if off > tolerance_deg:
        return (
            OutcomeStatus.CONTACT_LOST,
            f"push direction {off:.0f}° off the press direction of {e.element_id} (tolerance {tolerance_deg:.0f}°): the finger slipped",
        )
    # where the finger meets the casing plane
    c = np.asarray(e.center)
    s = float((c - origin) @ n) / float(motion @ n)
    q = origin + s * motion
    x, y = float((q - c) @ lat), float((q - c) @ ver)
    hw, hh = e.plate_size[0] / 2, e.plate_size[1] / 2
    for b in e.buttons:
        bd = np.asarray(b.center) - c
        bx, by = float(bd @ lat), float(bd @ ver)
        if (
            b.action in ("toggle", "rocker")
            and abs(x - bx) <= b.size[0] / 2
            and abs(y - by) <= b.size[1] / 2
        ):
            return _press(world, b, y - by)
        if b.action == "turn" and math.hypot(x - bx, y - by) <= b.size[0] / 2:
            return (
                OutcomeStatus.NO_EFFECT,
                f"{e.element_id} is a rotary knob: it does not press in, it needs a turn",
            )
        if b.action == "lever" and abs(x - bx) <= 0.012 and abs(y - by) <= 0.02:
            return (
                OutcomeStatus.NO_EFFECT,
                f"{e.element_id} is a toggle lever: it needs a rotation about the horizontal axis, not a push",
            )
    if abs(x) <= hw and abs(y) <= hh:
        return (
            OutcomeStatus.NO_EFFECT,
            f"pressed the casing of {e.element_id} at ({x * 1000:.0f}, {y * 1000:.0f}) mm from its centre, not a button",
        )
    miss = math.hypot(max(abs(x) - hw, 0.0), max(abs(y) - hh, 0.0))
    return (
        OutcomeStatus.CONTACT_LOST,
        f"missed {e.element_id}: the contact point is {miss * 100:.1f} cm outside its casing",
    )


def _press(world: World, b: Button, dy: float) -> tuple[OutcomeStatus, str]:
    if b.action == "toggle":
        new = not b.state
    else:  # rocker: top half on, bottom half off, dead band at the pivot
        if abs(dy) < 0.003:
            return (
                OutcomeStatus.NO_EFFECT,
                f"pressed {b.button_id} on its pivot line: the rocker did not tilt",
            )
        new = dy > 0
        if new == b.state:
            return (
                OutcomeStatus.NO_EFFECT,
                f"{b.button_id} is already {'on' if new else 'off'}; pressing that half changes nothing",
            )
    lamps = world.operate_button(b.button_id, new)
    return (
        OutcomeStatus.SUCCESS,
        f"{b.button_id} switched {'on' if new else 'off'}; lamps toggled: {lamps}",
    )


def turn(
    world: World,
    origin: np.ndarray,
    axis: np.ndarray,
    *,
    tolerance_deg: float,
    center_tolerance: float,
) -> tuple[OutcomeStatus, str]:
    """A turn about ``axis`` through ``origin`` (true world frame) on a switch's knob or lever.

    Doors do not come here: a turn at a door handle drags the leaf (:func:`turn_waypoints`,
    :func:`execute_opening`). The world changes only when the status is ``SUCCESS``.
    """
    e, dist = _nearest(world, origin, 0.1)
    if e is None:
        return (
            OutcomeStatus.CONTACT_LOST,
            f"nothing to grip at the rotation origin (nearest element {dist * 100:.0f} cm away)",
        )
    if isinstance(e, HandleElement):
        return OutcomeStatus.NO_EFFECT, f"{e.element_id} does not turn"
    lat, _, n = orthonormal_basis(np.asarray(e.normal))
    kinds = {b.action for b in e.buttons}
    if "turn" in kinds:
        b = e.buttons[0]
        off = min(_angle_deg(axis, n), _angle_deg(axis, -n))
        if off > tolerance_deg:
            return (
                OutcomeStatus.CONTACT_LOST,
                f"rotation axis {off:.0f}° off the knob axis of {e.element_id}: the grip slipped",
            )
        rel = origin - np.asarray(b.center)
        radial = float(np.linalg.norm(rel - (rel @ n) * n))
        if radial > center_tolerance:
            return (
                OutcomeStatus.CONTACT_LOST,
                f"gripper {radial * 100:.1f} cm off the knob axis of {e.element_id} (tolerance {center_tolerance * 100:.1f} cm)",
            )
        lamps = world.operate_button(b.button_id, not b.state)
        return (
            OutcomeStatus.SUCCESS,
            f"{b.button_id} turned {'on' if b.state else 'off'}; lamps toggled: {lamps}",
        )
    if "lever" in kinds:
        b = e.buttons[0]
        off = min(_angle_deg(axis, lat), _angle_deg(axis, -lat))
        if off > tolerance_deg:
            return (
                OutcomeStatus.NO_EFFECT,
                f"{e.element_id} is a toggle lever: it needs a rotation about the horizontal axis (this one is {off:.0f}° off)",
            )
        if float(np.linalg.norm(origin - np.asarray(b.center))) > 0.03:
            return OutcomeStatus.CONTACT_LOST, f"the gripper missed the lever of {e.element_id}"
        lamps = world.operate_button(b.button_id, not b.state)
        return (
            OutcomeStatus.SUCCESS,
            f"{b.button_id} flipped {'up' if b.state else 'down'}; lamps toggled: {lamps}",
        )
    return OutcomeStatus.NO_EFFECT, f"{e.element_id} has push buttons: turning does nothing"


def _push_handle(
    world: World, h: HandleElement, origin: np.ndarray, motion: np.ndarray, tolerance_deg: float
) -> tuple[OutcomeStatus, str]:
    if h.kind == "door_handle":
        return (
            OutcomeStatus.NO_EFFECT,
            f"{h.element_id}: a swing door opens with a rotation about its hinge, not a push",
        )
    dr = world.drawer(h.articulation_id)
    pull = np.asarray(dr.axis) / np.linalg.norm(dr.axis)
    if float(np.linalg.norm(origin - np.asarray(h.center))) > 0.04:
        return OutcomeStatus.CONTACT_LOST, f"the gripper missed the handle {h.element_id}"
    off = _angle_deg(motion, pull)
    if off <= tolerance_deg:
        if dr.extension >= dr.max_extension - 1e-6:
            return OutcomeStatus.NO_EFFECT, f"{dr.drawer_id} is already fully open"
        world.set_drawer_extension(dr.drawer_id, dr.max_extension)
        return OutcomeStatus.SUCCESS, f"{dr.drawer_id} pulled open to {dr.max_extension:.2f} m"
    if 180.0 - off <= tolerance_deg:
        if dr.extension <= 1e-6:
            return OutcomeStatus.NO_EFFECT, f"{dr.drawer_id} is already closed"
        world.set_drawer_extension(dr.drawer_id, 0.0)
        return OutcomeStatus.SUCCESS, f"{dr.drawer_id} pushed closed"
    return (
        OutcomeStatus.STALLED,
        f"motion {off:.0f}° off the slide axis of {dr.drawer_id}: the drawer jammed",
    )


def door_handle_at(world: World, point: np.ndarray, radius: float = 0.05) -> HandleElement | None:
    """The door handle whose centre is within ``radius`` m of ``point``, if any."""
    for d in world.doors:
        h = world.element(d.handle_id)
        if (
            isinstance(h, HandleElement)
            and float(np.linalg.norm(np.asarray(h.center) - point)) < radius
        ):
            return h
    return None


def turn_waypoints(
    grasp: Transform,
    axis: np.ndarray,
    origin: np.ndarray,
    *,
    angle: float = TURN_ANGLE,
    steps: int = TURN_STEPS,
) -> list[Transform]:
    """The gripper path of a turn: ``grasp`` then rotated about ``axis`` through ``origin`` by ``k·angle/steps``.

    The same waypoints as :func:`spotlight.articulated.opening_trajectory` for a door whose
    hinge is (``axis``, ``origin``), so a turn at a door handle is a dragged grasp.
    """
    out = [grasp]
    for k in range(1, steps + 1):
        R = rotation_about_axis(axis, angle * k / steps)
        M = np.eye(4)
        M[:3, :3] = R
        M[:3, 3] = origin - R @ origin
        out.append(Transform(M, "world", "world") @ grasp)
    return out


def articulation_of(world: World, articulation_id: str) -> SwingDoor | Drawer:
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
        An :class:`OpeningResult` (its ``outcome`` is what ``SimulatedRobot.follow_trajectory`` returns).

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
    art = articulation_of(world, h.articulation_id)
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
