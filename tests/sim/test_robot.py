from __future__ import annotations

import math

import numpy as np
import pytest

from spotlight import sim
from spotlight.articulated import opening_trajectory
from spotlight.errors import InvalidInputError
from spotlight.geometry import look_at, orthonormal_basis
from spotlight.robot import HAND_CAMERA, OutcomeStatus, Robot, SE2Pose, SupportsTrajectory
from spotlight.sim._articulation import true_articulation
from spotlight.types import MotionPrimitive, MotionType

PUSH, TURN = MotionType.TRANSLATION, MotionType.ROTATION

# every error source off: the tests of the physics rules push at exact offsets
IDEAL = sim.SimulatedRobotConfig(
    localization_noise=0.0,
    heading_noise_deg=0.0,
    arm_position_noise=0.0,
    arm_rotation_noise_deg=0.0,
    gripper_noise=0.0,
)


def _robot_at(world: sim.World, element_id: str, distance: float = 0.8) -> sim.SimulatedRobot:
    robot = sim.SimulatedRobot(world, IDEAL)
    e = world.element(element_id)
    n = np.asarray(e.normal)
    x, y = np.asarray(e.center)[:2] + distance * n[:2]
    assert robot.move_base(SE2Pose(float(x), float(y), math.atan2(-n[1], -n[0]))).ok
    return robot


def _push(
    world: sim.World, element_id: str, dx: float = 0.0, dy: float = 0.0, tilt_deg: float = 0.0
):
    e = world.element(element_id)
    lat, ver, n = orthonormal_basis(np.asarray(e.normal))
    axis = math.cos(math.radians(tilt_deg)) * n + math.sin(math.radians(tilt_deg)) * lat
    return MotionPrimitive(PUSH, axis, np.asarray(e.center) + dx * lat + dy * ver), e.pose


def _state(world: sim.World) -> dict:
    return world.model_dump()


def test_protocol_conformance() -> None:
    world = sim.make_world("test_rig")
    robot: Robot = sim.SimulatedRobot(world)
    assert isinstance(robot, Robot)
    dragging: SupportsTrajectory = sim.SimulatedRobot(world)
    assert isinstance(dragging, SupportsTrajectory)
    with pytest.raises(InvalidInputError, match="camera"):
        robot.capture("left_camera")


def test_push_toggles_button_and_wired_lamp() -> None:
    world = sim.make_world("test_rig")
    robot = _robot_at(world, "s1_push_single")
    assert world.lamp("lamp_left").state is False
    prim, at = _push(world, "s1_push_single")
    out = robot.execute(prim, at=at)
    assert out.status is OutcomeStatus.SUCCESS, out.reason
    assert world.element("s1_push_single").state == (True,)
    assert world.lamp("lamp_left").state is True
    assert world.lamp("lamp_right").state is False
    out = robot.execute(prim, at=at)
    assert out.ok
    assert world.lamp("lamp_left").state is False
    assert robot.counters["execute"] == 2
    assert robot.counters["execute_success"] == 2
    assert robot.sim_time_s > 6.0


def test_apartment_two_way_and_one_switch_two_lamps() -> None:
    world = sim.make_world("apartment")
    ceiling = world.lamp("lamp_living_ceiling")
    # left button of sw_living_a toggles the ceiling lamp only
    robot = _robot_at(world, "sw_living_a")
    lat = orthonormal_basis(np.asarray(world.element("sw_living_a").normal))[0]
    b0 = world.element("sw_living_a").buttons[0]
    b1 = world.element("sw_living_a").buttons[1]
    assert (np.asarray(b0.center) - np.asarray(b1.center)) @ lat < 0  # b0 is on the left
    prim, at = _push(world, "sw_living_a", dx=-0.0145)
    assert robot.execute(prim, at=at).ok
    assert ceiling.state is True
    assert world.lamp("lamp_living_standing").state is False
    # the other end of the two-way circuit switches it back off (rocker: lower half = off? no,
    # the rocker is off, its upper half switches it on, which toggles the circuit)
    robot = _robot_at(world, "sw_living_b")
    prim, at = _push(world, "sw_living_b", dy=0.015)
    assert robot.execute(prim, at=at).ok
    assert ceiling.state is False
    robot = _robot_at(world, "sw_kitchen")
    prim, at = _push(world, "sw_kitchen")
    assert robot.execute(prim, at=at).ok
    assert world.lamp("lamp_kitchen_1").state
    assert world.lamp("lamp_kitchen_2").state


