"""``RobotCommandFeedback`` → the state of one command, and the contact it measured.

Statuses are compared by enum *name*: the numbers differ between feedback messages (CANCELLED is
3 for Cartesian and 4 for impedance commands). Every status each message defines is in one of
the tables below (a test iterates the SDK's enums); ``docs/spot.md`` prints them.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from spotlight.errors import RobotError
from spotlight.robot.spot._frames import snapshot_transform
from spotlight.robot.spot._sdk import sdk

__all__ = [
    "FEEDBACK_TABLES",
    "GENERIC_STATUS",
    "Contact",
    "StepState",
    "read_contact",
    "read_feedback",
]


class StepState(str, enum.Enum):
    """What one command is doing according to its feedback."""

    IN_PROGRESS = "in_progress"
    DONE = "done"
    STALLED = "stalled"
    CANCELLED = "cancelled"
    TIMEOUT = "timeout"
    FAILED = "failed"
    FROZEN = "frozen"  # e-stopped, powered off or faulted: raised as RobotError(ESTOPPED)
    NO_EFFECT = "no_effect"  # the motion met no resistance (a press into air)
    CONTACT_LOST = "contact_lost"  # the grip or the contact went during a turn or a pull


_S = StepState

GENERIC_STATUS: dict[str, tuple[StepState, str]] = {
    "STATUS_UNKNOWN": (_S.IN_PROGRESS, ""),  # not filled yet; the step's budget bounds it
    "STATUS_PROCESSING": (_S.IN_PROGRESS, ""),  # running: the part's own status decides
    "STATUS_COMMAND_OVERRIDDEN": (_S.CANCELLED, "overridden by another command"),
    "STATUS_COMMAND_TIMED_OUT": (_S.TIMEOUT, "the command's end time passed on the robot"),
    "STATUS_ROBOT_FROZEN": (_S.FROZEN, "robot frozen (e-stop, fault or power off)"),
    "STATUS_INCOMPATIBLE_HARDWARE": (_S.FAILED, "incompatible hardware (no arm?)"),
}
"""``RobotCommandFeedbackStatus.Status`` (each part's ``status``) → state and reason."""

_TRAJECTORY = {
    "STATUS_UNKNOWN": _S.IN_PROGRESS,
    "STATUS_TRAJECTORY_COMPLETE": _S.DONE,
    "STATUS_IN_PROGRESS": _S.IN_PROGRESS,
    "STATUS_TRAJECTORY_STALLED": _S.STALLED,
    "STATUS_TRAJECTORY_CANCELLED": _S.CANCELLED,
}

FEEDBACK_TABLES: dict[str, dict[str, StepState]] = {
    "arm_cartesian": dict(_TRAJECTORY),
    "arm_impedance": dict(_TRAJECTORY),
    "arm_named": {
        "STATUS_UNKNOWN": _S.IN_PROGRESS,
        "STATUS_COMPLETE": _S.DONE,
        "STATUS_IN_PROGRESS": _S.IN_PROGRESS,
        "STATUS_STALLED_HOLDING_ITEM": _S.STALLED,
    },
    "gripper": {
        "STATUS_UNKNOWN": _S.IN_PROGRESS,
        "STATUS_IN_PROGRESS": _S.IN_PROGRESS,
        "STATUS_AT_GOAL": _S.DONE,
        "STATUS_APPLYING_FORCE": _S.DONE,  # closed on something: holding it
    },
    # SE(2) trajectory: DONE needs the final goal achievable and (optionally) the body settled.
    "mobility": {
        "STATUS_UNKNOWN": _S.IN_PROGRESS,
        "STATUS_STOPPED": _S.DONE,  # alias STATUS_AT_GOAL
        "STATUS_AT_GOAL": _S.DONE,
        "STATUS_STOPPING": _S.IN_PROGRESS,  # alias STATUS_NEAR_GOAL
        "STATUS_NEAR_GOAL": _S.IN_PROGRESS,
        "STATUS_IN_PROGRESS": _S.IN_PROGRESS,  # alias STATUS_GOING_TO_GOAL
        "STATUS_GOING_TO_GOAL": _S.IN_PROGRESS,
    },
    "mobility_final_goal": {
        "FINAL_GOAL_STATUS_UNKNOWN": _S.IN_PROGRESS,
        "FINAL_GOAL_STATUS_IN_PROGRESS": _S.IN_PROGRESS,
        "FINAL_GOAL_STATUS_ACHIEVABLE": _S.DONE,
        "FINAL_GOAL_STATUS_BLOCKED": _S.STALLED,  # the robot may resume when the path clears
    },
    "mobility_body": {
        "BODY_STATUS_UNKNOWN": _S.IN_PROGRESS,
        "BODY_STATUS_MOVING": _S.IN_PROGRESS,
        "BODY_STATUS_SETTLED": _S.DONE,
    },
}
"""Each part's own status enum, by name → state (``mobility_*``: the SE(2) feedback's fields)."""


def _lookup(enum_type: Any, value: int, table: dict[str, StepState]) -> tuple[StepState, str]:
    names = [n for n, v in enum_type.items() if v == value]
    for name in names:
        if name in table:
            return table[name], name
    return StepState.IN_PROGRESS, f"<{value}>"  # a status newer than this table: keep polling


def _generic(status: int) -> tuple[StepState, str] | None:
    enum_type = sdk().basic_command_pb2.RobotCommandFeedbackStatus.Status
    names = [n for n, v in enum_type.items() if v == status]
    hit = GENERIC_STATUS.get(names[0]) if names else None
    return hit if hit and hit[0] is not StepState.IN_PROGRESS else None


def _mobility(sf: Any, require_settled: bool) -> tuple[StepState, str]:
    cls = sdk().basic_command_pb2.SE2TrajectoryCommand.Feedback
    fb = sf.mobility_command_feedback.se2_trajectory_feedback
    final, _ = _lookup(
        cls.FinalGoalStatus, fb.final_goal_status, FEEDBACK_TABLES["mobility_final_goal"]
    )
    if final is StepState.STALLED:
        return StepState.STALLED, "the path to the goal is blocked"
    at_goal, name = _lookup(cls.Status, fb.status, FEEDBACK_TABLES["mobility"])
    settled, _ = _lookup(
        cls.BodyMovementStatus, fb.body_movement_status, FEEDBACK_TABLES["mobility_body"]
    )
    if at_goal is StepState.DONE and (settled is StepState.DONE or not require_settled):
        return StepState.DONE, ""
    return StepState.IN_PROGRESS, name


def _part(sf: Any, part: str, require_settled: bool) -> tuple[StepState, str]:
    s = sdk()
    if part == "mobility":
        return _generic(sf.mobility_command_feedback.status) or _mobility(sf, require_settled)
    if part == "gripper":
        gf = sf.gripper_command_feedback
        cls = s.gripper_command_pb2.ClawGripperCommand.Feedback
        return _generic(gf.status) or _lookup(
            cls.Status, gf.claw_gripper_feedback.status, FEEDBACK_TABLES["gripper"]
        )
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
    state, name = _lookup(cls.Status, fb.status, FEEDBACK_TABLES[part])
    return state, f"{part} feedback {name}"


def _unwrap(feedback: Any) -> Any:
    fb = feedback.feedback if hasattr(feedback, "lease_use_result") else feedback
    return fb.synchronized_feedback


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
    sf = _unwrap(feedback)
    states = [(_part(sf, p, require_settled), p) for p in parts]
    for (state, reason), part in states:
        if state not in (StepState.IN_PROGRESS, StepState.DONE):
            return state, f"{part}: {reason}"
    if all(state is StepState.DONE for (state, _), _p in states):
        return StepState.DONE, ""
    return StepState.IN_PROGRESS, ""


@dataclass(frozen=True)
class Contact:
    """What one feedback message says about contact.

    Attributes:
        force_n: Measured force along tool x (``total_measured_wrench_at_tool_in_desired_tool``,
            N; positive pushes out of the jaws, into the surface); NaN without impedance feedback.
        tracking_m: Tool x in the desired-tool frame (m; negative = held short of the target
            along the push axis); NaN when the snapshot lacks ``desired_tool`` / ``tool``.
        holding: The claw closed on something (``STATUS_APPLYING_FORCE``); ``None`` without
            gripper feedback.
    """

    force_n: float = math.nan
    tracking_m: float = math.nan
    holding: bool | None = None

    def resisted(self, force_n: float, tracking_m: float) -> bool:
        """Whether the tool met resistance: force at least ``force_n`` or held ``tracking_m`` short."""
        return bool(self.force_n >= force_n or -self.tracking_m >= tracking_m)


def read_contact(feedback: Any) -> Contact:
    """The contact an impedance or gripper feedback reports (see :class:`Contact`)."""
    sf = _unwrap(feedback)
    holding: bool | None = None
    if sf.HasField("gripper_command_feedback"):
        cls = sdk().gripper_command_pb2.ClawGripperCommand.Feedback
        status = sf.gripper_command_feedback.claw_gripper_feedback.status
        holding = bool(status == cls.STATUS_APPLYING_FORCE)
    af = sf.arm_command_feedback
    if not af.HasField("arm_impedance_feedback"):
        return Contact(holding=holding)
    imp = af.arm_impedance_feedback
    force = float(imp.total_measured_wrench_at_tool_in_desired_tool.force.x)
    tracking = math.nan
    edges = imp.transforms_snapshot.child_to_parent_edge_map
    if "desired_tool" in edges and "tool" in edges:
        try:
            tracking = float(
                snapshot_transform(imp.transforms_snapshot, "desired_tool", "tool").translation[0]
            )
        except RobotError:
            tracking = math.nan
    return Contact(force, tracking, holding)
