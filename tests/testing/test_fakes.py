"""FakeRobot and ScriptedVLM: what they replay, what they record, what they refuse."""

from __future__ import annotations

import numpy as np
import pytest

from spotlight.errors import InvalidInputError, VLMError
from spotlight.geometry import Transform
from spotlight.robot import InteractionOutcome, OutcomeStatus, Robot, SE2Pose, SupportsTrajectory
from spotlight.testing import FakeRobot, RobotCall, ScriptedVLM, rgbd_frame
from spotlight.types import ElementPose, MotionPrimitive, MotionType


def test_fake_robot_is_a_robot_with_trajectories() -> None:
    robot = FakeRobot()
    assert isinstance(robot, Robot) and isinstance(robot, SupportsTrajectory)


def test_records_every_call_in_order() -> None:
    frame = rgbd_frame(depth="ideal")[0]
    robot = FakeRobot(frames=frame)
    at = ElementPose(np.zeros(3), np.array([1.0, 0.0, 0.0]))
    push = MotionPrimitive(MotionType.TRANSLATION, np.array([-1.0, 0.0, 0.0]), np.zeros(3))
    assert robot.capture("hand") is frame
    assert robot.move_base(SE2Pose(1.0, 2.0, 0.5)).ok
    assert robot.execute(push, at=at, timeout_s=3.0).ok
    robot.follow_trajectory([Transform.identity()] * 2)
    assert [c.verb for c in robot.calls] == ["capture", "move_base", "execute", "follow_trajectory"]
    (call,) = robot.calls_to("execute")
    assert call.args["primitive"] is push and call.args["timeout_s"] == 3.0


def test_replays_frames_and_outcomes_the_last_repeating() -> None:
    frames = [rgbd_frame(depth="ideal", seed=s)[0] for s in (0, 1)]
    stalled = InteractionOutcome(OutcomeStatus.STALLED, "blocked")
    robot = FakeRobot(frames=frames, outcomes=[stalled, InteractionOutcome(OutcomeStatus.SUCCESS)])
    assert [robot.capture("hand") for _ in range(3)] == [frames[0], frames[1], frames[1]]
    assert [robot.stow().status for _ in range(3)] == [
        OutcomeStatus.STALLED,
        OutcomeStatus.SUCCESS,
        OutcomeStatus.SUCCESS,
    ]


def test_outcomes_from_a_function_of_the_call() -> None:
    def only_base_fails(call: RobotCall) -> InteractionOutcome:
        if call.verb == "move_base":
            return InteractionOutcome(OutcomeStatus.UNREACHABLE, "wall")
        return InteractionOutcome(OutcomeStatus.SUCCESS)

    robot = FakeRobot(outcomes=only_base_fails)
    assert robot.move_base(SE2Pose(0, 0, 0)).status is OutcomeStatus.UNREACHABLE
    assert robot.stow().ok


def test_bad_scripts_are_refused() -> None:
    with pytest.raises(InvalidInputError) as err:
        FakeRobot(outcomes=[])
    assert err.value.argument == "outcomes"
    with pytest.raises(InvalidInputError) as err:
        FakeRobot(frames=["not a frame"])  # type: ignore[list-item]
    assert err.value.argument == "frames"
    with pytest.raises(InvalidInputError) as err:
        FakeRobot().capture("hand")
    assert err.value.argument == "frames"
    with pytest.raises(InvalidInputError) as err:
        ScriptedVLM([])
    assert err.value.argument == "answers"


def test_scripted_vlm_answers_in_order_and_records() -> None:
    image = np.zeros((4, 4, 3), np.uint8)
    vlm = ScriptedVLM(["first", lambda prompt, images: f"{len(images)} images for {prompt}"])
    assert vlm.complete("a", [image]) == "first"
    assert vlm.complete("b", [image, image], schema={"type": "object"}) == "2 images for b"
    assert [(c.prompt, len(c.images), c.schema) for c in vlm.calls] == [
        ("a", 1, None),
        ("b", 2, {"type": "object"}),
    ]
    with pytest.raises(VLMError, match="script has 2 answers"):
        vlm.complete("c", [])
    assert ScriptedVLM(["x"], repeat_last=True).complete("y", []) == "x"
