"""Motion helpers every composition uses: base poses in front of an element, gaze poses, drift.

Pure functions of poses (world frame, z up) plus the two that command a :class:`Robot`
(:func:`drive_near`, :func:`execute_all`). There is one base-pose search
(:func:`base_pose_candidates`), used by :class:`~spotlight.Pipeline` for the coarse look, the
close-ups and the actuation of a known switch, and one drift model (:class:`DriftCorrection`
with :class:`DriftCorrectedRobot`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from spotlight._checks import as_array, check_positive
from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform, as_transform, look_at, rotation_about_axis
from spotlight.robot import HAND_CAMERA, InteractionOutcome, OutcomeStatus, Robot, SE2Pose
from spotlight.types import ElementPose, MotionPrimitive, RGBDFrame

__all__ = [
    "DriftCorrectedRobot",
    "DriftCorrection",
    "base_pose_candidates",
    "drive_near",
    "gaze_pose",
]

_Z = np.array([0.0, 0.0, 1.0])


def _yaw_of(v: Any) -> float:
    """Yaw (rad, about +z) of a vector's horizontal part; 0 for a vertical vector."""
    x, y = float(v[0]), float(v[1])
    return math.atan2(y, x) if math.hypot(x, y) > 1e-6 else 0.0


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


def _blocked(
    base: SE2Pose, element: ElementPose, footprint: float, obstacles: Sequence[Any]
) -> bool:
    """Whether a base disc of radius ``footprint`` would touch ``element``'s wall or an obstacle."""
    clearance = footprint + 0.02
    n = element.normal[:2] / max(float(np.linalg.norm(element.normal[:2])), 1e-9)
    if float((np.array([base.x, base.y]) - element.center[:2]) @ n) < clearance:
        return True
    return any(_box_overlaps_disc(b, base.x, base.y, clearance) for b in obstacles)


def _box_overlaps_disc(box: Any, x: float, y: float, radius: float) -> bool:
    """Whether a disc of ``radius`` at (``x``, ``y``) overlaps the box's footprint (z up)."""
    rel = np.array([x - box.center[0], y - box.center[1], 0.0])
    local = np.asarray(box.R_world_box).T @ rel
    q = np.maximum(np.abs(local[:2]) - np.asarray(box.extent)[:2] / 2, 0.0)
    return bool(math.hypot(float(q[0]), float(q[1])) < radius)


def base_pose_candidates(
    pose: ElementPose,
    *,
    distance: float,
    scales: Sequence[float] = (1.0, 0.8, 1.2, 0.6, 0.45, 0.33),
    angles: Sequence[float] = (0.0, 0.3, -0.3, 0.6, -0.6, 0.9, -0.9, 1.2, -1.2),
    min_distance: float = 0.45,
    footprint: float = 0.0,
    obstacles: Sequence[Any] = (),
) -> list[SE2Pose]:
    """Base poses facing an element, best first, so a blocked spot (a bed in front of a switch) has alternatives.

    Distances are ``distance × scales`` (at least ``min_distance``), angles off the normal in
    radians; candidates are ordered by their relative distance change plus their angle. With a
    ``footprint`` (the base's disc radius, m), poses whose disc would touch the element's wall or
    one of ``obstacles`` (oriented boxes with ``center`` (3,), ``extent`` (3,) and
    ``R_world_box`` (3, 3), e.g. :class:`~spotlight.scene_graph.OrientedBox`) are left out
    without moving.
    """
    d = check_positive("distance", distance)
    radius = check_positive("footprint", footprint, allow_zero=True)
    pairs = {(max(min_distance, d * k), a) for k in scales for a in angles}
    ranked = sorted(pairs, key=lambda p: (abs(p[0] - d) / d + abs(p[1]), p[1] < 0, p[0]))
    bases = [stand_off_pose(pose, distance=r, angle=a) for r, a in ranked]
    if radius == 0.0:
        return bases
    return [b for b in bases if not _blocked(b, pose, radius, obstacles)]


def drive_near(
    robot: Robot,
    pose: ElementPose,
    *,
    distance: float,
    timeout_s: float = 30.0,
    footprint: float = 0.0,
    obstacles: Sequence[Any] = (),
    max_tries: int | None = None,
) -> tuple[InteractionOutcome, SE2Pose | None]:
    """Move the base to the first reachable of :func:`base_pose_candidates`.

    Returns:
        The outcome of the last move tried (``ok`` when one succeeded) and its base pose
        (``None`` with an ``UNREACHABLE`` outcome when every candidate was blocked).
    """
    candidates = base_pose_candidates(
        pose, distance=distance, footprint=footprint, obstacles=obstacles
    )
    outcome = InteractionOutcome(OutcomeStatus.UNREACHABLE, "no free base pose in front")
    base: SE2Pose | None = None
    for base in candidates[:max_tries]:
        outcome = robot.move_base(base, timeout_s=timeout_s)
        if outcome.ok:
            break
    return outcome, base


def gaze_pose(base: SE2Pose, target: Any, *, height: float, forward: float) -> Transform:
    """``T_world_camera`` of a hand camera held ``forward`` m ahead of the base at ``height`` m, looking at ``target``."""
    c, s = math.cos(base.yaw), math.sin(base.yaw)
    eye = np.array([base.x + forward * c, base.y + forward * s, check_positive("height", height)])
    return look_at(eye, as_array("target", target, (3,)))


