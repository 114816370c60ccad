"""A simulated mobile manipulator with a hand RGB-D camera, implementing :class:`spotlight.robot.Robot`.

Its error model (base drift, hand-camera pose error, gripper error) and the reasons for its
defaults are described in :mod:`spotlight.sim._robot_config` (:class:`SimulatedRobotConfig`).

Physical rules of :meth:`SimulatedRobot.execute` (tolerances are config fields):

* a push (``TRANSLATION``; the gripper moves along ``-axis`` through ``origin``) must move
  within ``push_tolerance_deg`` of a button's press direction and land on a pressable part:
  a push button toggles; a rocker's upper half switches on and its lower half off; a knob
  or a lever does not react to a push; the casing alone does nothing;
* a turn (``ROTATION`` about ``axis`` through ``origin``) works on a rotary knob when the
  axis is within ``turn_tolerance_deg`` of the knob axis and ``origin`` within
  ``center_tolerance`` of it, and on a toggle lever when the axis is horizontal in the
  plate (within ``turn_tolerance_deg``) and ``origin`` near the pivot;
* a drawer opens (closes) with a push whose motion is along (against) its pull axis on its
  handle; a door opens (closes) with a rotation about its hinge axis with the gripper at
  its handle (the one door/drawer path of :func:`spotlight.sim.execute_opening`).

Every failure returns an :class:`~spotlight.robot.InteractionOutcome` with a reason.
Targets beyond ``reach`` metres of the shoulder give ``UNREACHABLE`` and change nothing.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

from spotlight._checks import check_config, check_positive
from spotlight.articulated import gripper_frame
from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform, as_transform
from spotlight.robot import HAND_CAMERA, InteractionOutcome, OutcomeStatus, SE2Pose
from spotlight.sim._models import World
from spotlight.sim._physics import (
    SPEED,
    base_blocked,
    door_handle_at,
    execute_opening,
    push,
    turn,
    turn_waypoints,
)
from spotlight.sim._render import RenderedFrame, SensorModel, default_intrinsics, render
from spotlight.sim._robot_config import (
    SimulatedRobotConfig,
    draw_arm_error,
    draw_base_error,
    draw_gripper_error,
)
from spotlight.types import ElementPose, MotionPrimitive, MotionType, RGBDFrame

__all__ = ["SimulatedRobot"]

logger = logging.getLogger(__name__)

_SHOULDER = np.array([0.2, 0.0, 0.7])  # body frame
_TURN_PATH = 0.5  # m of path per radian turned: the feet of a turning base travel about that far
_CAM_FROM_LOOK = np.array(
    [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
)  # cols: cam x,y,z in body
_DEFAULT = SimulatedRobotConfig()
_HEIGHTS = ", height 0.05-2.0 m"


def _stow_pose() -> np.ndarray:
    """``T_body_camera`` of the stowed arm: 10° below the forward horizontal, 1.1 m high."""
    T = np.eye(4)
    pitch = math.radians(10.0)  # looking slightly down
    c, s = math.cos(pitch), math.sin(pitch)
    Rp = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    T[:3, :3] = Rp @ _CAM_FROM_LOOK
    T[:3, 3] = (0.45, 0.0, 1.1)
    return T


def _reach_problem(
    points: Sequence[tuple[str, np.ndarray]],
    shoulder: np.ndarray,
    reach: float,
    *,
    inner: str = "",
    outer: str = "",
) -> str | None:
    """Why the first of the named world ``points`` is beyond ``reach`` m of ``shoulder`` or outside heights 0.05-2 m; None if none is."""
    for name, p in points:
        d = float(np.linalg.norm(p - shoulder))
        if d > reach or not 0.05 <= p[2] <= 2.0:
            return f"{name} {d:.2f} m from the shoulder at height {p[2]:.2f} m (reach {reach:.2f} m{inner}){outer}"
    return None


def _to_true_frame(
    M: np.ndarray, slip: np.ndarray, primitive: MotionPrimitive, at: ElementPose
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(origin, axis, centre, normal)`` of ``primitive`` and ``at`` mapped by ``M`` (``T_true_believed``), points offset by ``slip``."""
    origin = M[:3, :3] @ primitive.origin + M[:3, 3] + slip
    axis = M[:3, :3] @ primitive.axis
    at_c = M[:3, :3] @ at.center + M[:3, 3] + slip
    at_n = M[:3, :3] @ at.normal
    return origin, axis, at_c, at_n


