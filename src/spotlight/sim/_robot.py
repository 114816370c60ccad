"""A simulated mobile manipulator with a hand RGB-D camera, implementing :class:`spotlight.robot.Robot`."""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

from spotlight._checks import check_positive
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
from spotlight.types import ElementPose, MotionPrimitive, MotionType, RGBDFrame

__all__ = ["SimulatedRobot"]

logger = logging.getLogger(__name__)

_SHOULDER = np.array([0.2, 0.0, 0.7])  # body frame
_TURN_PATH = 0.5  # m of path per radian turned: the feet of a turning base travel about that far
_CAM_FROM_LOOK = np.array(
    [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
)  # cols: cam x,y,z in body


def _small_rigid(rotvec: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """4x4 rigid transform from a rotation vector (rad) and a translation (m)."""
    T = np.eye(4)
    theta = float(np.linalg.norm(rotvec))
    if theta > 0.0:
        k = rotvec / theta
        K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        T[:3, :3] = np.eye(3) + math.sin(theta) * K + (1.0 - math.cos(theta)) * K @ K
    T[:3, 3] = translation
    return T


def _outcome(status: OutcomeStatus, reason: str, duration: float) -> InteractionOutcome:
    return InteractionOutcome(status, reason, duration)


class SimulatedRobot:
    """A mobile base with an arm-mounted RGB-D hand camera and a gripper, in a :class:`World`.

    The robot keeps a *true* state and a *believed* one (what its odometry and arm kinematics
    report); the pipeline only ever sees the believed one. Four error sources of a real legged
    manipulator (a Boston Dynamics Spot with its arm) separate the two, each a constructor
    argument (standard deviations; all 0 gives the ideal robot):

    * **Base localisation** (:meth:`move_base`): the robot believes it stands exactly at the
      commanded pose; the true pose misses it by an SE(2) error that is *correlated along the
      path*, as the estimate of an on-board localisation against a map (Spot's) is: odometry
      drift builds up over a drive, the map bounds it. The error follows an Ornstein-Uhlenbeck
      process in the path length ``s`` (metres driven plus 0.5 m per radian turned):
      ``e' = a·e + sqrt(1 - a²)·σ·ξ``, ``a = exp(-s / drift_length)``, with stationary σ
      ``localization_noise`` per axis and ``heading_noise_deg``. So the error is neither fresh
      per move nor compounding without bound: it carries over from move to move, a short drive
      changes it by about ``σ·sqrt(2 s / drift_length)`` (drift that grows with the distance),
      a long tour forgets it, and it never exceeds its stationary spread. While the base stays
      put the error is constant, so what the camera sees and what the gripper does agree; a
      drive between perceiving and acting (a coarse look from afar, then close-ups) shifts
      one against the other by that drive's change.
    * **Hand-camera pose** (:meth:`move_camera`, :meth:`stow`): every arm move lands with a
      fresh rigid error of the camera in its own frame — position σ ``arm_position_noise`` per
      axis, rotation σ ``arm_rotation_noise_deg`` per axis about the camera centre — from the
      arm's kinematics and the body's sway on its legs. Frames from :meth:`capture` are
      rendered from the true camera pose but report the commanded one, so views from
      different arm poses are independently wrong: averaging N views shrinks the error about
      1/√N, a single view keeps all of it.
    * **Gripper execution** (:meth:`execute`, :meth:`follow_trajectory`): the gripper lands
      with a fresh position error of σ ``gripper_noise`` per axis (the arm's tracking error and
      the body's compliance while it reaches out). It does not average over views.
    * **Sensor**: depth and image noise of the hand camera (:class:`SensorModel`).

    The defaults are assumptions about a legged mobile manipulator of Spot's class, not
    measurements of a particular robot:

    * base: bounded at 2 cm per axis and 0.75° (the few-centimetre accuracy of map-based
      localisation of a legged robot), decorrelating over 5 m of path; a 0.6 m drive then
      changes the error by about 1 cm and 0.35°, a 1.2 m drive that turns 22.5° by about
      1.4 cm and 0.5° — in line with the 1–3 % of the distance that legged kinematic-inertial
      odometry is commonly reported to drift;
    * hand camera: 4 mm and 0.4° per axis per arm move. Joint encoders and a factory hand-eye
      calibration are good to about a millimetre, but the arm's joints deflect under its own
      weight at up to 1 m reach and the body, standing on compliant legs, shifts and tilts by
      a few tenths of a degree when the arm moves (0.2° at a 1 m lever is 3.5 mm); the state
      estimate does not see all of it;
    * gripper: 2 mm per axis (the arm's Cartesian tracking error at contact).

    Every σ 0 (and ``SensorModel.ideal()``) gives the ideal robot of the tests.

    Physical rules of :meth:`execute` (tolerances are constructor arguments):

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
      its handle.

    Every failure returns an :class:`~spotlight.robot.InteractionOutcome` with a reason.
    Targets beyond ``reach`` metres of the shoulder give ``UNREACHABLE`` and change nothing.

    Args:
        world: The world to act in (modified by successful actions).
        seed: Seed of every error above and of the sensor noise.
        localization_noise: Bound (stationary σ) of the base position error, m per axis.
        heading_noise_deg: Bound (stationary σ) of the base heading error, degrees.
        drift_length: Path length over which the base error decorrelates, m.
        arm_position_noise: Hand-camera position error σ per arm move, m per axis.
        arm_rotation_noise_deg: Hand-camera rotation error σ per arm move, degrees per axis.
        gripper_noise: Gripper position error σ per execution, m per axis.
        reach: Arm reach from the shoulder, m.
        image_size: (width, height) of the hand camera.
        sensor: Sensor model of the hand camera.
        push_tolerance_deg: Largest angle between push motion and press direction.
        turn_tolerance_deg: Largest angle between rotation axis and the knob/lever axis.
        center_tolerance: Largest distance of a turn's origin from the knob axis, m.
    """

    def __init__(
        self,
        world: World,
        *,
        seed: int = 0,
        localization_noise: float = 0.02,
        heading_noise_deg: float = 0.75,
        drift_length: float = 5.0,
        arm_position_noise: float = 0.004,
        arm_rotation_noise_deg: float = 0.4,
        gripper_noise: float = 0.002,
        reach: float = 1.0,
        image_size: tuple[int, int] = (640, 480),
        sensor: SensorModel | None = None,
        push_tolerance_deg: float = 20.0,
        turn_tolerance_deg: float = 15.0,
        center_tolerance: float = 0.008,
    ) -> None:
        if not isinstance(world, World):
            raise InvalidInputError(
                f"world: expected a World, got {type(world).__name__}", argument="world"
            )
        self.world = world
        self.localization_noise = check_positive(
            "localization_noise", localization_noise, allow_zero=True
        )
        self.heading_noise_deg = check_positive(
            "heading_noise_deg", heading_noise_deg, allow_zero=True
        )
        self.drift_length = check_positive("drift_length", drift_length)
        self.arm_position_noise = check_positive(
            "arm_position_noise", arm_position_noise, allow_zero=True
        )
        self.arm_rotation_noise_deg = check_positive(
            "arm_rotation_noise_deg", arm_rotation_noise_deg, allow_zero=True
        )
        self.gripper_noise = check_positive("gripper_noise", gripper_noise, allow_zero=True)
        self.reach = check_positive("reach", reach)
        self.push_tolerance_deg = check_positive("push_tolerance_deg", push_tolerance_deg)
        self.turn_tolerance_deg = check_positive("turn_tolerance_deg", turn_tolerance_deg)
        self.center_tolerance = check_positive("center_tolerance", center_tolerance)
        self.intrinsics = default_intrinsics(*image_size)
        self.sensor = sensor if sensor is not None else SensorModel()
        self._rng = np.random.default_rng(seed)
        x, y, yaw = world.robot_start
        self._believed = SE2Pose(x, y, yaw)
        self._true = self._perturb(self._believed)
        self._T_body_camera = self._stow_pose()
        self._T_camera_error = self._arm_error()
        self.counters: Counter[str] = Counter()
        self.sim_time_s = 0.0
        self.last_render: RenderedFrame | None = None

    # -- state ----------------------------------------------------------------------------------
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
        return Transform(
            self._believed.to_transform().matrix @ self._T_body_camera, "world", HAND_CAMERA
        )

    @property
    def true_T_world_camera(self) -> Transform:
        """The true hand camera pose (ground truth)."""
        return Transform(
            self._true.to_transform().matrix @ self._T_body_camera @ self._T_camera_error,
            "world",
            HAND_CAMERA,
        )

    @property
    def action_count(self) -> int:
        """Number of motion commands (base, arm, execute, stow) issued so far."""
        return sum(self.counters[k] for k in ("move_base", "move_camera", "execute", "stow"))

    def _base_error(self) -> np.ndarray:
        """Current (dx, dy, dyaw) of the true base pose against the believed one (m, m, rad)."""
        t, b = self._true, self._believed
        return np.array([t.x - b.x, t.y - b.y, math.remainder(t.yaw - b.yaw, 2 * math.pi)])

    def _perturb(self, pose: SE2Pose, path: float | None = None) -> SE2Pose:
        """The true pose for a believed ``pose`` reached after ``path`` m (None: a fresh, stationary error).

        The error follows an Ornstein-Uhlenbeck process in the path length:
        ``e' = a·e + sqrt(1 - a²)·σ·ξ`` with ``a = exp(-path / drift_length)``.
        """
        sigma = np.array(
            [self.localization_noise, self.localization_noise, math.radians(self.heading_noise_deg)]
        )
        xi = self._rng.normal(0.0, 1.0, 3)
        if path is None:
            e = sigma * xi
        else:
            a = math.exp(-path / self.drift_length)
            e = a * self._base_error() + math.sqrt(max(0.0, 1.0 - a * a)) * sigma * xi
        return SE2Pose(pose.x + float(e[0]), pose.y + float(e[1]), pose.yaw + float(e[2]))

    def _arm_error(self) -> np.ndarray:
        """A fresh rigid error ``T_commanded_true`` of the hand camera, in the camera frame."""
        e = self._rng.normal(0.0, 1.0, 6)
        return _small_rigid(
            e[:3] * math.radians(self.arm_rotation_noise_deg), e[3:] * self.arm_position_noise
        )

    def _gripper_error(self) -> np.ndarray:
        """A fresh (3,) position error of the gripper, world frame, m."""
        out: np.ndarray = self._rng.normal(0.0, 1.0, 3) * self.gripper_noise
        return out

    @staticmethod
    def _stow_pose() -> np.ndarray:
        T = np.eye(4)
        pitch = math.radians(10.0)  # looking slightly down
        c, s = math.cos(pitch), math.sin(pitch)
        Rp = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        T[:3, :3] = Rp @ _CAM_FROM_LOOK
        T[:3, 3] = (0.45, 0.0, 1.1)
        return T

    def _to_true(self) -> np.ndarray:
        """``T_true_believed``: maps believed world coordinates to true world coordinates."""
        Tt = self._true.to_transform().matrix
        Tb = self._believed.to_transform().matrix
        out: np.ndarray = Tt @ np.linalg.inv(Tb)
        return out

    def _shoulder_true(self) -> np.ndarray:
        out: np.ndarray = self._true.to_transform().apply(_SHOULDER)
        return out

    # -- Robot protocol -------------------------------------------------------------------------
    def capture(self, camera: str) -> RGBDFrame:
        """Render the hand camera. Only ``"hand_camera"`` exists.

        Raises:
            InvalidInputError: For another camera name.
        """
        if camera != HAND_CAMERA:
            raise InvalidInputError(
                f"camera: unknown {camera!r}; this robot has {HAND_CAMERA!r}", argument="camera"
            )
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

        The robot then believes it stands exactly at ``pose``. The error carries over from the
        previous pose and changes with the path driven (metres plus 0.5 m per radian turned):
        a short drive changes it little, a long one draws it afresh from its bounded spread
        (see the class docstring). A zero-length move keeps it.

        Returns ``UNREACHABLE`` (nothing moved) off the floor map or when the footprint would hit
        geometry, ``TIMEOUT`` when the drive would take longer than ``timeout_s``.
        """
        if not isinstance(pose, SE2Pose):
            raise InvalidInputError(
                f"pose: expected an SE2Pose, got {type(pose).__name__}", argument="pose"
            )
        timeout = check_positive("timeout_s", timeout_s)
        self.counters["move_base"] += 1
        p_true = self._to_true() @ np.array([pose.x, pose.y, 0.0, 1.0])
        target_true = SE2Pose(
            float(p_true[0]), float(p_true[1]), pose.yaw + (self._true.yaw - self._believed.yaw)
        )
        why = base_blocked(self.world, target_true.x, target_true.y)
        if why:
            self.sim_time_s += 0.1
            return _outcome(OutcomeStatus.UNREACHABLE, why, 0.1)
        dist = math.hypot(pose.x - self._believed.x, pose.y - self._believed.y)
        dyaw = abs(math.remainder(pose.yaw - self._believed.yaw, 2 * math.pi))
        duration = 0.5 + dist / 0.5 + dyaw / 1.0
        if duration > timeout:
            self.sim_time_s += timeout
            return _outcome(
                OutcomeStatus.TIMEOUT,
                f"the drive needs {duration:.1f} s > timeout {timeout:.1f} s; not started",
                timeout,
            )
        self._true = self._perturb(pose, dist + _TURN_PATH * dyaw)
        self._believed = pose
        self.sim_time_s += duration
        return _outcome(OutcomeStatus.SUCCESS, "", duration)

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
        d = float(np.linalg.norm(p - self._shoulder_true()))
        if d > self.reach or not 0.05 <= p[2] <= 2.0:
            self.sim_time_s += 0.1
            return _outcome(
                OutcomeStatus.UNREACHABLE,
                f"camera target {d:.2f} m from the shoulder at height {p[2]:.2f} m (reach {self.reach:.2f} m, height 0.05-2.0 m)",
                0.1,
            )
        cur = self.true_T_world_camera.matrix[:3, 3]
        duration = 0.5 + float(np.linalg.norm(p - cur)) / 0.5
        if duration > timeout:
            self.sim_time_s += timeout
            return _outcome(
                OutcomeStatus.TIMEOUT,
                f"the arm motion needs {duration:.1f} s > timeout {timeout:.1f} s",
                timeout,
            )
        self._T_body_camera = np.linalg.inv(self._believed.to_transform().matrix) @ T
        self._T_camera_error = self._arm_error()
        self.sim_time_s += duration
        return _outcome(OutcomeStatus.SUCCESS, "", duration)

    def stow(self) -> InteractionOutcome:
        """Return the arm to its stowed, forward-looking posture (with a fresh arm error)."""
        self.counters["stow"] += 1
        self._T_body_camera = self._stow_pose()
        self._T_camera_error = self._arm_error()
        self.sim_time_s += 1.5
        return _outcome(OutcomeStatus.SUCCESS, "", 1.5)

    def execute(
        self, primitive: MotionPrimitive, *, at: ElementPose, timeout_s: float = 15.0
    ) -> InteractionOutcome:
        """Perform ``primitive`` on the element at ``at`` (both in the believed world frame).

        The primitive is mapped into the true frame through the base error, and the gripper
        lands with a fresh position error of σ ``gripper_noise`` per axis.

        Returns:
            ``SUCCESS`` when the element actuated (its state and wired lamps changed);
            otherwise ``UNREACHABLE``, ``CONTACT_LOST``, ``NO_EFFECT`` or ``TIMEOUT`` with the
            reason. Nothing in the world changes unless the status is ``SUCCESS``.

        Raises:
            InvalidInputError: For arguments of the wrong type.
        """
        if not isinstance(primitive, MotionPrimitive):
            raise InvalidInputError(
                f"primitive: expected a MotionPrimitive, got {type(primitive).__name__}",
                argument="primitive",
            )
        if not isinstance(at, ElementPose):
            raise InvalidInputError(
                f"at: expected an ElementPose, got {type(at).__name__}", argument="at"
            )
        timeout = check_positive("timeout_s", timeout_s)
        self.counters["execute"] += 1
        M = self._to_true()
        slip = self._gripper_error()
        origin = M[:3, :3] @ primitive.origin + M[:3, 3] + slip
        axis = M[:3, :3] @ primitive.axis
        at_c = M[:3, :3] @ at.center + M[:3, 3] + slip
        at_n = M[:3, :3] @ at.normal
        if primitive.type is MotionType.ROTATION and door_handle_at(self.world, at_c) is not None:
            grasp = gripper_frame(ElementPose(at_c, at_n))
            return self._drag(turn_waypoints(grasp, axis, origin), timeout, "execute")
        shoulder = self._shoulder_true()
        contact = (
            at_c
            if primitive.type is MotionType.ROTATION and np.linalg.norm(origin - at_c) > 0.1
            else origin
        )
        for name, pt in (("contact point", contact), ("target", at_c)):
            d = float(np.linalg.norm(pt - shoulder))
            if d > self.reach or not 0.05 <= pt[2] <= 2.0:
                self.sim_time_s += 0.1
                return _outcome(
                    OutcomeStatus.UNREACHABLE,
                    f"{name} {d:.2f} m from the shoulder at height {pt[2]:.2f} m (reach {self.reach:.2f} m)",
                    0.1,
                )
        if float(np.dot(at_n, shoulder - at_c)) <= 0:
            self.sim_time_s += 0.1
            return _outcome(OutcomeStatus.UNREACHABLE, "the target faces away from the robot", 0.1)
        duration = 3.0 if primitive.type is MotionType.TRANSLATION else 4.0
        if duration > timeout:
            self.sim_time_s += timeout
            return _outcome(
                OutcomeStatus.TIMEOUT,
                f"the motion needs {duration:.1f} s > timeout {timeout:.1f} s",
                timeout,
            )
        self.sim_time_s += duration
        if primitive.type is MotionType.TRANSLATION:
            status, reason = push(self.world, origin, -axis, tolerance_deg=self.push_tolerance_deg)
        else:
            status, reason = turn(
                self.world,
                origin,
                axis,
                tolerance_deg=self.turn_tolerance_deg,
                center_tolerance=self.center_tolerance,
            )
        if status is OutcomeStatus.SUCCESS:
            self.counters["execute_success"] += 1
        logger.debug(
            "execute %s at %s: %s %s",
            primitive.type.value,
            np.round(origin, 3),
            status.value,
            reason,
        )
        return _outcome(status, reason, duration)

    def follow_trajectory(
        self, waypoints: Sequence[Transform | Any], *, timeout_s: float = 30.0
    ) -> InteractionOutcome:
        """Grasp the handle at ``waypoints[0]`` and drag it along the gripper ``waypoints``.

        ``waypoints`` are ``T_world_gripper`` in the believed world frame, the grasp first (e.g.
        ``spotlight.articulated.opening_trajectory(art, include_grasp=True)``); the whole path is
        offset by one fresh gripper error (``gripper_noise``); the door or drawer follows its true hinge / rail as in :func:`spotlight.sim.execute_opening`.

        Returns:
            ``UNREACHABLE`` (nothing moved) when a waypoint is beyond ``reach`` or outside
            heights 0.05-2 m, ``TIMEOUT`` (nothing moved) when the path takes longer than
            ``timeout_s``, else the outcome of :func:`spotlight.sim.execute_opening`.

        Raises:
            InvalidInputError: For fewer than 2 waypoints or a non-rigid one.
        """
        timeout = check_positive("timeout_s", timeout_s)
        if isinstance(waypoints, (str, bytes)) or not isinstance(waypoints, Sequence):
            raise InvalidInputError("waypoints: expected a sequence of poses", argument="waypoints")
        self.counters["follow_trajectory"] += 1
        M = self._to_true()
        M[:3, 3] += self._gripper_error()
        true = [
            Transform(M @ as_transform(w, f"waypoints[{k}]").matrix, "world", "gripper")
            for k, w in enumerate(waypoints)
        ]
        return self._drag(true, timeout, "follow_trajectory")

    def _drag(self, true: list[Transform], timeout: float, command: str) -> InteractionOutcome:
        """Grasp at ``true[0]`` and drag along ``true`` (true world frame): the one door/drawer path."""
        shoulder = self._shoulder_true()
        for k, T in enumerate(true):
            p = T.translation
            d = float(np.linalg.norm(p - shoulder))
            if d > self.reach or not 0.05 <= p[2] <= 2.0:
                self.sim_time_s += 0.1
                return _outcome(
                    OutcomeStatus.UNREACHABLE,
                    f"waypoint {k} {d:.2f} m from the shoulder at height {p[2]:.2f} m (reach {self.reach:.2f} m); nothing moved",
                    0.1,
                )
        length = sum(
            float(np.linalg.norm(true[k].translation - true[k - 1].translation))
            for k in range(1, len(true))
        )
        duration = length / SPEED
        if duration > timeout:
            self.sim_time_s += timeout
            return _outcome(
                OutcomeStatus.TIMEOUT,
                f"the path needs {duration:.1f} s > timeout {timeout:.1f} s; not started",
                timeout,
            )
        result = execute_opening(self.world, true)
        self.sim_time_s += result.outcome.duration_s
        if result.outcome.ok:
            self.counters[f"{command}_success"] += 1
        return result.outcome
