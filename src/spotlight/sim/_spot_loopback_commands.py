"""``RobotCommand`` protos → the loopback robot's :class:`Part` s (what each part will do).

Read as a robot reads them: poses in the command's root frame composed with ``root_tform_task``
and ``wrist_tform_tool`` (default: the ``hand`` frame, 0.19557 m along the wrist), an SE(2) goal
in its ``se2_frame_name``, a claw angle with its velocity limit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from spotlight._typing import Mat4
from spotlight.robot import OutcomeStatus, SE2Pose
from spotlight.sim._physics import base_blocked
from spotlight.sim._robot import _plan_drive
from spotlight.sim._robot_config import draw_gripper_error
from spotlight.sim._spot_loopback_arm import nearest_grippable, plan_impedance
from spotlight.sim._spot_loopback_geometry import (
    BODY_HEIGHT_M,
    T_WR1_HAND,
    matrix_from_se3,
)
from spotlight.sim._spot_loopback_robot import LoopbackRobot, Part

__all__ = ["CommandRefusedError", "frame_in_vision", "parts_from_command"]

_CLAW_OPEN_RAD = -1.5708
_DEFAULT_CLAW_VELOCITY_RPS = 2.5
_NAMED_DURATION_S = 1.5


class CommandRefusedError(Exception):
    """The robot refuses a command; ``status`` is a ``RobotCommandResponse.Status`` name."""

    def __init__(self, status: str, message: str) -> None:
        super().__init__(message)
        self.status = status


def frame_in_vision(robot: LoopbackRobot, name: str) -> Mat4:
    """(4, 4) ``T_vision_<name>`` for a frame the robot knows.

    Raises:
        CommandRefusedError: ``STATUS_UNKNOWN_FRAME`` for any other name.
    """
    if name == "vision":
        return np.eye(4)
    if name == "odom":
        return robot.T_vision_odom()
    if name in ("body", "flat_body"):
        return robot.T_vision_body()
    if name == "gpe":
        T = robot.T_vision_body().copy()
        T[2, 3] -= BODY_HEIGHT_M
        return T
    if name == "hand":
        return robot.T_vision_hand()
    raise CommandRefusedError("STATUS_UNKNOWN_FRAME", f"unknown frame {name!r}")


def _wrist_tform_tool(request: Any) -> Mat4:
    if request.HasField("wrist_tform_tool"):
        return matrix_from_se3(request.wrist_tform_tool)
    return T_WR1_HAND


def _duration_s(d: Any) -> float:
    return float(d.seconds) + float(d.nanos) * 1e-9


def _cartesian(robot: LoopbackRobot, req: Any) -> Part:
    T_vision_task = frame_in_vision(robot, req.root_frame_name) @ matrix_from_se3(
        req.root_tform_task
    )
    points = req.pose_trajectory_in_task.points
    if not points:
        raise CommandRefusedError("STATUS_INVALID_REQUEST", "empty pose trajectory")
    tool = T_vision_task @ matrix_from_se3(points[-1].pose)
    goal = tool @ np.linalg.inv(_wrist_tform_tool(req))
    start = robot.T_vision_wr1()
    dist = float(np.linalg.norm(goal[:3, 3] - start[:3, 3]))
    duration = max(_duration_s(points[-1].time_since_reference), 0.2)
    if req.HasField("max_linear_velocity") and req.max_linear_velocity.value > 0:
        duration = max(duration, dist / req.max_linear_velocity.value)

    def effect() -> str:
        ok = robot.move_wr1(goal)
        return "STATUS_TRAJECTORY_COMPLETE" if ok else "STATUS_TRAJECTORY_STALLED"

    return Part("arm_cartesian", duration, effect, distance=dist)


def _impedance(robot: LoopbackRobot, req: Any) -> Part:
    T_vision_task = frame_in_vision(robot, req.root_frame_name) @ matrix_from_se3(
        req.root_tform_task
    )
    points = req.task_tform_desired_tool.points
    if not points:
        raise CommandRefusedError("STATUS_INVALID_REQUEST", "empty impedance trajectory")
    W = np.linalg.inv(_wrist_tform_tool(req))
    tools = [T_vision_task @ matrix_from_se3(p.pose) for p in points]
    stiffness = list(req.diagonal_stiffness_matrix.values) or [0.0] * 6
    if len(stiffness) != 6 or any(k < 0 for k in stiffness):
        raise CommandRefusedError("STATUS_INVALID_REQUEST", "stiffness needs 6 values >= 0")
    f = req.feed_forward_wrench_at_tool_in_desired_tool
    ff = [f.force.x, f.force.y, f.force.z, f.torque.x, f.torque.y, f.torque.z]
    max_force = req.max_force_mag.value if req.HasField("max_force_mag") else 60.0
    slip = draw_gripper_error(robot.sim._rng, robot.sim.config)
    plan = plan_impedance(
        robot.world,
        robot.sim._to_true(),
        robot.T_vision_wr1(),
        [T @ W for T in tools],
        tools,
        slip=slip,
        grasped=robot.grasped,
        stiffness=stiffness,
        feed_forward=ff,
        max_force=max_force,
    )

    def effect() -> str:
        contact = plan.apply(robot.world, robot.sim.config)
        robot.move_wr1(plan.end_wr1)
        if contact is None:
            return "STATUS_TRAJECTORY_COMPLETE"
        robot.contacts.append(contact)
        if contact.kind == "drag" and contact.status is OutcomeStatus.CONTACT_LOST:
            robot.grasped = ""  # the handle slipped out of the claw
        stalled = plan.blocked or contact.status is OutcomeStatus.STALLED
        return "STATUS_TRAJECTORY_STALLED" if stalled else "STATUS_TRAJECTORY_COMPLETE"

    duration = max(_duration_s(points[-1].time_since_reference), 0.2)
    Wt = _wrist_tform_tool(req)
    tool_path = (robot.T_vision_wr1() @ Wt, tools[-1], plan.end_wr1 @ Wt)
    return Part("arm_impedance", duration, effect, plan=plan, tools=tool_path)


def _named(robot: LoopbackRobot, req: Any) -> Part:
    from bosdyn.api import arm_command_pb2

    names = arm_command_pb2.NamedArmPositionsCommand.Positions
    if names.Name(req.position) not in ("POSITIONS_STOW", "POSITIONS_READY", "POSITIONS_CARRY"):
        raise CommandRefusedError("STATUS_INVALID_REQUEST", "unknown named arm position")

    def effect() -> str:
        robot.sim.stow()
        return "STATUS_COMPLETE"

    return Part("arm_named", _NAMED_DURATION_S, effect)


def _arm(robot: LoopbackRobot, arm: Any) -> Part:
    which = arm.WhichOneof("command")
    if which == "arm_cartesian_command":
        return _cartesian(robot, arm.arm_cartesian_command)
    if which == "arm_impedance_command":
        return _impedance(robot, arm.arm_impedance_command)
    if which == "named_arm_position_command":
        return _named(robot, arm.named_arm_position_command)
    if which == "arm_stop_command":
        return Part("arm_stop", 0.0, running="STATUS_PROCESSING")
    raise CommandRefusedError("STATUS_UNSUPPORTED", f"the loopback Spot does not run {which}")


def _gripper(robot: LoopbackRobot, grip: Any) -> Part:
    claw = grip.claw_gripper_command
    if grip.WhichOneof("command") != "claw_gripper_command" or not claw.trajectory.points:
        raise CommandRefusedError("STATUS_INVALID_REQUEST", "expected a claw gripper trajectory")
    angle = float(claw.trajectory.points[-1].point)
    fraction = min(max(angle / _CLAW_OPEN_RAD, 0.0), 1.0)
    v = (
        claw.maximum_open_close_velocity.value
        if claw.HasField("maximum_open_close_velocity")
        else 0
    )
    speed = v if v > 0 else _DEFAULT_CLAW_VELOCITY_RPS
    duration = 0.1 + abs(fraction - robot.gripper_open) * abs(_CLAW_OPEN_RAD) / speed

    def effect() -> str:
        closing = fraction < robot.gripper_open
        robot.gripper_open = fraction
        if fraction > 0.2:
            robot.grasped = ""
        elif closing:
            robot.grasped = nearest_grippable(robot.world, robot.true_between_jaws())
        return "STATUS_APPLYING_FORCE" if robot.grasped else "STATUS_AT_GOAL"

    return Part("gripper", duration, effect)


def _se2_limits(mobility: Any) -> tuple[float, float]:
    from bosdyn.api.spot import robot_command_pb2 as spot_command_pb2

    params = spot_command_pb2.MobilityParams()
    if mobility.HasField("params") and mobility.params.Unpack(params):
        lim = params.vel_limit.max_vel
        v = math.hypot(lim.linear.x, lim.linear.y) / math.sqrt(2.0)
        return (v or 1.0, lim.angular or 1.0)
    return (1.0, 1.0)


def _mobility(robot: LoopbackRobot, mobility: Any, end_time: float | None) -> Part:
    which = mobility.WhichOneof("command")
    if which == "stop_request":
        return Part("mobility_stop", 0.0, running="STATUS_PROCESSING")
    if which == "stand_request":  # body assist beside an arm command: the body just stands
        return Part("mobility_stand", 0.0, running="STATUS_PROCESSING")
    if which != "se2_trajectory_request":
        raise CommandRefusedError("STATUS_UNSUPPORTED", f"the loopback Spot does not run {which}")
    req = mobility.se2_trajectory_request
    if not req.trajectory.points:
        raise CommandRefusedError("STATUS_INVALID_REQUEST", "empty SE2 trajectory")
    goal = req.trajectory.points[-1].pose
    T = frame_in_vision(robot, req.se2_frame_name)
    p = T @ np.array([goal.position.x, goal.position.y, 0.0, 1.0])
    yaw = goal.angle + math.atan2(T[1, 0], T[0, 0])
    pose = SE2Pose(float(p[0]), float(p[1]), math.remainder(yaw, 2 * math.pi))
    sim = robot.sim
    target, _, _ = _plan_drive(sim._true, sim._believed, pose)
    blocked = bool(base_blocked(robot.world, target.x, target.y))
    v, w = _se2_limits(mobility)
    dist = math.hypot(pose.x - sim.base_pose.x, pose.y - sim.base_pose.y)
    dyaw = abs(math.remainder(pose.yaw - sim.base_pose.yaw, 2 * math.pi))
    duration = math.inf if blocked else 0.5 + dist / v + dyaw / w

    def effect() -> str:
        sim.move_base(pose, timeout_s=1e6)
        return "STATUS_AT_GOAL"

    return Part(
        "mobility",
        duration,
        None if blocked else effect,
        running="STATUS_GOING_TO_GOAL",
        end_time=end_time,
        blocked=blocked,
    )


def parts_from_command(
    robot: LoopbackRobot, command: Any, end_time: float | None
) -> dict[str, Part]:
    """The parts of a ``RobotCommand`` (only synchronized commands are supported).

    Args:
        robot: The loopback robot (its current state resolves frames).
        command: ``bosdyn.api.RobotCommand``.
        end_time: Robot-clock end time of the command, s (None: unset).

    Raises:
        CommandRefusedError: For a command the loopback does not run or a malformed one.
    """
    if command.WhichOneof("command") != "synchronized_command":
        raise CommandRefusedError("STATUS_UNSUPPORTED", "only synchronized commands are supported")
    sc = command.synchronized_command
    parts: dict[str, Part] = {}
    if sc.HasField("arm_command"):
        parts["arm"] = _arm(robot, sc.arm_command)
    if sc.HasField("gripper_command"):
        parts["gripper"] = _gripper(robot, sc.gripper_command)
    if sc.HasField("mobility_command"):
        parts["mobility"] = _mobility(robot, sc.mobility_command, end_time)
    if not parts:
        raise CommandRefusedError("STATUS_INVALID_REQUEST", "an empty synchronized command")
    return parts
