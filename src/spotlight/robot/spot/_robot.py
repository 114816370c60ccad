"""``SpotRobot``: the :class:`~spotlight.robot.Robot` verbs on a Boston Dynamics Spot with an arm."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from spotlight._checks import check_positive
from spotlight.errors import InvalidInputError, RobotError, RobotFailure
from spotlight.geometry import Transform, as_transform
from spotlight.robot import HAND_CAMERA, InteractionOutcome, OutcomeStatus, SE2Pose
from spotlight.robot.spot._builders import (
    CommandStep,
    build_hand_camera_command,
    build_plan_commands,
    build_se2_trajectory_command,
    with_body_assist,
)
from spotlight.robot.spot._config import SpotConfig
from spotlight.robot.spot._feedback import StepState
from spotlight.robot.spot._images import (
    frame_from_image_responses,
    hand_camera_extrinsics,
    read_body_pose,
    read_hand_camera_extrinsics,
    read_image_pair,
)
from spotlight.robot.spot._plan import (
    PrimitivePlan,
    UnsupportedPrimitiveError,
    plan_primitive,
    plan_trajectory,
    reach_violations,
)
from spotlight.robot.spot._runner import CommandRunner, step_budget_s
from spotlight.robot.spot._sdk import call_sdk, sdk
from spotlight.types import ElementPose, MotionPrimitive, RGBDFrame

__all__ = ["SpotClients", "SpotRobot"]

logger = logging.getLogger(__name__)

_STATUS = {
    StepState.DONE: OutcomeStatus.SUCCESS,
    StepState.STALLED: OutcomeStatus.STALLED,
    StepState.CANCELLED: OutcomeStatus.CANCELLED,
    StepState.TIMEOUT: OutcomeStatus.TIMEOUT,
    StepState.FAILED: OutcomeStatus.FAILED,
    StepState.NO_EFFECT: OutcomeStatus.NO_EFFECT,
    StepState.CONTACT_LOST: OutcomeStatus.CONTACT_LOST,
    StepState.FROZEN: OutcomeStatus.FAILED,  # raised as RobotError(ESTOPPED) before it gets here
}


@dataclass(frozen=True)
class SpotClients:
    """The SDK clients :class:`SpotRobot` talks through (anything with the same methods works).

    Attributes:
        command: A ``RobotCommandClient``: ``robot_command(command, end_time_secs=...)`` → id,
            ``robot_command_feedback(id)`` → ``RobotCommandFeedbackResponse``.
        image: An ``ImageClient``: ``get_image(requests)`` → list of ``ImageResponse``.
        state: A ``RobotStateClient``: ``get_robot_state()`` → ``RobotState``.
    """

    command: Any
    image: Any
    state: Any

    @classmethod
    def from_robot(cls, robot: Any) -> SpotClients:
        """Get the three clients from an authenticated, time-synced ``bosdyn.client.Robot``."""
        s = _client_modules()
        try:
            return cls(
                command=robot.ensure_client(
                    s.robot_command.RobotCommandClient.default_service_name
                ),
                image=robot.ensure_client(s.image.ImageClient.default_service_name),
                state=robot.ensure_client(s.robot_state.RobotStateClient.default_service_name),
            )
        except sdk().errors as exc:
            raise RobotError(
                f"connecting the SDK clients: {exc}", failure=RobotFailure.SDK
            ) from exc


@dataclass(frozen=True)
class _ClientModules:
    robot_command: Any
    image: Any
    robot_state: Any


def _client_modules() -> _ClientModules:
    """The bosdyn client modules (raises ``MissingDependencyError`` naming the ``spot`` extra)."""
    from spotlight._deps import require

    return _ClientModules(
        robot_command=require("bosdyn.client.robot_command", extra="spot"),
        image=require("bosdyn.client.image", extra="spot"),
        robot_state=require("bosdyn.client.robot_state", extra="spot"),
    )


class SpotRobot:
    """:class:`~spotlight.robot.Robot` on a Spot with an arm, through injected SDK clients.

    The adapter neither acquires the lease, nor powers the robot on, nor handles the e-stop:
    the caller does that (see ``docs/spot.md``) and passes clients whose robot holds the lease.
    Every pose it accepts or returns is in ``config.world_frame`` (``"vision"`` by default),
    which plays the role of spotlight's world frame.

    Args:
        config: A :class:`SpotConfig`.
        clients: :class:`SpotClients` (``SpotClients.from_robot(robot)`` on a real Spot).
        clock: Monotonic clock for deadlines (s); injectable for tests.
        sleep: Sleep between feedback polls; injectable for tests.
        wall_clock: Local wall clock (s since the epoch) for the commands' ``end_time_secs``.

    Raises:
        MissingDependencyError: Without ``bosdyn-client`` (``pip install 'spotlight[spot]'``).
        InvalidInputError: If ``config`` or ``clients`` have the wrong type.
    """

    def __init__(
        self,
        config: SpotConfig,
        clients: SpotClients,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        wall_clock: Callable[[], float] = time.time,
    ) -> None:
        sdk()  # fail early, with the extra's name, when bosdyn is missing
        if not isinstance(config, SpotConfig):
            raise InvalidInputError("config: expected a SpotConfig", argument="config")
        if not isinstance(clients, SpotClients):
            raise InvalidInputError("clients: expected SpotClients", argument="clients")
        self.config = config
        self.clients = clients
        self._clock = clock
        self._runner = CommandRunner(
            config, clients.command, clients.state, clock, sleep, wall_clock
        )
        self._T_hand_camera: Transform | None = None

    @property
    def T_hand_camera(self) -> Transform | None:
        """``T_hand_camera`` from the last hand capture (``None`` before one)."""
        return self._T_hand_camera

    # -- Robot verbs --------------------------------------------------------------------------
    def capture(self, camera: str) -> RGBDFrame:
        """Capture a registered RGB-D frame from a camera of ``config.cameras``.

        ``camera`` is a name of :mod:`spotlight.robot`'s vocabulary
        (:data:`~spotlight.robot.HAND_CAMERA` for the gripper camera, mapped to
        ``hand_color_image`` + ``hand_depth_in_hand_color_frame``). A hand capture also reads
        the robot state to relate the camera to the ``hand`` frame (for :meth:`move_camera`).

        Raises:
            InvalidInputError: For a camera name that is not in ``config.cameras`` (the message
                lists the available ones).
            RobotError: If the SDK call fails or the image responses cannot be used.
        """
        sources = self.config.cameras.get(camera) if isinstance(camera, str) else None
        if sources is None:
            raise InvalidInputError(
                f"camera: unknown camera {camera!r}; available: {sorted(self.config.cameras)}",
                argument="camera",
                expected=f"one of {sorted(self.config.cameras)}",
                got=camera,
            )
        color, depth = read_image_pair(self.clients.image, sources, self.config)
        frame = frame_from_image_responses(color, depth, world_frame=self.config.world_frame)
        if camera == HAND_CAMERA:
            state = call_sdk("get_robot_state", self.clients.state.get_robot_state)
            self._T_hand_camera = hand_camera_extrinsics(color, state)
        return frame

    def move_base(self, pose: SE2Pose, *, timeout_s: float = 30.0) -> InteractionOutcome:
        """Walk the body to an SE(2) pose in the world frame.

        Returns:
            ``SUCCESS`` at the goal (settled when ``base_require_settled``), ``STALLED`` when the
            path is blocked (the base is then stopped: the robot would resume when the path
            clears), ``CANCELLED`` when overridden, ``TIMEOUT`` (stopped), or ``FAILED``.

        Raises:
            RobotError: ``LEASE``, ``ESTOPPED``, ``REFUSED`` or ``SDK`` (the SDK's message kept).
        """
        start = self._clock()
        budget = check_positive("timeout_s", timeout_s)
        cfg = self.config
        cmd = build_se2_trajectory_command(
            pose,
            frame_name=cfg.world_frame,
            max_linear_velocity_mps=cfg.base_max_linear_velocity_mps,
            max_angular_velocity_rps=cfg.base_max_angular_velocity_rps,
        )
        step = CommandStep("move_base", cmd, ("mobility",), max(budget - cfg.feedback_slack_s, 0.0))
        result = self._runner.run(step, start + budget, stop_parts=("mobility",))
        return self._outcome(result.state, result.reason, start)

    def move_camera(
        self, T_world_camera: Transform, *, timeout_s: float = 10.0
    ) -> InteractionOutcome:
        """Move the arm so the hand camera reaches ``T_world_camera`` (OpenCV camera frame).

        Returns ``UNREACHABLE`` (nothing moves) when the hand target lies outside the reach
        shell around the shoulder.

        Raises:
            RobotError: A lost connection or lease, or any other SDK error.
        """
        start = self._clock()
        T = as_transform(T_world_camera, "T_world_camera")
        budget = check_positive("timeout_s", timeout_s)
        T_hand_camera = self._hand_camera_extrinsics()
        T_world_hand = Transform(T.matrix @ T_hand_camera.inverse().matrix)
        unreachable = self._reach_check((T_world_hand,))
        if unreachable:
            return InteractionOutcome(OutcomeStatus.UNREACHABLE, unreachable, 0.0)
        cfg = self.config
        cmd = build_hand_camera_command(
            T,
            T_hand_camera,
            frame_name=cfg.world_frame,
            duration_s=cfg.arm_move_duration_s,
            max_linear_velocity_mps=cfg.arm_max_linear_velocity_mps,
            max_angular_velocity_rps=cfg.arm_max_angular_velocity_rps,
            wrist_tform_hand_m=cfg.wrist_tform_hand_m,
        )
        if cfg.body_assist:
            cmd = with_body_assist(cmd)
        step = CommandStep("move_camera", cmd, ("arm_cartesian",), cfg.arm_move_duration_s)
        result = self._runner.run(step, start + budget, stop_parts=("arm",))
        return self._outcome(result.state, result.reason, start)

    def execute(
        self, primitive: MotionPrimitive, *, at: ElementPose, timeout_s: float = 15.0
    ) -> InteractionOutcome:
        """Push, turn, toggle, pull (drawer) or swing (door) the element at ``at``.

        See :func:`plan_primitive`. Before anything moves, every planned tool pose is checked
        against the reach shell (``UNREACHABLE``) and the plan's nominal duration against
        ``timeout_s`` (``TIMEOUT``, nothing moved). Each command then runs within its own
        budget (its duration plus ``feedback_slack_s``). Impedance feedback decides contact: a
        press or turn that met no resistance is ``NO_EFFECT``, a turn that lost it or a grasp
        that lost the handle ``CONTACT_LOST``. After a failure in contact the claw re-opens and
        the tool retreats; after any failure the arm stows.

        Returns:
            ``SUCCESS``, ``UNREACHABLE``, ``NO_EFFECT``, ``CONTACT_LOST``, ``STALLED``,
            ``CANCELLED``, ``TIMEOUT`` or ``FAILED`` (a translation along the surface).

        Raises:
            RobotError: A refused command, a lost lease, an e-stopped robot, a lost connection
                (``failure`` says which), after a best-effort stop and stow.
        """
        start = self._clock()
        budget = check_positive("timeout_s", timeout_s)
        try:
            plan = plan_primitive(primitive, at, self.config)
        except UnsupportedPrimitiveError as exc:
            return InteractionOutcome(OutcomeStatus.FAILED, str(exc), 0.0)
        return self._checked_perform(plan, start, budget)

    def follow_trajectory(
        self, waypoints: Sequence[Transform], *, timeout_s: float = 30.0
    ) -> InteractionOutcome:
        """Grasp the handle at ``waypoints[0]`` and drag it along the tool ``waypoints``.

        ``waypoints`` are ``T_world_gripper`` in ``config.world_frame``, the grasp first
        (``spotlight.articulated.opening_trajectory(art, include_grasp=True)``); the plan is
        :func:`plan_trajectory` (claw open, approach, grasp, one compliant impedance drag,
        release, retreat). Every pose is reach-checked before anything moves.

        Returns:
            ``SUCCESS``, ``UNREACHABLE`` (nothing moved), ``STALLED``, ``CANCELLED``,
            ``TIMEOUT`` or ``FAILED``; after a failure in contact the claw re-opens and the
            tool retreats.

        Raises:
            InvalidInputError: Fewer than 2 waypoints or a non-rigid one.
            RobotError: A lost connection or lease, or any other SDK error.
        """
        start = self._clock()
        budget = check_positive("timeout_s", timeout_s)
        plan = plan_trajectory(waypoints, self.config)
        return self._checked_perform(plan, start, budget)

    def stow(self) -> InteractionOutcome:
        """Close the claw and stow the arm (one synchronized command, ``stow_timeout_s``).

        Raises:
            RobotError: A lost connection or lease, or any other SDK error.
        """
        start = self._clock()
        step = self._runner.stow_step()
        result = self._runner.run(step, start + step.duration_s, stop_parts=("arm",))
        return self._outcome(result.state, result.reason, start)

    # -- internals ----------------------------------------------------------------------------
    def plan_budget_s(self, plan: PrimitivePlan) -> tuple[float, float]:
        """A plan's nominal duration and its budget (each step's duration plus slack), seconds."""
        steps = build_plan_commands(plan, self.config)
        nominal = sum(st.duration_s for st in steps)
        return nominal, sum(step_budget_s(st, self.config) for st in steps)

    def _checked_perform(
        self, plan: PrimitivePlan, start: float, timeout: float
    ) -> InteractionOutcome:
        unreachable = self._reach_check(plan.targets)
        if unreachable:
            return InteractionOutcome(OutcomeStatus.UNREACHABLE, unreachable, 0.0)
        nominal, budget = self.plan_budget_s(plan)
        if nominal > timeout:
            why = f"the {plan.kind.value} needs {nominal:.1f} s > timeout {timeout:.1f} s; not started"
            return InteractionOutcome(OutcomeStatus.TIMEOUT, why, 0.0)
        return self._perform(plan, start, budget)

    def _perform(self, plan: PrimitivePlan, start: float, budget: float) -> InteractionOutcome:
        """Run a plan's commands in order, each within its budget; back off after a failure."""
        state, reason = self._runner.run_plan(plan, start + budget)
        if state is StepState.DONE:
            logger.info("%s %r done in %.1f s", plan.kind.value, plan.label, self._clock() - start)
        return self._outcome(state, reason, start)

    def _outcome(self, state: StepState, reason: str, start: float) -> InteractionOutcome:
        return InteractionOutcome(_STATUS[state], reason, max(0.0, self._clock() - start))

    def _reach_check(self, targets: tuple[Transform, ...]) -> str:
        cfg = self.config
        problems = reach_violations(
            targets,
            read_body_pose(self.clients.state, cfg.world_frame),
            shoulder_in_body=cfg.shoulder_in_body,
            min_reach_m=cfg.min_reach_m,
            max_reach_m=cfg.max_reach_m,
        )
        return "out of the arm's reach: " + "; ".join(problems) if problems else ""

    def _hand_camera_extrinsics(self) -> Transform:
        """``T_hand_camera``: from the last hand capture, else from one hand colour image."""
        if self._T_hand_camera is None:
            self._T_hand_camera = read_hand_camera_extrinsics(
                self.clients.image, self.clients.state, self.config
            )
        return self._T_hand_camera
