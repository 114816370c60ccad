"""Copy me: unit tests for your own perception code with spotlight.testing.

Run with ``pytest examples/test_with_spotlight_testing.py``. Replace ``my_pose_estimator`` and
``my_operate`` with your code; the inputs come with their truth, so the tests assert on it.
"""

from __future__ import annotations

import pytest
from hypothesis import given

from spotlight.affordance import SwitchAffordance
from spotlight.pose import estimate_pose
from spotlight.robot import OutcomeStatus
from spotlight.testing import (
    FakeRobot,
    ScriptedVLM,
    assert_pose_close,
    rgbd_frame,
    strategies,
    vlm_answer,
)
from spotlight.types import BBox, ElementPose, RGBDFrame


def my_pose_estimator(frame: RGBDFrame, box: BBox) -> ElementPose:
    return estimate_pose(frame, box).pose  # your estimator here


@pytest.mark.xfail(
    strict=True,
    reason="spotlight's own estimate_pose tilts by several degrees on Spot-like ToF depth "
    "(sparse, noisy, flying pixels); a strict xfail turns into a failure once that is fixed",
)
def test_pose_of_a_plate_seen_at_30_degrees_from_40_cm_with_spot_depth() -> None:
    frame, truth, box = rgbd_frame(distance_m=0.4, angle_deg=30, protrusion_m=0.01, depth="spot")
    assert_pose_close(my_pose_estimator(frame, box), truth, center_m=0.005, angle_deg=2)


def test_pose_is_close_on_noisy_depth_at_several_seeds() -> None:
    for seed in range(3):
        frame, truth, box = rgbd_frame(distance_m=0.6, angle_deg=-20, depth="noisy", seed=seed)
        assert_pose_close(my_pose_estimator(frame, box), truth, center_m=0.01, angle_deg=2)


@given(strategies.bboxes(within=(640, 480), min_size=4))
def test_your_code_takes_any_box_in_the_image(box: BBox) -> None:
    assert box.area > 0  # call your box-consuming code here


def test_code_on_a_robot_and_a_vlm_without_either() -> None:
    rocker = SwitchAffordance(
        switch_type="rocker", button_count=1, arrangement="single", symbol_hint="none"
    )
    vlm = ScriptedVLM([vlm_answer(rocker, style="prose")])
    robot = FakeRobot(frames=rgbd_frame(depth="ideal")[0])
    assert robot.stow().status is OutcomeStatus.SUCCESS  # your code drives the robot here
    assert vlm.complete("what switch is this?", [robot.capture("hand").rgb])
    assert [c.verb for c in robot.calls] == ["stow", "capture"]
    assert len(vlm.calls) == 1