def _switch_problem(
    origin: np.ndarray,
    at_c: np.ndarray,
    at_n: np.ndarray,
    shoulder: np.ndarray,
    reach: float,
    *,
    rotation: bool,
) -> str | None:
    """Why a switch action at true ``at_c`` (normal ``at_n``) cannot be made from ``shoulder``; None if it can."""
    contact = at_c if rotation and np.linalg.norm(origin - at_c) > 0.1 else origin
    why = _reach_problem((("contact point", contact), ("target", at_c)), shoulder, reach)
    if why is None and float(np.dot(at_n, shoulder - at_c)) <= 0:
        why = "the target faces away from the robot"
    return why


def _actuate(
    world: World,
    config: SimulatedRobotConfig,
    kind: MotionType,
    origin: np.ndarray,
    axis: np.ndarray,
) -> tuple[OutcomeStatus, str]:
    """Push (``TRANSLATION``, gripper along ``-axis``) or turn at true ``origin``: the switch physics."""
    if kind is MotionType.ROTATION:
        status, reason = turn(
            world,
            origin,
            axis,
            tolerance_deg=config.turn_tolerance_deg,
            center_tolerance=config.center_tolerance,
        )
    else:
        status, reason = push(world, origin, -axis, tolerance_deg=config.push_tolerance_deg)
    logger.debug("execute %s at %s: %s %s", kind.value, np.round(origin, 3), status.value, reason)
    return status, reason


def _se2_error(true: SE2Pose, believed: SE2Pose) -> np.ndarray:
    """(3,) error (dx m, dy m, dyaw rad) of the ``true`` base pose against the ``believed`` one."""
    t, b = true, believed
    return np.array([t.x - b.x, t.y - b.y, math.remainder(t.yaw - b.yaw, 2 * math.pi)])


def _T_true_believed(true: SE2Pose, believed: SE2Pose) -> np.ndarray:
    """(4, 4) ``T_true_believed``: maps believed world coordinates to true world coordinates."""
    Tt = true.to_transform().matrix
    Tb = believed.to_transform().matrix
    out: np.ndarray = Tt @ np.linalg.inv(Tb)
    return out


def _plan_drive(true: SE2Pose, believed: SE2Pose, pose: SE2Pose) -> tuple[SE2Pose, float, float]:
    """(true target, path m, duration s) of a drive from ``believed`` to ``pose`` (believed frame).

    The path counts metres driven plus ``_TURN_PATH`` m per radian turned.
    """
    p_true = _T_true_believed(true, believed) @ np.array([pose.x, pose.y, 0.0, 1.0])
    target_true = SE2Pose(float(p_true[0]), float(p_true[1]), pose.yaw + (true.yaw - believed.yaw))
    dist = math.hypot(pose.x - believed.x, pose.y - believed.y)
    dyaw = abs(math.remainder(pose.yaw - believed.yaw, 2 * math.pi))
    duration = 0.5 + dist / 0.5 + dyaw / 1.0
    return target_true, dist + _TURN_PATH * dyaw, duration


def _path_length(path: Sequence[Transform]) -> float:
    """Length (m) of the polyline through the translations of ``path``."""
    return sum(
        float(np.linalg.norm(path[k].translation - path[k - 1].translation))
        for k in range(1, len(path))
    )


def _check_camera(camera: str) -> None:
    if camera != HAND_CAMERA:
        raise InvalidInputError(
            f"camera: unknown {camera!r}; this robot has {HAND_CAMERA!r}", argument="camera"
        )


def _check_waypoints(waypoints: Any) -> None:
    if isinstance(waypoints, (str, bytes)) or not isinstance(waypoints, Sequence):
        raise InvalidInputError("waypoints: expected a sequence of poses", argument="waypoints")