def test_rocker_halves() -> None:
    world = sim.make_world("test_rig")
    robot = _robot_at(world, "s4_rocker_arrows")
    top, at = _push(world, "s4_rocker_arrows", dy=0.015)
    bottom, _ = _push(world, "s4_rocker_arrows", dy=-0.015)
    middle, _ = _push(world, "s4_rocker_arrows", dy=0.0)
    assert robot.execute(bottom, at=at).status is OutcomeStatus.NO_EFFECT  # already off
    assert robot.execute(middle, at=at).status is OutcomeStatus.NO_EFFECT
    assert robot.execute(top, at=at).ok
    assert world.lamp("lamp_right").state is True
    assert robot.execute(top, at=at).status is OutcomeStatus.NO_EFFECT
    assert robot.execute(bottom, at=at).ok
    assert world.lamp("lamp_right").state is False


@pytest.mark.parametrize(
    ("element_id", "kwargs", "status", "reason"),
    [
        ("s1_push_single", {"dx": 0.036}, OutcomeStatus.NO_EFFECT, "casing"),
        ("s1_push_single", {"dx": 0.08}, OutcomeStatus.CONTACT_LOST, "missed"),
        ("s1_push_single", {"tilt_deg": 35.0}, OutcomeStatus.CONTACT_LOST, "slipped"),
        ("s5_rotary_knob", {}, OutcomeStatus.NO_EFFECT, "needs a turn"),
        ("s6_toggle_lever", {}, OutcomeStatus.NO_EFFECT, "horizontal axis"),
    ],
    ids=["casing", "miss", "oblique", "push-knob", "push-lever"],
)
def test_push_failures_change_nothing(element_id, kwargs, status, reason) -> None:
    world = sim.make_world("test_rig")
    robot = _robot_at(world, element_id)
    before = _state(world)
    prim, at = _push(world, element_id, **kwargs)
    out = robot.execute(prim, at=at)
    assert out.status is status
    assert reason in out.reason
    assert _state(world) == before


def test_push_into_empty_space_loses_contact() -> None:
    world = sim.make_world("test_rig")
    robot = _robot_at(world, "s1_push_single")
    prim = MotionPrimitive(PUSH, (1.0, 0.0, 0.0), (0.0, -0.45, 0.65))
    out = robot.execute(prim, at=world.element("s1_push_single").pose)
    assert out.status is OutcomeStatus.CONTACT_LOST


def test_rotary_knob_turns() -> None:
    world = sim.make_world("test_rig")
    knob = world.element("s5_rotary_knob")
    robot = _robot_at(world, knob.element_id)
    lat, ver, n = orthonormal_basis(np.asarray(knob.normal))
    c = np.asarray(knob.center)
    cases = [
        (
            MotionPrimitive(TURN, n, c + 0.015 * lat),
            OutcomeStatus.CONTACT_LOST,
            "off the knob axis",
        ),
        (MotionPrimitive(TURN, n + 0.6 * ver, c), OutcomeStatus.CONTACT_LOST, "slipped"),
        (MotionPrimitive(TURN, -n, c + 0.003 * ver), OutcomeStatus.SUCCESS, "turned"),
    ]
    for prim, status, reason in cases:
        out = robot.execute(prim, at=knob.pose)
        assert out.status is status, out.reason
        assert reason in out.reason
    assert knob.state == (True,)


