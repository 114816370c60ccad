"""Fakes for the Spot adapter tests: a clock, scripted SDK clients and proto factories.

Nothing here imports bosdyn at import time, so the core suite collects without the extra.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pytest

from spotlight.geometry import Transform


class FakeClock:
    """A monotonic clock that only moves when ``sleep`` is called (tests take milliseconds)."""

    def __init__(self, start: float = 100.0) -> None:
        self.now = start
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        assert seconds >= 0
        self.sleeps.append(seconds)
        self.now += max(seconds, 1e-3)


class FakeCommandClient:
    """Replays scripted feedback: the n-th command sent gets ``scripts[n]``.

    A script is a list of feedback responses (or exceptions to raise); its last entry repeats
    forever, so ``[in_progress]`` never finishes. ``send_error`` is raised by ``robot_command``.
    """

    def __init__(
        self,
        scripts: Sequence[Sequence[Any]],
        *,
        send_error: BaseException | None = None,
        send_errors: dict[int, BaseException] | None = None,
    ):
        self.scripts = [list(s) for s in scripts]
        self.sent: list[tuple[Any, float | None]] = []
        self.polls: dict[int, int] = {}
        self.send_error = send_error
        self.send_errors = dict(send_errors or {})  # 1-based send number -> error
        self.attempts = 0

    def robot_command(self, command: Any, end_time_secs: float | None = None, **_: Any) -> int:
        self.attempts += 1
        if self.send_error is not None:
            raise self.send_error
        if self.attempts in self.send_errors:
            raise self.send_errors[self.attempts]
        self.sent.append((command, end_time_secs))
        return len(self.sent)

    def robot_command_feedback(self, robot_command_id: int, **_: Any) -> Any:
        idx = robot_command_id - 1
        script = self.scripts[idx] if idx < len(self.scripts) else self.scripts[-1]
        n = self.polls.get(robot_command_id, 0)
        self.polls[robot_command_id] = n + 1
        item = script[min(n, len(script) - 1)]
        if isinstance(item, BaseException):
            raise item
        return item


class FakeStateClient:
    def __init__(self, state: Any) -> None:
        self.state = state
        self.calls = 0

    def get_robot_state(self, **_: Any) -> Any:
        self.calls += 1
        return self.state


def kinds(sent: Sequence[tuple[Any, Any]]) -> list[str]:
    """What each sent RobotCommand does: ``"move"``, ``"move+claw"``, ``"impedance"``,
    ``"claw"``, ``"stow"``, ``"stop"``, ``"walk"``."""
    out = []
    for cmd, _ in sent:
        sc = cmd.synchronized_command
        arm = sc.arm_command.WhichOneof("command") if sc.HasField("arm_command") else None
        claw = sc.HasField("gripper_command")
        if arm == "arm_stop_command" or sc.mobility_command.WhichOneof("command") == "stop_request":
            out.append("stop")
        elif arm == "named_arm_position_command":
            out.append("stow")
        elif arm == "arm_cartesian_command":
            out.append("move+claw" if claw else "move")
        elif arm == "arm_impedance_command":
            out.append("impedance")
        elif claw:
            out.append("claw")
        else:
            out.append("walk")
    return out


class FakeImageClient:
    def __init__(self, responses: Sequence[Any]) -> None:
        self.responses = list(responses)
        self.requests: list[Any] = []

    def get_image(self, image_requests: Sequence[Any], **_: Any) -> list[Any]:
        self.requests.append(list(image_requests))
        names = [r.image_source_name for r in image_requests]
        return [r for r in self.responses if r.source.name in names]


def se3(T: Transform | np.ndarray) -> Any:
    from spotlight.robot.spot._sdk import se3_pose_proto

    return se3_pose_proto(T)


def make_snapshot(
    edges: dict[str, tuple[str, Transform | np.ndarray]], root: str = "vision"
) -> Any:
    """A FrameTreeSnapshot: ``{child: (parent, T_parent_child)}`` plus the root frame."""
    from bosdyn.api import geometry_pb2

    snap = geometry_pb2.FrameTreeSnapshot()
    snap.child_to_parent_edge_map[root].CopyFrom(geometry_pb2.FrameTreeSnapshot.ParentEdge())
    for child, (parent, T) in edges.items():
        edge = geometry_pb2.FrameTreeSnapshot.ParentEdge(parent_frame_name=parent)
        edge.parent_tform_child.CopyFrom(se3(T))
        snap.child_to_parent_edge_map[child].CopyFrom(edge)
    return snap


T_BODY_WR1 = np.array(
    [[1.0, 0.0, 0.0, 0.55], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.35], [0.0, 0.0, 0.0, 1.0]]
)
T_WR1_HAND = np.array(
    [[1.0, 0.0, 0.0, 0.19557], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)


def robot_state(
    T_world_body: Transform, world: str = "vision", *, holding: bool | None = None
) -> Any:
    """A RobotState shaped as a Spot sends it: ``body`` the root, the world frame, the wrist and
    ``hand`` below it; ``holding`` sets ``manipulator_state.is_gripper_holding_item``."""
    from bosdyn.api import robot_state_pb2

    state = robot_state_pb2.RobotState()
    state.kinematic_state.transforms_snapshot.CopyFrom(
        make_snapshot(
            {
                world: ("body", T_world_body.inverse()),
                "arm0.link_wr1": ("body", T_BODY_WR1),
                "hand": ("arm0.link_wr1", T_WR1_HAND),
            },
            root="body",
        )
    )
    if holding is not None:
        state.manipulator_state.is_gripper_holding_item = holding
    return state


def feedback(part: str, name: str = "", *, generic: str = "", **extra: Any) -> Any:
    """A RobotCommandFeedbackResponse with one or more parts set.

    ``part``: mobility | arm_cartesian | arm_impedance | arm_named | gripper | stow, or several
    joined by ``+`` (``"arm_cartesian+gripper"``: a move with the claw in one command; ``name``
    goes to the arm part, ``gripper=`` to the claw).
    ``name``: the part's specific status enum name; ``generic``: a RobotCommandFeedbackStatus
    name for the part's ``status`` field (default STATUS_PROCESSING).
    ``force``: impedance measured force along tool x (N); ``tracking``: tool x in the
    desired-tool frame (m).
    """
    from bosdyn.api import (
        arm_command_pb2,
        basic_command_pb2,
        gripper_command_pb2,
        robot_command_pb2,
    )

    gen = basic_command_pb2.RobotCommandFeedbackStatus.Status.Value(generic or "STATUS_PROCESSING")
    resp = robot_command_pb2.RobotCommandFeedbackResponse()
    sf = resp.feedback.synchronized_feedback
    parts = part.split("+")
    if "mobility" in parts:
        cls = basic_command_pb2.SE2TrajectoryCommand.Feedback
        mf = sf.mobility_command_feedback
        mf.status = gen
        fb = mf.se2_trajectory_feedback
        fb.status = cls.Status.Value(name or "STATUS_GOING_TO_GOAL")
        fb.body_movement_status = cls.BodyMovementStatus.Value(
            extra.get("body", "BODY_STATUS_MOVING")
        )
        fb.final_goal_status = cls.FinalGoalStatus.Value(
            extra.get("final", "FINAL_GOAL_STATUS_IN_PROGRESS")
        )
    if "gripper" in parts or "stow" in parts:
        gf = sf.gripper_command_feedback
        gf.status = gen
        cls_g = gripper_command_pb2.ClawGripperCommand.Feedback
        only = parts == ["gripper"]
        gf.claw_gripper_feedback.status = cls_g.Status.Value(
            extra.get("gripper", name if only and name else "STATUS_AT_GOAL")
        )
    arm = [p for p in parts if p not in ("mobility", "gripper")]
    if not arm:
        return resp
    af = sf.arm_command_feedback
    af.status = gen
    kind = arm[0]
    if kind == "arm_cartesian":
        af.arm_cartesian_feedback.status = (
            arm_command_pb2.ArmCartesianCommand.Feedback.Status.Value(name or "STATUS_IN_PROGRESS")
        )
    elif kind == "arm_impedance":
        imp = af.arm_impedance_feedback
        imp.status = arm_command_pb2.ArmImpedanceCommand.Feedback.Status.Value(
            name or "STATUS_IN_PROGRESS"
        )
        imp.total_measured_wrench_at_tool_in_desired_tool.force.x = extra.get("force", 0.0)
        if "tracking" in extra:
            T = np.eye(4)
            T[0, 3] = extra["tracking"]
            imp.transforms_snapshot.CopyFrom(
                make_snapshot({"desired_tool": ("vision", np.eye(4)), "tool": ("desired_tool", T)})
            )
    elif kind in ("arm_named", "stow"):
        af.named_arm_position_feedback.status = (
            arm_command_pb2.NamedArmPositionsCommand.Feedback.Status.Value(
                name or "STATUS_IN_PROGRESS"
            )
        )
    else:  # pragma: no cover - test helper misuse
        raise ValueError(part)
    return resp


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def spot_fakes() -> dict[str, Callable[..., Any]]:
    """The fake classes and proto factories, as a dict (tests import nothing from here)."""
    return {
        "FakeCommandClient": FakeCommandClient,
        "FakeStateClient": FakeStateClient,
        "FakeImageClient": FakeImageClient,
        "make_snapshot": make_snapshot,
        "robot_state": robot_state,
        "feedback": feedback,
    }
