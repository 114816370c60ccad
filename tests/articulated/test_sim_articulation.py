"""Executing opening trajectories in the simulated apartment, front boxes, scene-graph glue."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spotlight import sim
from spotlight.articulated import (
    ArticulationKind,
    apply_opening,
    estimate_articulation,
    gripper_frame,
    opening_trajectory,
)
from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform, look_at, rotation_about_axis
from spotlight.robot import OutcomeStatus, SE2Pose
from spotlight.sim._articulation import (
    front_bbox,
    front_corners,
    true_articulation,
    update_articulated_node,
)
from spotlight.sim._physics import execute_opening
from spotlight.types import MotionPrimitive

DOORS = ["door_kitchen", "door_bedroom"]
DRAWERS = ["drawer_kitchen_top", "drawer_kitchen_bottom", "drawer_dresser"]


@pytest.fixture(scope="module")
def apartment() -> sim.World:
    return sim.make_world("apartment")


@pytest.fixture
def world(apartment: sim.World) -> sim.World:
    return apartment.copy_world()


def _shifted(art, shift):  # the hinge moved sideways, the lever grown by the same amount
    d = art.handle_center - art.origin
    d = d / np.linalg.norm(d)
    prim = MotionPrimitive(art.primitive.type, art.axis, art.origin - shift * d)
    return dataclasses.replace(art, primitive=prim, lever=art.lever + shift)


@pytest.mark.parametrize("door_id", DOORS)
def test_true_door_trajectory_opens_the_door_and_moves_its_handle(
    world: sim.World, door_id: str
) -> None:
    art = true_articulation(world, door_id)
    assert art.kind is ArticulationKind.DOOR
    assert art.lever == pytest.approx(math.hypot(0.72, 0.05), abs=1e-6)
    res = execute_opening(world, opening_trajectory(art, include_grasp=True))
    assert res.outcome.ok, res.outcome.reason
    assert res.articulation_id == door_id
    assert res.kind == "door"
    assert world.door(door_id).angle == pytest.approx(math.pi / 2, abs=0.01)
    assert res.opened == pytest.approx(math.pi / 2, abs=0.01)
    d = world.door(door_id)
    h = world.element(d.handle_id)
    np.testing.assert_allclose(h.center, d.handle_pose()[0], atol=1e-9)
    # the handle went where the last waypoint is
    last = opening_trajectory(art)[-1]
    np.testing.assert_allclose(h.center, last.translation, atol=0.005)
    assert res.max_deviation < 0.01  # only the chords between 5 waypoints
    assert res.outcome.duration_s > 0


@pytest.mark.parametrize("drawer_id", DRAWERS)
def test_true_drawer_pull_extends_the_drawer(world: sim.World, drawer_id: str) -> None:
    art = true_articulation(world, drawer_id)
    assert art.kind is ArticulationKind.DRAWER
    out = execute_opening(world, opening_trajectory(art, distance=0.25, include_grasp=True)).outcome
    assert out.ok, out.reason
    assert world.drawer(drawer_id).extension == pytest.approx(0.25, abs=1e-9)


def test_a_hinge_off_by_more_than_the_tolerance_slips_with_a_reason(world: sim.World) -> None:
    art = true_articulation(world, "door_kitchen")
    good = execute_opening(
        world.copy_world(), opening_trajectory(_shifted(art, 0.02), include_grasp=True)
    )
    assert good.outcome.ok
    bad = execute_opening(world, opening_trajectory(_shifted(art, 0.08), include_grasp=True))
    assert bad.outcome.status is OutcomeStatus.CONTACT_LOST
    assert "hinge arc" in bad.outcome.reason
    assert "tolerance 4.0 cm" in bad.outcome.reason
    # the door moved until the grasp slipped, and stays there
    assert 0 < world.door("door_kitchen").angle < math.radians(80)
    assert world.door("door_kitchen").angle == pytest.approx(bad.end_state)
    strict = execute_opening(
        world.copy_world(),
        opening_trajectory(_shifted(art, 0.02), include_grasp=True),
        tolerance=0.01,
    )
    assert strict.outcome.status is OutcomeStatus.CONTACT_LOST


def test_a_missed_grasp_moves_nothing(world: sim.World) -> None:
    art = true_articulation(world, "door_bedroom")
    up = Transform.from_rt(np.eye(3), [0.0, 0.0, 0.2])
    res = execute_opening(world, [up @ T for T in opening_trajectory(art, include_grasp=True)])
    assert res.outcome.status is OutcomeStatus.CONTACT_LOST
    assert "nothing moved" in res.outcome.reason
    assert "door_bedroom_handle" in res.outcome.reason
    assert world.door("door_bedroom").angle == 0.0
    # approaching from the side (gripper x along the front) is no grasp either
    side = gripper_frame(art.handle_pose, roll=art.roll) @ Transform.from_rt(
        rotation_about_axis([0, 0, 1], math.pi / 2), [0, 0, 0]
    )
    res = execute_opening(world, [side, *opening_trajectory(art)])
    assert res.outcome.status is OutcomeStatus.CONTACT_LOST
    assert "normal" in res.outcome.reason
    assert world.door("door_bedroom").angle == 0.0


def test_the_door_stops_at_its_limit(world: sim.World) -> None:
    art = true_articulation(world, "door_kitchen")
    res = execute_opening(
        world, opening_trajectory(art, angle=math.pi, steps=10, include_grasp=True)
    )
    assert res.outcome.status is OutcomeStatus.STALLED
    assert "end stop" in res.outcome.reason
    assert world.door("door_kitchen").angle == pytest.approx(world.door("door_kitchen").max_angle)


def test_a_gripper_that_does_not_turn_with_the_leaf_slips(world: sim.World) -> None:
    """The authors' Euler-convention mix-up: right positions, wrong orientations."""
    art = true_articulation(world, "door_kitchen")
    wps = opening_trajectory(art, include_grasp=True)
    fixed = [Transform.from_rt(wps[0].rotation, T.translation) for T in wps]
    res = execute_opening(world, fixed)
    assert res.outcome.status is OutcomeStatus.CONTACT_LOST
    assert "twisted" in res.outcome.reason
    assert math.radians(15) < res.end_state < math.radians(30)