def test_toggle_lever_needs_horizontal_rotation() -> None:
    world = sim.make_world("test_rig")
    lever = world.element("s6_toggle_lever")
    robot = _robot_at(world, lever.element_id)
    lat, _, n = orthonormal_basis(np.asarray(lever.normal))
    c = np.asarray(lever.center)
    out = robot.execute(MotionPrimitive(TURN, n, c), at=lever.pose)
    assert out.status is OutcomeStatus.NO_EFFECT
    out = robot.execute(MotionPrimitive(TURN, lat, c), at=lever.pose)
    assert out.ok
    assert lever.state == (True,)
    # a turn on a push button does nothing
    push = world.element("s1_push_single")
    robot = _robot_at(world, push.element_id)
    out = robot.execute(MotionPrimitive(TURN, push.normal, push.center), at=push.pose)
    assert out.status is OutcomeStatus.NO_EFFECT


def test_unreachable_timeout_and_facing_away_change_nothing() -> None:
    world = sim.make_world("test_rig")
    robot = _robot_at(world, "s1_push_single", distance=2.0)
    before = _state(world)
    prim, at = _push(world, "s1_push_single")
    out = robot.execute(prim, at=at)
    assert out.status is OutcomeStatus.UNREACHABLE
    robot = _robot_at(world, "s1_push_single")
    out = robot.execute(prim, at=at, timeout_s=1.0)
    assert out.status is OutcomeStatus.TIMEOUT
    flipped = sim.make_world("test_rig").element("s1_push_single").pose
    from spotlight.types import ElementPose

    away = ElementPose(flipped.center, -flipped.normal)
    out = robot.execute(prim, at=away)
    assert out.status is OutcomeStatus.UNREACHABLE
    assert "faces away" in out.reason
    assert _state(world) == before
    with pytest.raises(InvalidInputError, match="primitive"):
        robot.execute("push", at=at)  # type: ignore[arg-type]


def test_move_base_and_camera_limits() -> None:
    world = sim.make_world("apartment")
    robot = sim.SimulatedRobot(world, IDEAL)
    out = robot.move_base(SE2Pose(20.0, 2.0, 0.0))
    assert out.status is OutcomeStatus.UNREACHABLE
    assert "floor map" in out.reason
    out = robot.move_base(SE2Pose(2.2, 2.4, 0.0))  # under the table
    assert out.status is OutcomeStatus.UNREACHABLE
    assert "table" in out.reason
    out = robot.move_base(SE2Pose(1.0, 1.0, 0.0), timeout_s=0.5)
    assert out.status is OutcomeStatus.TIMEOUT
    far = look_at((5.0, 1.0, 1.0), (6.0, 1.0, 1.0))
    assert robot.move_camera(far).status is OutcomeStatus.UNREACHABLE
    x, y, _ = world.robot_start
    near = look_at((x - 0.4, y, 1.0), (x - 2.0, y, 1.0))
    assert robot.move_camera(near).ok
    np.testing.assert_allclose(robot.T_world_camera.matrix, near.matrix, atol=1e-9)
    with pytest.raises(InvalidInputError, match="T_world_camera"):
        robot.move_camera(np.diag([2.0, 1.0, 1.0, 1.0]))
    assert robot.stow().ok
    assert robot.action_count == 6  # the rejected transform is not an action


def test_localization_error_in_reported_pose() -> None:
    world = sim.make_world("test_rig")
    robot = sim.SimulatedRobot(
        world, sim.SimulatedRobotConfig(localization_noise=0.02, heading_noise_deg=1.0), seed=3
    )
    assert robot.move_base(SE2Pose(1.0, 0.1, math.pi)).ok
    frame = robot.capture(HAND_CAMERA)
    err = np.linalg.norm(frame.T_world_camera.translation - robot.true_T_world_camera.translation)
    assert 1e-4 < err < 0.2
    assert robot.base_pose == SE2Pose(1.0, 0.1, math.pi)
    assert frame.T_world_camera.child == "hand_camera"