def look_from_base(pose: ElementPose, base: SE2Pose, *, distance: float) -> Transform:
    """``T_world_camera`` ``distance`` m from ``pose`` at its height, between its normal and the base, looking at it."""
    n = np.array([math.cos(_yaw_of(pose.normal)), math.sin(_yaw_of(pose.normal))])
    to_base = np.array([base.x, base.y]) - pose.center[:2]
    to_base /= max(float(np.linalg.norm(to_base)), 1e-9)
    direction = n + to_base
    direction /= max(float(np.linalg.norm(direction)), 1e-9)
    eye = pose.center + check_positive("distance", distance) * np.array([*direction, 0.0])
    return look_at(eye, pose.center)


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


def shift_primitive(
    primitive: MotionPrimitive, stored: ElementPose, observed: ElementPose
) -> MotionPrimitive:
    """Move ``primitive`` by the rigid motion that takes ``stored`` onto ``observed``.

    The motion is a rotation about the vertical through ``stored.center`` by the yaw between
    the two normals (a base drift is a planar motion), then the translation between the
    centres. Type and label are kept.
    """
    dyaw = math.remainder(_yaw_of(observed.normal) - _yaw_of(stored.normal), 2 * math.pi)
    R = rotation_about_axis(_Z, dyaw)
    origin = R @ (primitive.origin - stored.center) + observed.center
    return MotionPrimitive(primitive.type, R @ primitive.axis, origin, primitive.label)


class DriftCorrection:
    """The robot's localisation drift, estimated from elements re-found against the map.

    ``map = T_map_believed @ believed``: a planar rigid motion (rotation about z and a
    translation) that grows as the robot drives. :meth:`update` takes a re-localised element
    pose (in the map frame as this correction sees it) and the pose the map stores, and
    corrects the estimate: the centre offset fully (centres are precise), the yaw by
    ``rotation_gain`` of the normals' yaw difference (a normal is noisier).

    Args:
        rotation_gain: Share of the measured yaw error applied per update, in [0, 1].
    """

    def __init__(self, rotation_gain: float = 0.5) -> None:
        if not 0.0 <= rotation_gain <= 1.0:
            raise InvalidInputError("rotation_gain: must be in [0, 1]", argument="rotation_gain")
        self.rotation_gain = rotation_gain
        self.T_map_believed = np.eye(4)
        self.updates = 0

    def to_believed(self, T: np.ndarray) -> np.ndarray:
        """A (4, 4) map-frame pose in the believed frame."""
        out: np.ndarray = np.linalg.solve(self.T_map_believed, T)
        return out

    def to_map(self, T: np.ndarray) -> np.ndarray:
        """A (4, 4) believed-frame pose in the map frame."""
        out: np.ndarray = self.T_map_believed @ T
        return out

    def update(self, observed: ElementPose, stored: ElementPose) -> ElementPose:
        """Correct the estimate so that ``observed`` (map frame) moves onto ``stored``.

        Returns:
            ``observed`` in the corrected map frame (the map frame moved, so does what was seen).
        """
        dyaw = math.remainder(_yaw_of(stored.normal) - _yaw_of(observed.normal), 2 * math.pi)
        C = np.eye(4)
        C[:3, :3] = rotation_about_axis(_Z, self.rotation_gain * dyaw)
        C[:2, 3] = stored.center[:2] - (C[:3, :3] @ observed.center)[:2]
        self.T_map_believed = C @ self.T_map_believed
        self.updates += 1
        return ElementPose(C[:3, :3] @ observed.center + C[:3, 3], C[:3, :3] @ observed.normal)


class DriftCorrectedRobot:
    """A :class:`Robot` whose commands and frames are in the map frame of a :class:`DriftCorrection`."""

    def __init__(self, robot: Robot, drift: DriftCorrection) -> None:
        self.robot, self.drift = robot, drift

    def capture(self, camera: str) -> RGBDFrame:
        """The wrapped robot's frame with ``T_world_camera`` in the map frame."""
        f = self.robot.capture(camera)
        T = Transform(self.drift.to_map(f.T_world_camera.matrix), "world", HAND_CAMERA)
        return RGBDFrame(f.rgb, f.depth, f.intrinsics, T, timestamp=f.timestamp)

    def move_base(self, pose: SE2Pose, *, timeout_s: float = 30.0) -> InteractionOutcome:
        """Drive to a map-frame base pose."""
        T = self.drift.to_believed(pose.to_transform().matrix)
        b = SE2Pose(float(T[0, 3]), float(T[1, 3]), math.atan2(T[1, 0], T[0, 0]))
        return self.robot.move_base(b, timeout_s=timeout_s)

    def move_camera(self, T_world_camera: Any, *, timeout_s: float = 10.0) -> InteractionOutcome:
        """Move the hand camera to a map-frame pose."""
        T = Transform(
            self.drift.to_believed(as_transform(T_world_camera, "T_world_camera").matrix),
            "world",
            HAND_CAMERA,
        )
        return self.robot.move_camera(T, timeout_s=timeout_s)

    def execute(
        self, primitive: MotionPrimitive, *, at: ElementPose, timeout_s: float = 15.0
    ) -> InteractionOutcome:
        """Execute a map-frame primitive on the element at the map-frame pose ``at``."""
        M = np.linalg.inv(self.drift.T_map_believed)
        R, t = M[:3, :3], M[:3, 3]
        prim = MotionPrimitive(
            primitive.type, R @ primitive.axis, R @ primitive.origin + t, primitive.label
        )
        return self.robot.execute(
            prim, at=ElementPose(R @ at.center + t, R @ at.normal), timeout_s=timeout_s
        )

    def stow(self) -> InteractionOutcome:
        """Stow the arm."""
        return self.robot.stow()