def test_a_drawer_pulled_sideways_jams_and_stops(world: sim.World) -> None:
    art = true_articulation(world, "drawer_dresser")
    tilted = dataclasses.replace(
        art,
        primitive=MotionPrimitive(
            art.primitive.type,
            rotation_about_axis([0, 0, 1], math.radians(20)) @ art.axis,
            art.origin,
        ),
    )
    res = execute_opening(world, opening_trajectory(tilted, include_grasp=True))
    assert res.outcome.status is OutcomeStatus.CONTACT_LOST
    assert "pull line" in res.outcome.reason
    assert 0.0 < world.drawer("drawer_dresser").extension < 0.3


@pytest.mark.parametrize(
    ("waypoints", "match"),
    [
        ([], "waypoints"),
        ([np.eye(4)], "waypoints"),
        ([np.eye(4), np.full((4, 4), np.nan)], "waypoints\\[1\\]"),
        ("ab", "waypoints"),
    ],
    ids=["empty", "one", "nan", "string"],
)
def test_bad_waypoints_are_rejected(world: sim.World, waypoints, match: str) -> None:
    with pytest.raises(InvalidInputError, match=match):
        execute_opening(world, waypoints)


def test_bad_tolerances_are_rejected(world: sim.World) -> None:
    wps = opening_trajectory(true_articulation(world, "door_kitchen"), include_grasp=True)
    with pytest.raises(InvalidInputError, match="tolerance"):
        execute_opening(world, wps, tolerance=0.0)
    with pytest.raises(InvalidInputError, match="articulation_id"):
        true_articulation(world, "sw_hall")


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    shift=st.floats(-0.15, 0.15),
    tilt=st.floats(-0.3, 0.3),
    angle=st.floats(0.05, math.pi),
    steps=st.integers(1, 8),
)
def test_any_trajectory_keeps_the_door_within_its_limits(
    apartment: sim.World, shift: float, tilt: float, angle: float, steps: int
) -> None:
    world = apartment.copy_world()
    art = _shifted(true_articulation(world, "door_bedroom"), shift)
    art = dataclasses.replace(
        art,
        primitive=MotionPrimitive(
            art.primitive.type, rotation_about_axis([1, 0, 0], tilt) @ art.axis, art.origin
        ),
    )
    res = execute_opening(
        world, opening_trajectory(art, angle=angle, steps=steps, include_grasp=True)
    )
    d = world.door("door_bedroom")
    assert 0.0 <= d.angle <= d.max_angle
    assert d.angle == res.end_state
    assert res.outcome.ok or res.outcome.reason
    if res.outcome.ok:
        assert res.max_deviation <= 0.04


def test_front_bbox_contains_the_handle_and_matches_the_leaf(apartment: sim.World) -> None:
    K = sim.default_intrinsics()
    world = apartment.copy_world()
    corners = front_corners(world, "door_kitchen")
    assert corners.shape == (4, 3)
    np.testing.assert_allclose(np.linalg.norm(corners[2] - corners[0]), 0.8)
    np.testing.assert_allclose(np.linalg.norm(corners[1] - corners[0]), 2.0)
    T = look_at(corners.mean(axis=0) + np.array([-2.8, 0.1, 0.3]), corners.mean(axis=0))
    box = front_bbox(world, "door_kitchen", T, K)
    out = sim.render(world, T, K, rng=np.random.default_rng(0), sensor=sim.SensorModel.ideal())
    handle = next(t for t in out.truth if t.element_id == "door_kitchen_handle").bbox
    assert box is not None
    assert box.x1 <= handle.x1
    assert handle.x2 <= box.x2
    assert box.y1 <= handle.y1 <= handle.y2 <= box.y2
    # a camera looking away sees no front
    away = look_at(
        corners.mean(axis=0) + np.array([-2.8, 0.0, 0.0]),
        corners.mean(axis=0) + np.array([-5.0, 0.0, 0.0]),
    )
    assert front_bbox(world, "door_kitchen", away, K) is None