def test_localization_error_cancels_while_base_stays() -> None:
    # perceive in the believed frame, act in the believed frame: the push lands
    world = sim.make_world("test_rig")
    config = sim.SimulatedRobotConfig(
        localization_noise=0.03, heading_noise_deg=2.0, gripper_noise=0.0
    )
    robot = sim.SimulatedRobot(world, config, seed=5)
    e = world.element("s1_push_single")
    assert robot.move_base(SE2Pose(0.8, e.center[1], math.pi)).ok
    M = robot._to_true()
    believed_center = np.linalg.inv(M) @ np.array([*e.center, 1.0])
    believed_normal = np.linalg.inv(M)[:3, :3] @ np.asarray(e.normal)
    from spotlight.types import ElementPose

    at = ElementPose(believed_center[:3], believed_normal)
    out = robot.execute(MotionPrimitive(PUSH, at.normal, at.center), at=at)
    assert out.ok, out.reason


def test_drawer_and_door() -> None:
    world = sim.make_world("apartment")
    dr = world.drawer("drawer_kitchen_top")
    h = world.element(dr.handle_id)
    robot = _robot_at(world, h.element_id, distance=0.7)
    pull = MotionPrimitive(PUSH, -np.asarray(dr.axis), h.center)  # gripper moves along +axis
    assert robot.execute(pull, at=h.pose).ok
    assert dr.extension == pytest.approx(dr.max_extension)
    assert np.asarray(world.element(dr.handle_id).center)[1] == pytest.approx(h.center[1])


def _door_robot(world: sim.World) -> sim.SimulatedRobot:
    robot = sim.SimulatedRobot(world, IDEAL)
    assert robot.move_base(SE2Pose(3.6, 1.7, 0.0)).ok  # the kitchen door's whole arc in reach
    return robot


def test_a_turn_at_a_door_handle_drags_the_door_as_a_trajectory_does() -> None:
    # one door physics: execute(turn) and follow_trajectory give the same door
    by_turn, by_path = sim.make_world("apartment"), sim.make_world("apartment")
    art = true_articulation(by_turn, "door_kitchen")
    turned = _door_robot(by_turn).execute(art.primitive, at=art.handle_pose)
    followed = _door_robot(by_path).follow_trajectory(opening_trajectory(art, include_grasp=True))
    assert turned.ok, turned.reason
    assert followed.ok, followed.reason
    assert turned.duration_s == pytest.approx(followed.duration_s)
    angle = by_turn.door("door_kitchen").angle
    assert angle == pytest.approx(math.pi / 2, abs=0.01)
    assert angle == pytest.approx(by_path.door("door_kitchen").angle, abs=1e-9)
    # turning the other way closes it again
    closing = MotionPrimitive(TURN, -art.axis, art.origin)
    opened = true_articulation(by_turn, "door_kitchen")
    out = _door_robot(by_turn).execute(closing, at=opened.handle_pose)
    assert out.ok, out.reason
    assert by_turn.door("door_kitchen").angle == pytest.approx(0.0, abs=0.01)


def test_a_turn_about_the_wrong_axis_loses_the_door_handle() -> None:
    world = sim.make_world("apartment")
    art = true_articulation(world, "door_kitchen")
    wrong = MotionPrimitive(TURN, (0.0, 1.0, 0.0), art.handle_center)
    out = _door_robot(world).execute(wrong, at=art.handle_pose)
    assert out.status is OutcomeStatus.CONTACT_LOST, out.reason
    assert world.door("door_kitchen").angle < math.radians(5)


def test_lamp_appearance_follows_state() -> None:
    world = sim.make_world("apartment")
    K = sim.default_intrinsics(320, 240)
    T = look_at((5.2, 2.0, 1.4), (5.6, 1.25, 2.3))
    rng = np.random.default_rng(0)
    before = sim.render(world, T, K, rng=rng).frame.rgb
    world.operate_button("sw_kitchen/b0", True)
    after = sim.render(world, T, K, rng=rng).frame.rgb
    sat_before = int((before.min(axis=2) > 245).sum())
    sat_after = int((after.min(axis=2) > 245).sum())
    assert sat_before < 20
    assert sat_after > 200
