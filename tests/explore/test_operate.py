"""SwitchOperator: base-pose search, switch re-localisation, drift correction, exposure matching."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spotlight import sim
from spotlight.errors import InvalidInputError
from spotlight.explore import (
    DriftCorrection,
    SwitchOperator,
    locate_switch,
    shift_primitive,
)
from spotlight.geometry import rotation_about_axis
from spotlight.robot import SE2Pose
from spotlight.scene_graph import OrientedBox
from spotlight.types import ElementPose, MotionPrimitive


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
    C = d.update(seen, stored)
    np.testing.assert_allclose(C[:3, :3] @ seen.center + C[:3, 3], stored.center, atol=1e-12)
    np.testing.assert_allclose(C[:3, :3] @ seen.normal, stored.normal, atol=1e-12)
    T = np.eye(4)
    np.testing.assert_allclose(d.to_believed(d.to_map(T)), T, atol=1e-12)
    with pytest.raises(InvalidInputError, match="rotation_gain"):
        DriftCorrection(rotation_gain=1.5)


def test_base_candidates_avoid_obstacles_and_the_wall() -> None:
    pose = ElementPose([0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    free = SwitchOperator().base_candidates(pose)
    assert free[0].x == pytest.approx(0.75) and free[0].y == pytest.approx(0.0)
    assert all(p.x >= 0.3 for p in free)
    sofa = OrientedBox(np.array([0.8, 0.0, 0.4]), np.array([0.6, 0.8, 0.8]))
    blocked = SwitchOperator(obstacles=(sofa,)).base_candidates(pose)
    assert blocked and all(
        max(abs(p.x - 0.8) - 0.3, 0) ** 2 + max(abs(p.y) - 0.4, 0) ** 2 >= 0.3**2 for p in blocked
    )
    # facing the switch
    p = blocked[0]
    assert math.cos(p.yaw - math.atan2(-p.y, -p.x)) == pytest.approx(1.0)
    with pytest.raises(InvalidInputError, match="standoff"):
        SwitchOperator(standoff=0)


def test_locate_switch_finds_the_plate_despite_an_offset() -> None:
    world = sim.make_world("apartment", seed=0)
    K = sim.default_intrinsics(320, 240)
    T = sim.look_at_element(world, "sw_kitchen", distance=0.8)
    out = sim.render(world, T, K, rng=np.random.default_rng(0))
    truth = next(t for t in out.truth if t.element_id == "sw_kitchen")
    sw = world.element("sw_kitchen")
    # the map thinks the switch is 12 cm to the side
    wrong = ElementPose(truth.pose.center + np.array([0.0, 0.12, 0.0]), truth.pose.normal)
    box = locate_switch(out.frame, wrong, tuple(sw.plate_size), search_m=0.4)
    assert box is not None
    t = truth.bbox
    ix = max(0.0, min(box.x2, t.x2) - max(box.x1, t.x1))
    iy = max(0.0, min(box.y2, t.y2) - max(box.y1, t.y1))
    iou = ix * iy / (box.area + t.area - ix * iy)
    assert iou > 0.6
    # nothing of that size near a bare wall point
    bare = ElementPose(truth.pose.center + np.array([0.0, 0.0, 0.6]), truth.pose.normal)
    assert locate_switch(out.frame, bare, (0.3, 0.3), search_m=0.1) is None


def test_operator_relocalises_under_drift() -> None:
    """With a large localisation error, the stored pose misses; re-localisation presses it."""
    results = {}
    for relocalize in (False, True):
        world = sim.make_world("apartment", seed=0)
        graph = sim.initial_scene_graph(world, seed=0)
        robot = sim.SimulatedRobot(world, seed=3, image_size=(320, 240), localization_noise=0.04)
        for k in range(6):  # drive around: the error accumulates
            robot.move_base(SE2Pose(1.5 + 0.2 * k, 2.0, 0.3 * k))
        sw = graph.node("sw_kitchen")
        op = SwitchOperator.for_graph(graph, relocalize=relocalize)
        results[relocalize] = op(robot, sw, sw.primitives[0])
    assert not results[False].ok
    assert results[True].ok, results[True].reason


def test_unreachable_switch_is_remembered() -> None:
    world = sim.make_world("apartment", seed=0)
    graph = sim.initial_scene_graph(world, seed=0)
    robot = sim.SimulatedRobot(world, seed=0, image_size=(160, 120))
    sw = graph.node("sw_kitchen")
    op = SwitchOperator(max_distance=0.5, max_angle_deg=5.0, max_base_tries=1)
    op.obstacles = (OrientedBox(sw.position + np.array([0.6, 0.0, 0.0]), np.array([1, 1, 1.0])),)
    first = op(robot, sw, sw.primitives[0])
    assert first.status.value == "unreachable"
    n = robot.action_count
    again = op(robot, sw, sw.primitives[0])
    assert again.status.value == "unreachable" and robot.action_count == n
