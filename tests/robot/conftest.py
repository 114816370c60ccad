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
        self, scripts: Sequence[Sequence[Any]], *, send_error: BaseException | None = None
    ):
        self.scripts = [list(s) for s in scripts]
        self.sent: list[tuple[Any, float | None]] = []
        self.polls: dict[int, int] = {}
        self.send_error = send_error

    def robot_command(self, command: Any, end_time_secs: float | None = None, **_: Any) -> int:
        if self.send_error is not None:
            raise self.send_error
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


def robot_state(T_world_body: Transform, world: str = "vision") -> Any:
    from bosdyn.api import robot_state_pb2

    state = robot_state_pb2.RobotState()
    state.kinematic_state.transforms_snapshot.CopyFrom(
        make_snapshot({"body": (world, T_world_body)}, root=world)
    )
    return state


def feedback(part: str, name: str = "", *, generic: str = "", **extra: Any) -> Any:
    """A RobotCommandFeedbackResponse with one part set.

    ``part``: mobility | arm_cartesian | arm_impedance | arm_named | gripper | stow.
    ``name``: the part's specific status enum name; ``generic``: a RobotCommandFeedbackStatus
    name for the part's ``status`` field (default STATUS_PROCESSING).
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
    if part == "mobility":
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
        return resp
    if part in ("gripper", "stow"):
        gf = sf.gripper_command_feedback
        gf.status = gen
        cls_g = gripper_command_pb2.ClawGripperCommand.Feedback
        gf.claw_gripper_feedback.status = cls_g.Status.Value(
            extra.get("gripper", name if part == "gripper" and name else "STATUS_AT_GOAL")
        )
        if part == "gripper":
            return resp
    af = sf.arm_command_feedback
    af.status = gen
    if part == "arm_cartesian":
        af.arm_cartesian_feedback.status = (
            arm_command_pb2.ArmCartesianCommand.Feedback.Status.Value(name or "STATUS_IN_PROGRESS")
        )
    elif part == "arm_impedance":
        af.arm_impedance_feedback.status = (
            arm_command_pb2.ArmImpedanceCommand.Feedback.Status.Value(name or "STATUS_IN_PROGRESS")
        )
    elif part in ("arm_named", "stow"):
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