def _check_type(name: str, value: Any, cls: type, what: str) -> None:
    """Raise :class:`InvalidInputError` naming ``name`` unless ``value`` is a ``cls`` (``what``: "a World")."""
    if not isinstance(value, cls):
        raise InvalidInputError(
            f"{name}: expected {what}, got {type(value).__name__}", argument=name
        )


class SimulatedRobot:
    """A mobile base with an arm-mounted RGB-D hand camera and a gripper, in a :class:`World`.

    Its *true* state (what renders and acts) and *believed* one (what it reports) differ by the
    error model of :class:`SimulatedRobotConfig`; the physical rules are in the module docstring.

    Args:
        world: The world to act in (modified by successful actions).
        config: Error model, reach, camera size and physics tolerances.
        seed: Seed of every error and of the sensor noise.
        sensor: Sensor model of the hand camera (default ``SensorModel()``).

    Raises:
        InvalidInputError: For a ``world`` or ``config`` of the wrong type.
    """

    def __init__(
        self,
        world: World,
        config: SimulatedRobotConfig = _DEFAULT,
        *,
        seed: int = 0,
        sensor: SensorModel | None = None,
    ) -> None:
        _check_type("world", world, World, "a World")
        self.world = world
        self.config = check_config(config, SimulatedRobotConfig)
        self.intrinsics = default_intrinsics(*self.config.image_size)
        self.sensor = sensor if sensor is not None else SensorModel()
        self._rng = np.random.default_rng(seed)
        x, y, yaw = world.robot_start
        self._believed = SE2Pose(x, y, yaw)
        self._true = self._perturb(self._believed)
        self._T_body_camera = _stow_pose()
        self._T_camera_error = draw_arm_error(self._rng, self.config)
        self.counters: Counter[str] = Counter()
        self.sim_time_s = 0.0
        self.last_render: RenderedFrame | None = None

    @property
    def base_pose(self) -> SE2Pose:
        """The base pose the robot believes it has (world frame)."""
        return self._believed

    @property
    def true_base_pose(self) -> SE2Pose:
        """The true base pose (ground truth; a real robot does not know it)."""
        return self._true

    @property
    def T_world_camera(self) -> Transform:
        """The hand camera pose the robot reports (believed)."""
        T = self._believed.to_transform().matrix @ self._T_body_camera
        return Transform(T, "world", HAND_CAMERA)

    @property
    def true_T_world_camera(self) -> Transform:
        """The true hand camera pose (ground truth)."""
        T = self._true.to_transform().matrix @ self._T_body_camera @ self._T_camera_error
        return Transform(T, "world", HAND_CAMERA)

    @property
    def action_count(self) -> int:
        """Number of motion commands (base, arm, execute, stow) issued so far."""
        return sum(self.counters[k] for k in ("move_base", "move_camera", "execute", "stow"))

    def _perturb(self, pose: SE2Pose, path: float | None = None) -> SE2Pose:
        """The true pose for a believed ``pose`` reached after ``path`` m (None: a fresh, stationary error)."""
        previous = np.zeros(3) if path is None else _se2_error(self._true, self._believed)
        e = draw_base_error(self._rng, self.config, previous, path)
        return SE2Pose(pose.x + float(e[0]), pose.y + float(e[1]), pose.yaw + float(e[2]))

    def _to_true(self) -> np.ndarray:
        """``T_true_believed``: maps believed world coordinates to true world coordinates."""
        return _T_true_believed(self._true, self._believed)

    def _shoulder_true(self) -> np.ndarray:
        out: np.ndarray = self._true.to_transform().apply(_SHOULDER)
        return out

    def _spend(self, seconds: float, status: OutcomeStatus, reason: str = "") -> InteractionOutcome:
        """Advance the clock by ``seconds`` and report ``status`` (taking that long)."""
        self.sim_time_s += seconds
        return InteractionOutcome(status, reason, seconds)

    def _timeout(
        self, timeout: float, what: str, needed: float, note: str = ""
    ) -> InteractionOutcome:
        """A ``TIMEOUT`` after ``timeout`` s for ``what`` that needs ``needed`` s (nothing moved)."""
        reason = f"{what} needs {needed:.1f} s > timeout {timeout:.1f} s{note}"
        return self._spend(timeout, OutcomeStatus.TIMEOUT, reason)

    def capture(self, camera: str) -> RGBDFrame:
        """Render the hand camera (from its true pose; the frame reports the believed one).

        Raises:
            InvalidInputError: For a camera name other than :data:`~spotlight.robot.HAND_CAMERA`.
        """
        _check_camera(camera)
        self.counters["capture"] += 1
        self.sim_time_s += 0.2
        out = render(
            self.world,
            self.true_T_world_camera,
            self.intrinsics,
            rng=self._rng,
            sensor=self.sensor,
            timestamp=self.sim_time_s,
        )
        self.last_render = out
        f = out.frame
        return RGBDFrame(f.rgb, f.depth, f.intrinsics, self.T_world_camera, timestamp=f.timestamp)

    def move_base(self, pose: SE2Pose, *, timeout_s: float = 30.0) -> InteractionOutcome:
        """Drive to ``pose`` (believed world frame); the true pose misses it by the localisation error.

        The robot then believes it stands exactly at ``pose``; the error carries over and changes
        with the path driven (:class:`SimulatedRobotConfig`); a zero-length move keeps it.
        Returns ``UNREACHABLE`` (nothing moved) off the floor map or when the footprint would hit
        geometry, ``TIMEOUT`` when the drive would take longer than ``timeout_s``.
        """
        _check_type("pose", pose, SE2Pose, "an SE2Pose")
        timeout = check_positive("timeout_s", timeout_s)
        self.counters["move_base"] += 1
        target, path, duration = _plan_drive(self._true, self._believed, pose)
        if why := base_blocked(self.world, target.x, target.y):
            return self._spend(0.1, OutcomeStatus.UNREACHABLE, why)
        if duration > timeout:
            return self._timeout(timeout, "the drive", duration, "; not started")
        self._true = self._perturb(pose, path)
        self._believed = pose
        return self._spend(duration, OutcomeStatus.SUCCESS)

    def move_camera(
        self, T_world_camera: Transform | Any, *, timeout_s: float = 10.0
    ) -> InteractionOutcome:
        """Move the hand camera to ``T_world_camera`` (believed world frame).

        The robot reports the commanded pose from now on (:attr:`T_world_camera`); the camera
        truly lands with a fresh rigid error (``arm_position_noise``, ``arm_rotation_noise_deg``).
        Returns ``UNREACHABLE`` (nothing moved) beyond the arm's reach or below 5 cm / above
        2 m, ``TIMEOUT`` when the motion would take longer than ``timeout_s``.

        Raises:
            InvalidInputError: For a non-rigid transform.
        """
        T = as_transform(T_world_camera, "T_world_camera").matrix
        timeout = check_positive("timeout_s", timeout_s)
        self.counters["move_camera"] += 1
        T_true = self._to_true() @ T
        p = T_true[:3, 3]
        target = (("camera target", p),)
        if why := _reach_problem(target, self._shoulder_true(), self.config.reach, inner=_HEIGHTS):
            return self._spend(0.1, OutcomeStatus.UNREACHABLE, why)
        cur = self.true_T_world_camera.matrix[:3, 3]
        duration = 0.5 + float(np.linalg.norm(p - cur)) / 0.5
        if duration > timeout:
            return self._timeout(timeout, "the arm motion", duration)
        self._T_body_camera = np.linalg.inv(self._believed.to_transform().matrix) @ T
        self._T_camera_error = draw_arm_error(self._rng, self.config)
        return self._spend(duration, OutcomeStatus.SUCCESS)

    def stow(self) -> InteractionOutcome:
        """Return the arm to its stowed, forward-looking posture (with a fresh arm error)."""
        self.counters["stow"] += 1
        self._T_body_camera = _stow_pose()
        self._T_camera_error = draw_arm_error(self._rng, self.config)
        return self._spend(1.5, OutcomeStatus.SUCCESS)

    def execute(
        self, primitive: MotionPrimitive, *, at: ElementPose, timeout_s: float = 15.0
    ) -> InteractionOutcome:
        """Perform ``primitive`` on the element at ``at`` (both in the believed world frame).

        Both map into the true frame through the base error; the gripper lands with a fresh
        position error (``gripper_noise``). A turn at a door handle drags the door as
        :meth:`follow_trajectory` does; the rules are in the module docstring.

        Returns:
            ``SUCCESS`` when the element actuated (the world changes only then), else
            ``UNREACHABLE``, ``CONTACT_LOST``, ``NO_EFFECT`` or ``TIMEOUT`` with the reason.

        Raises:
            InvalidInputError: For arguments of the wrong type.
        """
        _check_type("primitive", primitive, MotionPrimitive, "a MotionPrimitive")
        _check_type("at", at, ElementPose, "an ElementPose")
        timeout = check_positive("timeout_s", timeout_s)
        self.counters["execute"] += 1
        M = self._to_true()
        slip = draw_gripper_error(self._rng, self.config)
        origin, axis, at_c, at_n = _to_true_frame(M, slip, primitive, at)
        rotation = primitive.type is MotionType.ROTATION
        if rotation and door_handle_at(self.world, at_c) is not None:
            grasp = gripper_frame(ElementPose(at_c, at_n))
            return self._drag(turn_waypoints(grasp, axis, origin), timeout, "execute")
        shoulder, reach = self._shoulder_true(), self.config.reach
        if why := _switch_problem(origin, at_c, at_n, shoulder, reach, rotation=rotation):
            return self._spend(0.1, OutcomeStatus.UNREACHABLE, why)
        duration = 4.0 if rotation else 3.0
        if duration > timeout:
            return self._timeout(timeout, "the motion", duration)
        status, reason = _actuate(self.world, self.config, primitive.type, origin, axis)
        if status is OutcomeStatus.SUCCESS:
            self.counters["execute_success"] += 1
        return self._spend(duration, status, reason)

    def follow_trajectory(
        self, waypoints: Sequence[Transform | Any], *, timeout_s: float = 30.0
    ) -> InteractionOutcome:
        """Grasp the handle at ``waypoints[0]`` and drag it along the gripper ``waypoints``.

        ``waypoints`` are ``T_world_gripper`` (believed world frame), the grasp first, e.g.
        ``opening_trajectory(art, include_grasp=True)``; the path is offset by one fresh gripper
        error (``gripper_noise``) and the door or drawer follows its true hinge / rail.

        Returns:
            ``UNREACHABLE`` or ``TIMEOUT`` (nothing moved) for a waypoint out of reach or a path
            longer than ``timeout_s``, else the outcome of :func:`spotlight.sim.execute_opening`.

        Raises:
            InvalidInputError: For fewer than 2 waypoints or a non-rigid one.
        """
        timeout = check_positive("timeout_s", timeout_s)
        _check_waypoints(waypoints)
        self.counters["follow_trajectory"] += 1
        M = self._to_true()
        M[:3, 3] += draw_gripper_error(self._rng, self.config)
        true = [
            Transform(M @ as_transform(w, f"waypoints[{k}]").matrix, "world", "gripper")
            for k, w in enumerate(waypoints)
        ]
        return self._drag(true, timeout, "follow_trajectory")

    def _drag(self, true: list[Transform], timeout: float, command: str) -> InteractionOutcome:
        """Grasp at ``true[0]`` and drag along ``true`` (true world frame): the one door/drawer path."""
        points = [(f"waypoint {k}", T.translation) for k, T in enumerate(true)]
        shoulder, reach = self._shoulder_true(), self.config.reach
        if why := _reach_problem(points, shoulder, reach, outer="; nothing moved"):
            return self._spend(0.1, OutcomeStatus.UNREACHABLE, why)
        duration = _path_length(true) / SPEED
        if duration > timeout:
            return self._timeout(timeout, "the path", duration, "; not started")
        result = execute_opening(self.world, true)
        self.sim_time_s += result.outcome.duration_s
        if result.outcome.ok:
            self.counters[f"{command}_success"] += 1
        return result.outcome
