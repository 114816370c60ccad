"""Motion helpers: stand-off and base poses (with a footprint), gaze poses, primitive shifts, drift."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spotlight.errors import InvalidInputError
from spotlight.geometry import rotation_about_axis
from spotlight.robot import InteractionOutcome, OutcomeStatus
from spotlight.robot.motion import (
    DriftCorrection,
    base_pose_candidates,
    drive_near,
    gaze_pose,
    shift_primitive,
    stand_off_pose,
)
from spotlight.scene_graph import OrientedBox
from spotlight.testing import FakeRobot
from spotlight.types import ElementPose, MotionPrimitive

WALL_SWITCH = ElementPose([0.0, 0.0, 1.1], [1.0, 0.0, 0.0])


def _yaw(a: np.ndarray, deg: float) -> np.ndarray:
    out: np.ndarray = rotation_about_axis(np.array([0.0, 0.0, 1.0]), math.radians(deg)) @ a
    return out


def test_shift_primitive_is_the_rigid_motion_between_poses() -> None:
    stored = ElementPose([1.0, 0.0, 1.1], [1.0, 0.0, 0.0])
    observed = ElementPose([1.05, 0.2, 1.1], _yaw(np.array([1.0, 0.0, 0.0]), 10.0))
    prim = MotionPrimitive("translation", [1, 0, 0], [1.0, 0.02, 1.13], "top push")
    moved = shift_primitive(prim, stored, observed)
    # the offset of the origin from the centre turns with the normal
    np.testing.assert_allclose(
        moved.origin - observed.center, _yaw(prim.origin - stored.center, 10)
    )
    np.testing.assert_allclose(moved.axis, observed.normal, atol=1e-12)
    assert moved.label == "top push" and moved.type is prim.type


def test_drift_correction_maps_observation_onto_the_map() -> None:
    d = DriftCorrection(rotation_gain=1.0)
    stored = ElementPose([2.0, 1.0, 1.1], [0.0, 1.0, 0.0])
    seen = ElementPose([2.1, 0.9, 1.1], _yaw(np.array([0.0, 1.0, 0.0]), -4.0))
    moved = d.update(seen, stored)
    np.testing.assert_allclose(moved.center, stored.center, atol=1e-12)
    np.testing.assert_allclose(moved.normal, stored.normal, atol=1e-12)
    assert d.updates == 1
    T = np.eye(4)
    np.testing.assert_allclose(d.to_believed(d.to_map(T)), T, atol=1e-12)
    with pytest.raises(InvalidInputError) as err:
        DriftCorrection(rotation_gain=1.5)
    assert err.value.argument == "rotation_gain"


def test_stand_off_pose_faces_the_element() -> None:
    base = stand_off_pose(WALL_SWITCH, distance=0.9)
    assert (base.x, base.y) == pytest.approx((0.9, 0.0))
    assert (math.cos(base.yaw), math.sin(base.yaw)) == pytest.approx((-1.0, 0.0))
    side = stand_off_pose(WALL_SWITCH, distance=1.0, angle=math.pi / 4)
    assert (side.x, side.y) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)))
    facing = np.array([math.cos(side.yaw), math.sin(side.yaw)])
    np.testing.assert_allclose(facing, -np.array([side.x, side.y]) / 1.0, atol=1e-12)
    with pytest.raises(InvalidInputError) as err:
        stand_off_pose(ElementPose([0, 0, 0], [0, 0, 1]), distance=1.0)
    assert err.value.argument == "pose"  # a vertical normal
    with pytest.raises(InvalidInputError) as err:
        stand_off_pose(WALL_SWITCH, distance=0.0)
    assert err.value.argument == "distance"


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


def test_drive_near_tries_candidates_until_one_is_reachable() -> None:
    bed = InteractionOutcome(OutcomeStatus.UNREACHABLE, "bed")
    robot = FakeRobot(outcomes=[bed, bed, bed, InteractionOutcome(OutcomeStatus.SUCCESS)])
    outcome, base = drive_near(robot, WALL_SWITCH, distance=1.5)
    assert outcome.ok
    assert len(robot.calls_to("move_base")) == 4
    assert base == base_pose_candidates(WALL_SWITCH, distance=1.5)[3]
    never = FakeRobot(outcomes=[bed])
    outcome, _ = drive_near(never, WALL_SWITCH, distance=1.5)
    assert not outcome.ok
    assert outcome.reason == "bed"
    assert len(never.calls) == len(base_pose_candidates(WALL_SWITCH, distance=1.5))


def test_footprint_keeps_bases_off_obstacles_and_the_wall() -> None:
    pose = ElementPose([0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    free = base_pose_candidates(pose, distance=0.75, footprint=0.3)
    assert free[0].x == pytest.approx(0.75) and free[0].y == pytest.approx(0.0)
    assert all(p.x >= 0.32 for p in free)
    sofa = OrientedBox(np.array([0.8, 0.0, 0.4]), np.array([0.6, 0.8, 0.8]))
    blocked = base_pose_candidates(pose, distance=0.75, footprint=0.3, obstacles=(sofa,))
    assert blocked and len(blocked) < len(free)
    assert all(
        math.hypot(max(abs(p.x - 0.8) - 0.3, 0), max(abs(p.y) - 0.4, 0)) >= 0.32 for p in blocked
    )
    p = blocked[0]  # still facing the switch
    assert math.cos(p.yaw - math.atan2(-p.y, -p.x)) == pytest.approx(1.0)
    assert base_pose_candidates(pose, distance=0.75, footprint=0.0) == (
        base_pose_candidates(pose, distance=0.75)
    )
    with pytest.raises(InvalidInputError) as err:
        base_pose_candidates(pose, distance=0.75, footprint=-0.1)
    assert err.value.argument == "footprint"


def test_drive_near_reports_unreachable_when_every_base_is_blocked() -> None:
    wall = OrientedBox(np.array([1.0, 0.0, 0.5]), np.array([1.6, 8.0, 1.0]))
    outcome, base = drive_near(
        object(),  # type: ignore[arg-type]  # never commanded: every pose is blocked
        WALL_SWITCH,
        distance=0.75,
        footprint=0.3,
        obstacles=(wall,),
    )
    assert outcome.status is OutcomeStatus.UNREACHABLE and base is None