def test_estimate_then_open_in_the_rendered_apartment(apartment: sim.World) -> None:
    """Rendered RGB-D (default noise) → estimate → trajectory → the door swings open ≥ 80°."""
    K = sim.default_intrinsics()
    world = sim.World.from_json(apartment.to_json())
    for aid, dist in (("door_bedroom", 2.8), ("drawer_kitchen_top", 1.1)):
        truth = true_articulation(world, aid)
        c = front_corners(world, aid).mean(axis=0)
        d = rotation_about_axis([0, 0, 1], math.radians(12)) @ truth.normal
        T = look_at(c + dist * d + [0, 0, 0.35], c)
        out = sim.render(world, T, K, rng=np.random.default_rng(1))
        h = next(t for t in out.truth if t.element_id == _handle_of(world, aid))
        art = estimate_articulation(out.frame, front_bbox(world, aid, T, K), h.bbox)
        assert art.kind is truth.kind
        clean = sim.World.from_json(apartment.to_json())
        res = execute_opening(clean, opening_trajectory(art, include_grasp=True))
        assert res.outcome.ok, res.outcome.reason
        if art.kind is ArticulationKind.DOOR:
            assert math.degrees(clean.door(aid).angle) >= 80
            assert math.degrees(math.acos(min(1.0, float(art.axis @ truth.axis)))) < 3
            assert abs(art.lever - truth.lever) < 0.02
        else:
            assert clean.drawer(aid).extension == pytest.approx(0.3, abs=0.01)


def _handle_of(world: sim.World, aid: str) -> str:
    return next(h.element_id for h in world.handles if h.articulation_id == aid)


def test_scene_graph_door_node_follows_the_opening(world: sim.World) -> None:
    graph = sim.initial_scene_graph(world)
    art = true_articulation(world, "door_kitchen")
    node = update_articulated_node(graph, "door_kitchen", state=0.0, articulation=art)
    assert node.state == 0.0
    assert node.primitives == (art.primitive,)
    assert node.attributes["articulation_kind"] == "door"
    res = execute_opening(world, opening_trajectory(art, include_grasp=True))
    moved = apply_opening(art, res.opened)
    node = update_articulated_node(graph, "door_kitchen", state=res.end_state, articulation=moved)
    assert node.state == pytest.approx(math.pi / 2, abs=0.01)
    np.testing.assert_allclose(
        node.pose.center, world.element("door_kitchen_handle").center, atol=1e-6
    )
    np.testing.assert_allclose(
        node.pose.normal, world.element("door_kitchen_handle").normal, atol=1e-6
    )
    assert node.primitives[0].type is art.primitive.type
    np.testing.assert_allclose(node.primitives[0].axis, art.axis)
    with pytest.raises(InvalidInputError, match="state"):
        update_articulated_node(graph, "door_kitchen", state=-0.1)
    with pytest.raises(InvalidInputError, match="node_id"):
        update_articulated_node(graph, "nope", state=0.1)


def test_scene_graph_drawer_node_follows_the_opening(world: sim.World) -> None:
    graph = sim.initial_scene_graph(world)
    art = true_articulation(world, "drawer_kitchen_top")
    res = execute_opening(world, opening_trajectory(art, distance=0.2, include_grasp=True))
    node = update_articulated_node(
        graph,
        "drawer_kitchen_top",
        state=res.end_state,
        articulation=apply_opening(art, res.opened),
    )
    assert node.state == pytest.approx(0.2)
    np.testing.assert_allclose(
        node.primitives[0].origin, world.element("drawer_kitchen_top_handle").center, atol=1e-9
    )


def test_simulated_robot_follows_a_trajectory_within_reach(world: sim.World) -> None:
    robot = sim.SimulatedRobot(
        world, sim.SimulatedRobotConfig(localization_noise=0.0, heading_noise_deg=0.0), seed=0
    )
    assert robot.move_base(SE2Pose(3.6, 1.7, 0.0)).ok
    art = true_articulation(world, "door_kitchen")
    out = robot.follow_trajectory(opening_trajectory(art, include_grasp=True))
    assert out.ok, out.reason
    assert world.door("door_kitchen").angle == pytest.approx(math.pi / 2, abs=0.01)
    # the bedroom door is out of reach from here: nothing moves
    far = robot.follow_trajectory(
        opening_trajectory(true_articulation(world, "door_bedroom"), include_grasp=True)
    )
    assert far.status is OutcomeStatus.UNREACHABLE
    assert "nothing moved" in far.reason
    assert world.door("door_bedroom").angle == 0.0
    slow = robot.follow_trajectory(opening_trajectory(art, include_grasp=True), timeout_s=0.5)
    assert slow.status is OutcomeStatus.TIMEOUT
