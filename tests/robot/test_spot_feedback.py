"""Every feedback status the SDK defines maps to a documented state (the tables iterate the enums)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

pytest.importorskip("bosdyn.client")

from bosdyn.api import arm_command_pb2, basic_command_pb2, gripper_command_pb2

from spotlight.robot import OutcomeStatus
from spotlight.robot.spot import (
    FEEDBACK_TABLES,
    GENERIC_STATUS,
    StepState,
    read_contact,
    read_feedback,
)
from spotlight.robot.spot._robot import _STATUS

from .conftest import feedback

SE2 = basic_command_pb2.SE2TrajectoryCommand.Feedback
ENUMS = {
    "arm_cartesian": arm_command_pb2.ArmCartesianCommand.Feedback.Status,
    "arm_impedance": arm_command_pb2.ArmImpedanceCommand.Feedback.Status,
    "arm_named": arm_command_pb2.NamedArmPositionsCommand.Feedback.Status,
    "gripper": gripper_command_pb2.ClawGripperCommand.Feedback.Status,
    "mobility": SE2.Status,
    "mobility_final_goal": SE2.FinalGoalStatus,
    "mobility_body": SE2.BodyMovementStatus,
}
DOC = Path(__file__).resolve().parents[2] / "docs" / "spot.md"


@pytest.mark.parametrize("part", sorted(ENUMS))
def test_every_part_status_is_in_its_table(part: str) -> None:
    assert set(FEEDBACK_TABLES[part]) == set(ENUMS[part].keys())


def test_every_generic_status_is_in_the_table() -> None:
    assert set(GENERIC_STATUS) == set(basic_command_pb2.RobotCommandFeedbackStatus.Status.keys())


def test_every_state_maps_to_an_outcome_and_every_status_is_documented() -> None:
    states = {s for t in FEEDBACK_TABLES.values() for s in t.values()}
    states |= {s for s, _ in GENERIC_STATUS.values()}
    assert states - {StepState.IN_PROGRESS} <= set(_STATUS)
    assert all(isinstance(o, OutcomeStatus) for o in _STATUS.values())
    text = DOC.read_text(encoding="utf-8")
    names = {n for t in FEEDBACK_TABLES.values() for n in t} | set(GENERIC_STATUS)
    missing = sorted(n for n in names if n not in text)
    assert not missing, f"docs/spot.md does not document {missing}"


@pytest.mark.parametrize(
    "part", ["arm_cartesian", "arm_impedance", "arm_named", "gripper"], ids=str
)
def test_reading_each_status_gives_its_table_state(part: str) -> None:
    for name, state in FEEDBACK_TABLES[part].items():
        got, _ = read_feedback(feedback(part, name), [part])
        assert got is state, (part, name)


def test_generic_statuses_override_the_part_status() -> None:
    for name, (state, _) in GENERIC_STATUS.items():
        got, _ = read_feedback(
            feedback("arm_cartesian", "STATUS_IN_PROGRESS", generic=name), ["arm_cartesian"]
        )
        assert got is state, name


def test_mobility_aliases_and_blocked_goals() -> None:
    at_goal = feedback(
        "mobility",
        "STATUS_STOPPED",
        body="BODY_STATUS_SETTLED",
        final="FINAL_GOAL_STATUS_ACHIEVABLE",
    )
    assert read_feedback(at_goal, ["mobility"])[0] is StepState.DONE
    blocked = feedback("mobility", "STATUS_STOPPED", final="FINAL_GOAL_STATUS_BLOCKED")
    assert read_feedback(blocked, ["mobility"])[0] is StepState.STALLED


def test_contact_from_impedance_and_gripper_feedback() -> None:
    c = read_contact(feedback("arm_impedance", force=7.5, tracking=-0.03))
    assert (c.force_n, c.tracking_m) == pytest.approx((7.5, -0.03))
    assert c.resisted(3.0, 0.015)
    free = read_contact(feedback("arm_impedance", force=0.5, tracking=0.04))
    assert not free.resisted(3.0, 0.015)
    assert math.isnan(read_contact(feedback("arm_impedance", force=0.5)).tracking_m)
    assert read_contact(feedback("gripper", "STATUS_APPLYING_FORCE")).holding is True
    assert read_contact(feedback("gripper", "STATUS_AT_GOAL")).holding is False
    assert read_contact(feedback("arm_cartesian")).holding is None
