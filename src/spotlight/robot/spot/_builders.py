"""Pure functions that build the SDK's ``RobotCommand`` and ``ImageRequest`` protos.

Each builder only creates protos (no client, no network, no clock), so tests check every field.
Commands go to ``RobotCommandClient.robot_command(cmd, end_time_secs=...)``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from spotlight._checks import as_array, check_finite_number, check_in_range, check_positive
from spotlight._deps import require
from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform, as_transform
from spotlight.robot import SE2Pose
from spotlight.robot.spot._config import (
    CLAW_OPEN_ANGLE_RAD,
    FORCE_CAP_N,
    TORQUE_CAP_NM,
    WRIST_TFORM_HAND_M,
    SpotConfig,
)
from spotlight.robot.spot._plan import PlanStep, PrimitivePlan, StepKind, plan_primitive
from spotlight.robot.spot._sdk import sdk, se3_pose_proto
from spotlight.types import ElementPose, MotionPrimitive

__all__ = [
    "CLAW_OPEN_ANGLE_RAD",
    "CommandStep",
    "FeedbackPart",
    "build_arm_cartesian_command",
    "build_back_off_commands",
    "build_gripper_command",
    "build_hand_camera_command",
    "build_image_requests",
    "build_impedance_command",
    "build_plan_commands",
    "build_primitive_commands",
    "build_se2_trajectory_command",
    "build_stop_command",
    "build_stow_command",
    "plan_tool",
    "with_body_assist",
]

FeedbackPart = Literal["mobility", "arm_cartesian", "arm_impedance", "arm_named", "gripper"]


@dataclass(frozen=True)
class CommandStep:
    """One ``RobotCommand`` to send and how to read its feedback.

    Attributes:
        name: Phase name (``"approach"``, ``"press"`` …).
        command: The ``bosdyn.api.RobotCommand``.
        parts: Feedback parts that must all report done.
        duration_s: Nominal duration of the motion, seconds.
        contact: Whether the tool touches the element during or after this step.
        stall_ok: Whether a STALLED report means "done" for this step (impedance presses and
            turns stopped by the surface; their contact check decides).
        check: The plan step's contact check (see :class:`~spotlight.robot.spot.PlanStep`).
    """

    name: str
    command: Any
    parts: tuple[FeedbackPart, ...]
    duration_s: float
    contact: bool = False
    stall_ok: bool = False
    check: str = ""


def _duration(seconds: float) -> Any:
    d = require("google.protobuf.duration_pb2", extra="spot").Duration()
    d.FromNanoseconds(round(seconds * 1e9))
    return d


def _frame(frame_name: str) -> str:
    if not isinstance(frame_name, str) or not frame_name:
        raise InvalidInputError(
            f"frame_name: expected a non-empty Spot frame name, got {frame_name!r}",
            argument="frame_name",
        )
    return frame_name


def _robot_command(**synchro: Any) -> Any:
    s = sdk()
    return s.robot_command_pb2.RobotCommand(
        synchronized_command=s.synchronized_command_pb2.SynchronizedCommand.Request(**synchro)
    )


def _mobility_params(**fields: Any) -> Any:
    """``MobilityParams`` with a valid locomotion hint (``HINT_AUTO``, never ``HINT_UNKNOWN``)."""
    s = sdk()
    return s.spot_command_pb2.MobilityParams(locomotion_hint=s.spot_command_pb2.HINT_AUTO, **fields)


def with_body_assist(command: Any) -> Any:
    """``command`` plus a stand with hip-height and body-yaw assist for manipulation.

    The SDK's ``arm_impedance_control`` example sends its arm commands this way, so the body
    follows the arm; the stand's own feedback is not waited on.
    """
    s = sdk()
    spot = s.spot_command_pb2
    assist = spot.BodyControlParams.BodyAssistForManipulation(
        enable_hip_height_assist=True, enable_body_yaw_assist=True
    )
    params = _mobility_params(
        body_control=spot.BodyControlParams(body_assist_for_manipulation=assist)
    )
    mobility = s.mobility_command_pb2.MobilityCommand.Request(
        stand_request=s.basic_command_pb2.StandCommand.Request()
    )
    mobility.params.Pack(params)
    out = s.robot_command_pb2.RobotCommand()
    out.CopyFrom(command)
    out.synchronized_command.mobility_command.CopyFrom(mobility)
    return out


def build_image_requests(
    color_source: str,
    depth_source: str,
    *,
    quality_percent: int = 75,
    color_format: Literal["jpeg", "raw"] = "jpeg",
) -> list[Any]:
    """The two ``ImageRequest`` protos of one RGB-D capture (colour first, then depth).

    Args:
        color_source: Colour image source, e.g. ``"hand_color_image"``.
        depth_source: Depth source registered to it, e.g. ``"hand_depth_in_hand_color_frame"``.
        quality_percent: JPEG quality (1–100) of the colour image.
        color_format: ``"jpeg"`` or ``"raw"`` colour encoding; depth is always RAW uint16.

    Returns:
        ``[color_request, depth_request]`` for ``ImageClient.get_image``.
    """
    for name, value in (("color_source", color_source), ("depth_source", depth_source)):
        if not isinstance(value, str) or not value:
            raise InvalidInputError(f"{name}: expected an image source name", argument=name)
    q = check_in_range("quality_percent", quality_percent, 1, 100)
    if color_format not in ("jpeg", "raw"):
        raise InvalidInputError(
            f"color_format: expected 'jpeg' or 'raw', got {color_format!r}", argument="color_format"
        )
    image = sdk().image_pb2
    fmt = image.Image.FORMAT_JPEG if color_format == "jpeg" else image.Image.FORMAT_RAW
    color = image.ImageRequest(
        image_source_name=color_source,
        quality_percent=q,
        image_format=fmt,
        pixel_format=image.Image.PIXEL_FORMAT_RGB_U8,
    )
    depth = image.ImageRequest(
        image_source_name=depth_source,
        quality_percent=100.0,
        image_format=image.Image.FORMAT_RAW,
        pixel_format=image.Image.PIXEL_FORMAT_DEPTH_U16,
    )
    return [color, depth]


def build_se2_trajectory_command(
    pose: SE2Pose,
    *,
    frame_name: str = "vision",
    duration_s: float = 0.0,
    max_linear_velocity_mps: float = 0.5,
    max_angular_velocity_rps: float = 0.8,
) -> Any:
    """A mobility command that walks the body to an SE(2) pose.

    Args:
        pose: Goal ``(x, y, yaw)`` of the body in ``frame_name`` (m, rad).
        frame_name: Spot frame of the goal, ``"vision"`` or ``"odom"``.
        duration_s: Time of the goal point after the command starts (0: as fast as allowed).
        max_linear_velocity_mps: Body speed limit, applied to x and y (m/s).
        max_angular_velocity_rps: Yaw-rate limit (rad/s).

    Returns:
        ``RobotCommand`` with ``synchronized_command.mobility_command.se2_trajectory_request``
        and ``MobilityParams.vel_limit``. Send it with an ``end_time_secs``.
    """
    if not isinstance(pose, SE2Pose):
        raise InvalidInputError(
            f"pose: expected an SE2Pose, got {type(pose).__name__}", argument="pose"
        )
    frame = _frame(frame_name)
    t = check_finite_number("duration_s", duration_s)
    if t < 0:
        raise InvalidInputError("duration_s: must be >= 0", argument="duration_s")
    v = check_positive("max_linear_velocity_mps", max_linear_velocity_mps)
    w = check_positive("max_angular_velocity_rps", max_angular_velocity_rps)
    s = sdk()
    g, traj = s.geometry_pb2, s.trajectory_pb2
    point = traj.SE2TrajectoryPoint(
        pose=g.SE2Pose(position=g.Vec2(x=pose.x, y=pose.y), angle=pose.yaw),
        time_since_reference=_duration(t),
    )
    request = s.basic_command_pb2.SE2TrajectoryCommand.Request(
        se2_frame_name=frame, trajectory=traj.SE2Trajectory(points=[point])
    )
    limit = g.SE2VelocityLimit(
        max_vel=g.SE2Velocity(linear=g.Vec2(x=v, y=v), angular=w),
        min_vel=g.SE2Velocity(linear=g.Vec2(x=-v, y=-v), angular=-w),
    )
    params = _mobility_params(vel_limit=limit)
    mobility = s.mobility_command_pb2.MobilityCommand.Request(se2_trajectory_request=request)
    mobility.params.Pack(params)
    return _robot_command(mobility_command=mobility)


def _wrist_tform_tool(wrist_tform_tool_m: Sequence[float]) -> Any:
    t = as_array("wrist_tform_tool_m", wrist_tform_tool_m, (3,))
    M = np.eye(4)
    M[:3, 3] = t
    return se3_pose_proto(M)


def _se3_trajectory(poses: Sequence[Transform], times_s: Sequence[float]) -> Any:
    if len(poses) == 0 or len(poses) != len(times_s):
        raise InvalidInputError(
            f"times_s: need one time per pose, got {len(times_s)} times for {len(poses)} poses",
            argument="times_s",
        )
    times = [check_finite_number("times_s", t) for t in times_s]
    if times[0] <= 0 or any(b <= a for a, b in itertools.pairwise(times)):
        raise InvalidInputError(
            f"times_s: must be positive and increasing, got {times}", argument="times_s"
        )
    traj = sdk().trajectory_pb2
    pts = [
        traj.SE3TrajectoryPoint(
            pose=se3_pose_proto(as_transform(T, "poses")), time_since_reference=_duration(t)
        )
        for T, t in zip(poses, times, strict=True)
    ]
    return traj.SE3Trajectory(points=pts)


def build_arm_cartesian_command(
    T_world_tool: Transform,
    *,
    frame_name: str = "vision",
    duration_s: float = 2.0,
    max_linear_velocity_mps: float = 0.5,
    max_angular_velocity_rps: float = 1.5,
    wrist_tform_tool_m: Sequence[float] = WRIST_TFORM_HAND_M,
    max_pos_tracking_error_m: float | None = None,
    max_rot_tracking_error_rad: float | None = None,
) -> Any:
    """An ``ArmCartesianCommand`` moving the tool frame to one pose.

    Args:
        T_world_tool: Goal pose of the tool in ``frame_name`` (a Transform or (4, 4) array).
        frame_name: Root frame; the task frame equals it (``root_tform_task`` identity).
        duration_s: When the goal should be reached after the command starts (s).
        max_linear_velocity_mps: Tool speed limit (m/s).
        max_angular_velocity_rps: Tool angular speed limit (rad/s).
        wrist_tform_tool_m: (3,) tool origin in ``arm0.link_wr1`` (m); axes as the wrist's.
        max_pos_tracking_error_m: The robot cancels the move beyond this tracking error (m).
        max_rot_tracking_error_rad: Likewise for the orientation (rad).

    Returns:
        ``RobotCommand`` with ``synchronized_command.arm_command.arm_cartesian_command``.
    """
    T = as_transform(T_world_tool, "T_world_tool")
    t = check_positive("duration_s", duration_s)
    s = sdk()
    request = s.arm_command_pb2.ArmCartesianCommand.Request(
        root_frame_name=_frame(frame_name),
        root_tform_task=se3_pose_proto(np.eye(4)),
        wrist_tform_tool=_wrist_tform_tool(wrist_tform_tool_m),
        pose_trajectory_in_task=_se3_trajectory([T], [t]),
    )
    if max_pos_tracking_error_m is not None:
        request.max_pos_tracking_error.value = check_positive(
            "max_pos_tracking_error_m", max_pos_tracking_error_m
        )
    if max_rot_tracking_error_rad is not None:
        request.max_rot_tracking_error.value = check_positive(
            "max_rot_tracking_error_rad", max_rot_tracking_error_rad
        )
    request.max_linear_velocity.value = check_positive(
        "max_linear_velocity_mps", max_linear_velocity_mps
    )
    request.max_angular_velocity.value = check_positive(
        "max_angular_velocity_rps", max_angular_velocity_rps
    )
    arm = s.arm_command_pb2.ArmCommand.Request(arm_cartesian_command=request)
    return _robot_command(arm_command=arm)


def build_hand_camera_command(
    T_world_camera: Transform,
    T_hand_camera: Transform,
    *,
    frame_name: str = "vision",
    duration_s: float = 2.0,
    max_linear_velocity_mps: float = 0.5,
    max_angular_velocity_rps: float = 1.5,
    wrist_tform_hand_m: Sequence[float] = WRIST_TFORM_HAND_M,
) -> Any:
    """An ``ArmCartesianCommand`` that puts the hand camera at ``T_world_camera``.

    The tool frame is the SDK's ``hand`` frame, so the goal is
    ``T_world_hand = T_world_camera @ inv(T_hand_camera)``.

    Args:
        T_world_camera: Desired camera pose (OpenCV camera frame) in ``frame_name``.
        T_hand_camera: The camera sensor frame in the hand frame (from an image response's
            robot-state snapshot's ``hand`` joined to the image's sensor chain).
        frame_name: Root frame (``"vision"`` or ``"odom"``).
        duration_s: Move duration (s).
        max_linear_velocity_mps: Tool speed limit (m/s).
        max_angular_velocity_rps: Tool angular speed limit (rad/s).
        wrist_tform_hand_m: (3,) ``hand`` origin in ``arm0.link_wr1`` (m).
    """
    T_wc = as_transform(T_world_camera, "T_world_camera")
    T_hc = as_transform(T_hand_camera, "T_hand_camera")
    T_world_hand = Transform(T_wc.matrix @ T_hc.inverse().matrix)
    return build_arm_cartesian_command(
        T_world_hand,
        frame_name=frame_name,
        duration_s=duration_s,
        max_linear_velocity_mps=max_linear_velocity_mps,
        max_angular_velocity_rps=max_angular_velocity_rps,
        wrist_tform_tool_m=wrist_tform_hand_m,
    )


def build_impedance_command(
    poses: Sequence[Transform],
    times_s: Sequence[float],
    *,
    frame_name: str = "vision",
    stiffness: Sequence[float] = (200.0, 500.0, 500.0, 60.0, 60.0, 60.0),
    damping: Sequence[float] = (2.5, 2.5, 2.5, 1.0, 1.0, 1.0),
    wrench: Sequence[float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    max_force_n: float = 20.0,
    max_torque_nm: float = 5.0,
    wrist_tform_tool_m: Sequence[float] = WRIST_TFORM_HAND_M,
) -> Any:
    """An ``ArmImpedanceCommand`` following a tool trajectory with a feed-forward wrench.

    Args:
        poses: Desired ``T_world_tool`` poses in ``frame_name`` (task frame = root frame).
        times_s: Time of each pose after the command starts, positive and increasing (s).
        frame_name: Root frame (``"vision"``, ``"odom"``, ``"body"`` or ``"flat_body"``).
        stiffness: (6,) non-negative diagonal stiffness ``[x, y, z, rx, ry, rz]`` in the
            desired-tool frame (N/m, N·m/rad).
        damping: (6,) non-negative diagonal damping (N·s/m, N·m·s/rad).
        wrench: (6,) feed-forward ``[fx, fy, fz, tx, ty, tz]`` at the tool, desired-tool frame
            (N, N·m); ``fx > 0`` pushes out of the jaws.
        max_force_n: Force magnitude limit, ``0 < max_force_n <= FORCE_CAP_N`` (N).
        max_torque_nm: Torque magnitude limit, ``0 < max_torque_nm <= TORQUE_CAP_NM`` (N·m).
        wrist_tform_tool_m: (3,) tool origin in ``arm0.link_wr1`` (m).

    Returns:
        ``RobotCommand`` with ``synchronized_command.arm_command.arm_impedance_command``.

    Raises:
        InvalidInputError: Negative stiffness or damping, a force or torque limit above the cap,
            or a feed-forward wrench larger than the limits.
    """
    K = as_array("stiffness", stiffness, (6,))
    D = as_array("damping", damping, (6,))
    for name, arr in (("stiffness", K), ("damping", D)):
        if np.any(arr < 0):
            raise InvalidInputError(
                f"{name}: every entry must be >= 0, got {arr.tolist()}", argument=name
            )
    W = as_array("wrench", wrench, (6,))
    fmax = check_in_range("max_force_n", max_force_n, 1e-9, FORCE_CAP_N)
    tmax = check_in_range("max_torque_nm", max_torque_nm, 1e-9, TORQUE_CAP_NM)
    if np.linalg.norm(W[:3]) > fmax or np.linalg.norm(W[3:]) > tmax:
        raise InvalidInputError(
            f"wrench: {W.tolist()} exceeds max_force_n={fmax} / max_torque_nm={tmax}",
            argument="wrench",
        )
    s = sdk()
    g = s.geometry_pb2
    request = s.arm_command_pb2.ArmImpedanceCommand.Request(
        root_frame_name=_frame(frame_name),
        root_tform_task=se3_pose_proto(np.eye(4)),
        wrist_tform_tool=_wrist_tform_tool(wrist_tform_tool_m),
        task_tform_desired_tool=_se3_trajectory(list(poses), list(times_s)),
        feed_forward_wrench_at_tool_in_desired_tool=g.Wrench(
            force=g.Vec3(x=W[0], y=W[1], z=W[2]), torque=g.Vec3(x=W[3], y=W[4], z=W[5])
        ),
        diagonal_stiffness_matrix=g.Vector(values=K.tolist()),
        diagonal_damping_matrix=g.Vector(values=D.tolist()),
    )
    request.max_force_mag.value = fmax
    request.max_torque_mag.value = tmax
    arm = s.arm_command_pb2.ArmCommand.Request(arm_impedance_command=request)
    return _robot_command(arm_command=arm)


def build_gripper_command(
    open_fraction: float,
    *,
    max_velocity_rps: float | None = 0.75,
    max_torque_nm: float = 5.5,
) -> Any:
    """A claw gripper command to an opening between 0 (closed) and 1 (open).

    Args:
        open_fraction: Target opening in [0, 1]; the joint angle is
            ``open_fraction * CLAW_OPEN_ANGLE_RAD`` (rad).
        max_velocity_rps: Open/close speed limit (rad/s); ``None`` leaves the robot's default.
        max_torque_nm: Torque once contact is detected (N·m).

    Returns:
        ``RobotCommand`` with ``synchronized_command.gripper_command.claw_gripper_command``.
    """
    f = check_in_range("open_fraction", open_fraction, 0.0, 1.0)
    s = sdk()
    claw = s.gripper_command_pb2.ClawGripperCommand.Request(disable_force_on_contact=False)
    claw.trajectory.points.add().point = f * CLAW_OPEN_ANGLE_RAD + 0.0  # no -0.0 when closed
    if max_velocity_rps is not None:
        claw.maximum_open_close_velocity.value = check_positive(
            "max_velocity_rps", max_velocity_rps
        )
    claw.maximum_torque.value = check_positive("max_torque_nm", max_torque_nm)
    gripper = s.gripper_command_pb2.GripperCommand.Request(claw_gripper_command=claw)
    return _robot_command(gripper_command=gripper)


def build_stow_command(*, close_gripper: bool = True) -> Any:
    """Stow the arm (named position STOW), closing the claw in the same synchronized command."""
    s = sdk()
    named = s.arm_command_pb2.NamedArmPositionsCommand.Request(
        position=s.arm_command_pb2.NamedArmPositionsCommand.POSITIONS_STOW
    )
    arm = s.arm_command_pb2.ArmCommand.Request(named_arm_position_command=named)
    if not close_gripper:
        return _robot_command(arm_command=arm)
    gripper = build_gripper_command(0.0).synchronized_command.gripper_command
    return _robot_command(arm_command=arm, gripper_command=gripper)


def _arm_move(T: Transform, duration_s: float, cfg: SpotConfig, tool: Sequence[float]) -> Any:
    return build_arm_cartesian_command(
        T,
        frame_name=cfg.world_frame,
        duration_s=duration_s,
        max_linear_velocity_mps=cfg.arm_max_linear_velocity_mps,
        max_angular_velocity_rps=cfg.arm_max_angular_velocity_rps,
        wrist_tform_tool_m=tool,
        max_pos_tracking_error_m=cfg.arm_max_pos_tracking_error_m,
        max_rot_tracking_error_rad=cfg.arm_max_rot_tracking_error_rad,
    )


def _claw(open_fraction: float, cfg: SpotConfig) -> Any:
    return build_gripper_command(
        open_fraction,
        max_velocity_rps=cfg.gripper_max_velocity_rps,
        max_torque_nm=cfg.gripper_max_torque_nm,
    )


def _assisted(cmd: Any, cfg: SpotConfig) -> Any:
    return with_body_assist(cmd) if cfg.body_assist else cmd


def _step_command(step: PlanStep, cfg: SpotConfig, tool: Sequence[float]) -> CommandStep:
    c = step.contact
    if step.kind is StepKind.GRIPPER:
        cmd = _claw(step.open_fraction, cfg)
        return CommandStep(
            step.name, cmd, ("gripper",), cfg.gripper_duration_s, c, check=step.check
        )
    if step.kind is StepKind.MOVE:
        cmd = _arm_move(step.poses[0], step.times_s[0], cfg, tool)
        parts: tuple[FeedbackPart, ...] = ("arm_cartesian",)
        duration = step.duration_s
        if step.gripper is not None:
            claw = _claw(step.gripper, cfg).synchronized_command.gripper_command
            cmd.synchronized_command.gripper_command.CopyFrom(claw)
            parts, duration = ("arm_cartesian", "gripper"), max(duration, cfg.gripper_duration_s)
        return CommandStep(step.name, _assisted(cmd, cfg), parts, duration, c, check=step.check)
    stiffness = list(cfg.stiffness)
    if step.push_stiffness is not None:
        stiffness[0] = step.push_stiffness
    cmd = build_impedance_command(
        step.poses,
        step.times_s,
        frame_name=cfg.world_frame,
        stiffness=stiffness,
        damping=cfg.damping,
        wrench=step.wrench,
        max_force_n=cfg.max_force_n,
        max_torque_nm=cfg.max_torque_nm,
        wrist_tform_tool_m=tool,
    )
    return CommandStep(
        step.name,
        _assisted(cmd, cfg),
        ("arm_impedance",),
        step.duration_s,
        c,
        stall_ok=step.check in ("press", "turn"),
        check=step.check,
    )


def plan_tool(plan: PrimitivePlan, cfg: SpotConfig) -> tuple[float, float, float]:
    """``wrist_tform_tool`` of a plan: the jaw tip, or the ``hand`` frame for grasps (m)."""
    return cfg.wrist_tform_hand_m if plan.tool == "hand" else cfg.wrist_tform_tool_m


def build_plan_commands(plan: PrimitivePlan, config: SpotConfig | None = None) -> list[CommandStep]:
    """The ``RobotCommand`` sequence that performs a :class:`PrimitivePlan`.

    Args:
        plan: From :func:`~spotlight.robot.spot.plan_primitive`.
        config: Limits, gains and frames; ``SpotConfig()`` by default.

    Returns:
        One :class:`CommandStep` per plan step, in order; arm commands carry a body-assist
        stand when ``config.body_assist``.
    """
    cfg = config if config is not None else SpotConfig()
    return [_step_command(st, cfg, plan_tool(plan, cfg)) for st in plan.steps]


def build_back_off_commands(plan: PrimitivePlan, config: SpotConfig) -> list[CommandStep]:
    """The best-effort recovery after a failure in contact: re-open the claw, then retreat.

    Args:
        plan: The plan that failed; its ``reopen_gripper`` and ``retreat`` pose are used.
        config: Limits and frames.

    Returns:
        ``release`` (only when ``plan.reopen_gripper``) and ``back_off``, in order.
    """
    cfg = config
    steps: list[CommandStep] = []
    if plan.reopen_gripper:
        steps.append(CommandStep("release", _claw(1.0, cfg), ("gripper",), cfg.gripper_duration_s))
    move = _arm_move(plan.retreat, cfg.arm_move_duration_s, cfg, plan_tool(plan, cfg))
    steps.append(
        CommandStep("back_off", _assisted(move, cfg), ("arm_cartesian",), cfg.arm_move_duration_s)
    )
    return steps


def build_primitive_commands(
    primitive: MotionPrimitive, at: ElementPose, config: SpotConfig | None = None
) -> list[CommandStep]:
    """Plan ``primitive`` (push, turn, toggle, pull or swing) and build its ``RobotCommand`` sequence.

    Raises:
        UnsupportedPrimitiveError: For a translation along the surface.
    """
    cfg = config if config is not None else SpotConfig()
    return build_plan_commands(plan_primitive(primitive, at, cfg), cfg)


def build_stop_command(*, arm: bool = True, mobility: bool = True) -> Any:
    """Stop the arm (``ArmStopCommand``) and/or the base (``StopCommand``) where they are."""
    if not (arm or mobility):
        raise InvalidInputError("arm/mobility: stop at least one of them", argument="arm")
    s = sdk()
    parts: dict[str, Any] = {}
    if arm:
        parts["arm_command"] = s.arm_command_pb2.ArmCommand.Request(
            arm_stop_command=s.arm_command_pb2.ArmStopCommand.Request()
        )
    if mobility:
        parts["mobility_command"] = s.mobility_command_pb2.MobilityCommand.Request(
            stop_request=s.basic_command_pb2.StopCommand.Request()
        )
    return _robot_command(**parts)
