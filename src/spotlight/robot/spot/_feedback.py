"""``RobotCommandFeedback`` → the state of one command.

Statuses are compared by enum *name*: the numbers differ between feedback messages (CANCELLED is
3 for Cartesian and 4 for impedance commands).
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from typing import Any

from spotlight.robot.spot._sdk import sdk

__all__ = ["StepState", "read_feedback"]


class StepState(str, enum.Enum):
    """What one command is doing according to its feedback."""

    IN_PROGRESS = "in_progress"
    DONE = "done"
    STALLED = "stalled"
    CANCELLED = "cancelled"
    TIMEOUT = "timeout"
    FAILED = "failed"


_GENERIC = {
    "STATUS_COMMAND_OVERRIDDEN": (StepState.CANCELLED, "overridden by another command"),
    "STATUS_COMMAND_TIMED_OUT": (StepState.TIMEOUT, "the command's end time passed on the robot"),
    "STATUS_ROBOT_FROZEN": (StepState.FAILED, "robot frozen (e-stop, fault or power off)"),
    "STATUS_INCOMPATIBLE_HARDWARE": (StepState.FAILED, "incompatible hardware (no arm?)"),
}

_SPECIFIC = {
    "arm_cartesian": {
        "STATUS_TRAJECTORY_COMPLETE": StepState.DONE,
        "STATUS_TRAJECTORY_STALLED": StepState.STALLED,
        "STATUS_TRAJECTORY_CANCELLED": StepState.CANCELLED,
    },
    "arm_impedance": {
        "STATUS_TRAJECTORY_COMPLETE": StepState.DONE,
        "STATUS_TRAJECTORY_STALLED": StepState.STALLED,
        "STATUS_TRAJECTORY_CANCELLED": StepState.CANCELLED,
    },
    "arm_named": {
        "STATUS_COMPLETE": StepState.DONE,
        "STATUS_STALLED_HOLDING_ITEM": StepState.STALLED,
    },
    "gripper": {"STATUS_AT_GOAL": StepState.DONE, "STATUS_APPLYING_FORCE": StepState.DONE},
}


def _generic(status: int) -> tuple[StepState, str] | None:
    name = sdk().basic_command_pb2.RobotCommandFeedbackStatus.Status.Name(status)
    return _GENERIC.get(name)


def _part(sf: Any, part: str, require_settled: bool) -> tuple[StepState, str]:
    s = sdk()
    if part == "mobility":
        mf = sf.mobility_command_feedback
        hit = _generic(mf.status)
        if hit:
            return hit
        fb = mf.se2_trajectory_feedback
        cls = s.basic_command_pb2.SE2TrajectoryCommand.Feedback
        if fb.final_goal_status == cls.FINAL_GOAL_STATUS_BLOCKED:
            return StepState.STALLED, "the path to the goal is blocked"
        at_goal = fb.status == cls.STATUS_AT_GOAL
        settled = fb.body_movement_status == cls.BODY_STATUS_SETTLED
        if at_goal and (settled or not require_settled):
            return StepState.DONE, ""
        return StepState.IN_PROGRESS, ""
    if part == "gripper":
        gf = sf.gripper_command_feedback
        hit = _generic(gf.status)
        if hit:
            return hit
        status = gf.claw_gripper_feedback.status
        name = s.gripper_command_pb2.ClawGripperCommand.Feedback.Status.Name(status)
        return _SPECIFIC["gripper"].get(name, StepState.IN_PROGRESS), name
    af = sf.arm_command_feedback
    hit = _generic(af.status)
    if hit:
        return hit
    arm = s.arm_command_pb2
    fb, cls = {
        "arm_cartesian": (af.arm_cartesian_feedback, arm.ArmCartesianCommand.Feedback),
        "arm_impedance": (af.arm_impedance_feedback, arm.ArmImpedanceCommand.Feedback),
        "arm_named": (af.named_arm_position_feedback, arm.NamedArmPositionsCommand.Feedback),
    }[part]
    name = cls.Status.Name(fb.status)
    state = _SPECIFIC[part].get(name, StepState.IN_PROGRESS)
    return state, f"{part} feedback {name}"


def read_feedback(
    feedback: Any, parts: Sequence[str], *, require_settled: bool = True
) -> tuple[StepState, str]:
    """Read a command's feedback.

    Args:
        feedback: A ``RobotCommandFeedbackResponse`` (what ``robot_command_feedback`` returns)
            or its ``RobotCommandFeedback``.
        parts: Which parts the command has: ``"mobility"``, ``"arm_cartesian"``,
            ``"arm_impedance"``, ``"arm_named"``, ``"gripper"``.
        require_settled: For mobility, also wait for ``BODY_STATUS_SETTLED``.

    Returns:
        ``(state, reason)``: the first part that ended badly, else ``DONE`` when every part is
        done, else ``IN_PROGRESS``.
    """
    fb = feedback.feedback if hasattr(feedback, "lease_use_result") else feedback
    sf = fb.synchronized_feedback
    states = [(_part(sf, p, require_settled), p) for p in parts]
    for (state, reason), part in states:
        if state not in (StepState.IN_PROGRESS, StepState.DONE):
            return state, f"{part}: {reason}"
    if all(state is StepState.DONE for (state, _), _p in states):
        return StepState.DONE, ""
    return StepState.IN_PROGRESS, ""
