from __future__ import annotations

import math

import numpy as np
import pytest

from spotlight._steps import (
    base_pose_candidates,
    close_up_distance,
    drive_near,
    gaze_pose,
    horizontal_fov,
    metric_size,
    nearest_index,
    stand_off_pose,
    target_point,
    touches_border,
)
from spotlight.errors import InvalidInputError
from spotlight.types import BBox, ElementPose

WALL_SWITCH = ElementPose([0.0, 0.0, 1.1], [1.0, 0.0, 0.0])


def test_stand_off_pose_faces_the_element() -> None:
    base = stand_off_pose(WALL_SWITCH, distance=0.9)
    assert (base.x, base.y) == pytest.approx((0.9, 0.0))
    assert (math.cos(base.yaw), math.sin(base.yaw)) == pytest.approx((-1.0, 0.0))
    side = stand_off_pose(WALL_SWITCH, distance=1.0, angle=math.pi / 4)
    assert (side.x, side.y) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)))
    facing = np.array([math.cos(side.yaw), math.sin(side.yaw)])
    np.testing.assert_allclose(facing, -np.array([side.x, side.y]) / 1.0, atol=1e-12)
    with pytest.raises(InvalidInputError, match="vertical"):
        stand_off_pose(ElementPose([0, 0, 0], [0, 0, 1]), distance=1.0)
    with pytest.raises(InvalidInputError, match="distance"):
        stand_off_pose(WALL_SWITCH, distance=0.0)


def test_base_pose_candidates_start_in_front_and_are_distinct() -> None:
    cands = base_pose_candidates(WALL_SWITCH, distance=1.5)
    assert (cands[0].x, cands[0].y) == pytest.approx((1.5, 0.0))
    assert len({(round(c.x, 6), round(c.y, 6)) for c in cands}) == len(cands)
    dists = [math.hypot(c.x, c.y) for c in cands]
    assert min(dists) == pytest.approx(0.495, abs=1e-9)  # 1.5 × 0.33
    assert all(c.x > 0 for c in cands)  # always in front of the wall


def test_gaze_pose_looks_at_target_from_height() -> None:
    base = stand_off_pose(WALL_SWITCH, distance=1.5)
    T = gaze_pose(base, WALL_SWITCH.center, height=1.2, forward=0.4)
    np.testing.assert_allclose(T.translation, [1.1, 0.0, 1.2], atol=1e-12)
    d = WALL_SWITCH.center - T.translation
    np.testing.assert_allclose(T.rotation[:, 2], d / np.linalg.norm(d), atol=1e-12)


def test_nearest_index_respects_radius() -> None:
    pts = [np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])]
    assert nearest_index(pts, np.array([0.9, 0.0, 0.0]), radius=0.2) == 1
    assert nearest_index(pts, np.array([0.5, 0.5, 0.0]), radius=0.2) is None
    assert nearest_index([], np.zeros(3), radius=1.0) is None


def test_target_point_accepts_poses_points_and_elements() -> None:
    class Element:
        pose = WALL_SWITCH

    np.testing.assert_allclose(target_point(WALL_SWITCH), WALL_SWITCH.center)
    np.testing.assert_allclose(target_point(Element()), WALL_SWITCH.center)
    np.testing.assert_allclose(target_point([1, 2, 3]), [1, 2, 3])
    with pytest.raises(InvalidInputError, match="target"):
        target_point("switch 1")


def test_close_up_distance_backs_off_for_large_elements() -> None:
    fov = math.radians(60)
    assert (
        close_up_distance(0.08, fov, fill=0.3, minimum=0.3) == 0.3
    )  # a plain switch: the paper's 30 cm
    d = close_up_distance(0.17, fov, fill=0.3, minimum=0.3)  # a four-gang plate
    assert 0.17 / (2 * d * math.tan(fov / 2)) == pytest.approx(0.3)
    with pytest.raises(InvalidInputError, match="fill"):
        close_up_distance(0.1, fov, fill=0.0, minimum=0.3)


def test_metric_size_and_fov() -> None:
    from spotlight.geometry import CameraIntrinsics, look_at
    from spotlight.types import RGBDFrame

    K = CameraIntrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    frame = RGBDFrame(
        np.zeros((480, 640, 3), np.uint8),
        np.ones((480, 640), np.float32),
        K,
        look_at([2, 0, 1], [0, 0, 1]),
    )
    # 50 px at 2 m with f = 500 px is 0.2 m
    assert metric_size(frame, BBox(300, 200, 350, 220), [0.0, 0.0, 1.0]) == pytest.approx(0.2)
    assert horizontal_fov(K) == pytest.approx(2 * math.atan(640 / 1000))


def test_touches_border() -> None:
    assert touches_border(BBox(0.5, 10, 20, 20), (480, 640))
    assert touches_border(BBox(10, 10, 20, 479), (480, 640))
    assert not touches_border(BBox(10, 10, 20, 20), (480, 640))


def test_drive_near_tries_candidates_until_one_is_reachable() -> None:
    from spotlight.robot import InteractionOutcome, OutcomeStatus

    class Blocked:
        def __init__(self, free_after: int) -> None:
            self.tries, self.free_after = 0, free_after

        def move_base(self, pose, *, timeout_s=30.0):
            self.tries += 1
            ok = self.tries > self.free_after
            return InteractionOutcome(
                OutcomeStatus.SUCCESS if ok else OutcomeStatus.UNREACHABLE, "" if ok else "bed"
            )

    robot = Blocked(free_after=3)
    outcome, base = drive_near(robot, WALL_SWITCH, distance=1.5)  # type: ignore[arg-type]
    assert outcome.ok
    assert robot.tries == 4
    assert base == base_pose_candidates(WALL_SWITCH, distance=1.5)[3]
    never = Blocked(free_after=10**6)
    outcome, _ = drive_near(never, WALL_SWITCH, distance=1.5)  # type: ignore[arg-type]
    assert not outcome.ok
    assert outcome.reason == "bed"
    assert never.tries == len(base_pose_candidates(WALL_SWITCH, distance=1.5))
