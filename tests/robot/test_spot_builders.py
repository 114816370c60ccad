"""The SDK protos each builder produces, checked field by field."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("bosdyn.client")

from bosdyn.api import arm_command_pb2, image_pb2
from bosdyn.api.spot import robot_command_pb2 as spot_command_pb2
from bosdyn.client import math_helpers
from bosdyn.client.robot_command import RobotCommandBuilder

from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform, look_at, rotation_about_axis
from spotlight.robot import SE2Pose
from spotlight.robot.spot import (
    CLAW_OPEN_ANGLE_RAD,
    FORCE_CAP_N,
    SpotConfig,
    build_arm_cartesian_command,
    build_gripper_command,
    build_hand_camera_command,
    build_image_requests,
    build_impedance_command,
    build_primitive_commands,
    build_se2_trajectory_command,
    build_stop_command,
    build_stow_command,
)
from spotlight.robot.spot._sdk import se3_pose_proto, transform_from_se3_proto
from spotlight.types import ElementPose, MotionPrimitive, MotionType

WALL = ElementPose(center=[1.0, 0.0, 1.0], normal=[-1.0, 0.0, 0.0])


def _T(pose_proto) -> np.ndarray:
    return transform_from_se3_proto(pose_proto).matrix


def test_se3_conversion_round_trips_and_matches_bosdyn(rng: np.random.Generator) -> None:
    for _ in range(20):
        axis = rng.normal(size=3)
        R = rotation_about_axis(axis / np.linalg.norm(axis), rng.uniform(-np.pi, np.pi))
        T = Transform.from_rt(R, rng.normal(size=3))
        proto = se3_pose_proto(T)
        np.testing.assert_allclose(_T(proto), T.matrix, atol=1e-9)
        # Same matrix as the SDK's own conversion.
        np.testing.assert_allclose(
            math_helpers.SE3Pose.from_proto(proto).to_matrix(), T.matrix, atol=1e-9
        )
        assert proto.rotation.w >= 0


def test_image_requests() -> None:
    color, depth = build_image_requests("hand_color_image", "hand_depth_in_hand_color_frame")
    assert color.image_source_name == "hand_color_image"
    assert color.quality_percent == 75
    assert color.image_format == image_pb2.Image.FORMAT_JPEG
    assert color.pixel_format == image_pb2.Image.PIXEL_FORMAT_RGB_U8
    assert depth.image_source_name == "hand_depth_in_hand_color_frame"
    assert depth.image_format == image_pb2.Image.FORMAT_RAW
    assert depth.pixel_format == image_pb2.Image.PIXEL_FORMAT_DEPTH_U16
    raw, _ = build_image_requests("a", "b", quality_percent=90, color_format="raw")
    assert raw.image_format == image_pb2.Image.FORMAT_RAW
    assert raw.quality_percent == 90
    with pytest.raises(InvalidInputError) as err:
        build_image_requests("a", "b", quality_percent=0)
    assert err.value.argument == "quality_percent"
    with pytest.raises(InvalidInputError) as err:
        build_image_requests("", "b")
    assert err.value.argument == "color_source"


def test_se2_trajectory_command() -> None:
    cmd = build_se2_trajectory_command(
        SE2Pose(1.5, -0.5, 0.3),
        frame_name="odom",
        max_linear_velocity_mps=0.4,
        max_angular_velocity_rps=0.6,
    )
    mob = cmd.synchronized_command.mobility_command
    req = mob.se2_trajectory_request
    assert req.se2_frame_name == "odom"
    assert len(req.trajectory.points) == 1
    pt = req.trajectory.points[0]
    assert (pt.pose.position.x, pt.pose.position.y, pt.pose.angle) == (1.5, -0.5, 0.3)
    params = spot_command_pb2.MobilityParams()
    assert mob.params.Unpack(params)
    assert params.vel_limit.max_vel.linear.x == pytest.approx(0.4)
    assert params.vel_limit.max_vel.linear.y == pytest.approx(0.4)
    assert params.vel_limit.max_vel.angular == pytest.approx(0.6)
    assert params.vel_limit.min_vel.angular == pytest.approx(-0.6)
    assert not cmd.synchronized_command.HasField("arm_command")
    with pytest.raises(InvalidInputError) as err:
        build_se2_trajectory_command((1.0, 2.0, 0.0))  # type: ignore[arg-type]
    assert err.value.argument == "pose"
    with pytest.raises(InvalidInputError) as err:
        build_se2_trajectory_command(SE2Pose(0, 0, 0), frame_name="")
    assert err.value.argument == "frame_name"


def test_arm_cartesian_command() -> None:
    T = Transform.from_rt(rotation_about_axis([0, 0, 1], 0.5), [0.8, 0.1, 0.9])
    cmd = build_arm_cartesian_command(
        T, frame_name="vision", duration_s=2.5, max_linear_velocity_mps=0.3
    )
    req = cmd.synchronized_command.arm_command.arm_cartesian_command
    assert req.root_frame_name == "vision"
    np.testing.assert_allclose(_T(req.root_tform_task), np.eye(4), atol=1e-12)
    np.testing.assert_allclose(_T(req.wrist_tform_tool)[:3, 3], [0.19557, 0, 0])
    pts = req.pose_trajectory_in_task.points
    assert len(pts) == 1
    np.testing.assert_allclose(_T(pts[0].pose), T.matrix, atol=1e-9)
    assert pts[0].time_since_reference.seconds == 2
    assert pts[0].time_since_reference.nanos == 500_000_000
    assert req.max_linear_velocity.value == pytest.approx(0.3)
    assert req.max_angular_velocity.value == pytest.approx(1.5)
    with pytest.raises(InvalidInputError) as err:
        build_arm_cartesian_command(np.ones((4, 4)))
    assert err.value.argument == "T_world_tool"


def test_hand_camera_command_places_the_camera() -> None:
    T_world_camera = look_at([0.5, 0.2, 1.0], [1.0, 0.0, 1.0])
    T_hand_camera = Transform.from_rt(
        np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]), [0.02, 0.0, 0.03]
    )
    cmd = build_hand_camera_command(T_world_camera, T_hand_camera, frame_name="odom")
    req = cmd.synchronized_command.arm_command.arm_cartesian_command
    assert req.root_frame_name == "odom"
    T_world_hand = _T(req.pose_trajectory_in_task.points[0].pose)
    np.testing.assert_allclose(
        T_world_hand @ T_hand_camera.matrix, T_world_camera.matrix, atol=1e-9
    )


def test_impedance_command_fields() -> None:
    poses = [
        Transform.from_rt(np.eye(3), [1.0, 0.0, 1.0]),
        Transform.from_rt(np.eye(3), [1.04, 0, 1]),
    ]
    cmd = build_impedance_command(
        poses,
        [1.0, 6.0],
        frame_name="vision",
        stiffness=(200, 500, 500, 60, 60, 60),
        damping=(2.5, 2.5, 2.5, 1, 1, 1),
        wrench=(8, 0, 0, 0, 0, 0),
        max_force_n=20.0,
        max_torque_nm=5.0,
    )
    req = cmd.synchronized_command.arm_command.arm_impedance_command
    assert req.root_frame_name == "vision"
    np.testing.assert_allclose(_T(req.root_tform_task), np.eye(4), atol=1e-12)
    np.testing.assert_allclose(_T(req.wrist_tform_tool)[:3, 3], [0.19557, 0, 0])
    pts = req.task_tform_desired_tool.points
    assert [p.time_since_reference.seconds for p in pts] == [1, 6]
    np.testing.assert_allclose(_T(pts[1].pose)[:3, 3], [1.04, 0, 1])
    assert list(req.diagonal_stiffness_matrix.values) == [200, 500, 500, 60, 60, 60]
    assert list(req.diagonal_damping_matrix.values) == [2.5, 2.5, 2.5, 1, 1, 1]
    w = req.feed_forward_wrench_at_tool_in_desired_tool
    assert (w.force.x, w.force.y, w.force.z) == (8, 0, 0)
    assert (w.torque.x, w.torque.y, w.torque.z) == (0, 0, 0)
    assert req.max_force_mag.value == 20.0
    assert req.max_torque_mag.value == 5.0
    assert not req.HasField("disable_safety_check")


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"stiffness": (200, 500, 500, 60, 60, -1)}, "stiffness"),
        ({"damping": (-1, 0, 0, 0, 0, 0)}, "damping"),
        ({"stiffness": (1, 2, 3)}, "stiffness"),
        ({"max_force_n": 60.0}, "max_force_n"),
        ({"max_torque_nm": 15.0}, "max_torque_nm"),
        ({"wrench": (25, 0, 0, 0, 0, 0)}, "wrench"),  # above max_force_n=20
    ],
    ids=["neg-stiffness", "neg-damping", "short-stiffness", "force-cap", "torque-cap", "wrench"],
)
def test_impedance_command_rejects_unsafe_values(kwargs: dict, name: str) -> None:
    pose = [Transform.identity()]
    with pytest.raises(InvalidInputError) as info:
        build_impedance_command(pose, [1.0], **kwargs)
    assert info.value.argument == name
    assert FORCE_CAP_N < 60.0


def test_impedance_times_must_increase() -> None:
    poses = [Transform.identity(), Transform.identity()]
    with pytest.raises(InvalidInputError) as err:
        build_impedance_command(poses, [2.0, 1.0])
    assert err.value.argument == "times_s"
    with pytest.raises(InvalidInputError) as err:
        build_impedance_command(poses, [1.0])
    assert err.value.argument == "times_s"


@pytest.mark.parametrize("fraction", [0.0, 0.4, 1.0], ids=["closed", "partial", "open"])
def test_gripper_command_matches_the_sdk_builder(fraction: float) -> None:
    cmd = build_gripper_command(fraction, max_velocity_rps=0.75, max_torque_nm=5.5)
    claw = cmd.synchronized_command.gripper_command.claw_gripper_command
    assert claw.trajectory.points[0].point == pytest.approx(fraction * CLAW_OPEN_ANGLE_RAD)
    assert claw.maximum_open_close_velocity.value == 0.75
    assert claw.maximum_torque.value == 5.5
    assert claw.disable_force_on_contact is False
    ref = RobotCommandBuilder.claw_gripper_open_fraction_command(
        fraction, max_vel=0.75, max_torque=5.5
    )
    assert cmd == ref
    with pytest.raises(InvalidInputError) as err:
        build_gripper_command(1.5)
    assert err.value.argument == "open_fraction"


def test_stow_and_stop_commands() -> None:
    stow = build_stow_command()
    named = stow.synchronized_command.arm_command.named_arm_position_command
    assert named.position == arm_command_pb2.NamedArmPositionsCommand.POSITIONS_STOW
    claw = stow.synchronized_command.gripper_command.claw_gripper_command
    assert claw.trajectory.points[0].point == 0.0
    assert build_stow_command(close_gripper=False) == RobotCommandBuilder.arm_stow_command()
    stop = build_stop_command()
    assert stop.synchronized_command.arm_command.HasField("arm_stop_command")
    assert stop.synchronized_command.mobility_command.HasField("stop_request")
    arm_only = build_stop_command(mobility=False)
    assert not arm_only.synchronized_command.HasField("mobility_command")


def _which_arm(cmd) -> str:
    return cmd.synchronized_command.arm_command.WhichOneof("command") or ""


def test_push_commands() -> None:
    p = MotionPrimitive(MotionType.TRANSLATION, WALL.normal, WALL.center)
    cfg = SpotConfig(world_frame="odom")
    steps = build_primitive_commands(p, WALL, cfg)
    assert [s.name for s in steps] == ["approach", "press", "retreat"]
    assert [s.parts for s in steps] == [
        ("arm_cartesian", "gripper"),
        ("arm_impedance",),
        ("arm_cartesian",),
    ]
    assert steps[0].duration_s == pytest.approx(cfg.gripper_duration_s)  # the claw is slower
    claw = steps[0].command.synchronized_command.gripper_command.claw_gripper_command
    assert claw.trajectory.points[0].point == pytest.approx(CLAW_OPEN_ANGLE_RAD)
    press = steps[1].command.synchronized_command.arm_command.arm_impedance_command
    assert press.root_frame_name == "odom"
    ff = press.feed_forward_wrench_at_tool_in_desired_tool.force.x
    k = list(press.diagonal_stiffness_matrix.values)
    assert k == [cfg.push_stiffness_n_per_m, *cfg.stiffness[1:]]
    assert ff + k[0] * cfg.push_depth_m == pytest.approx(8.0)  # the paper's force at the surface
    assert press.max_force_mag.value == cfg.max_force_n
    tool = press.wrist_tform_tool.position
    assert (tool.x, tool.y, tool.z) == pytest.approx(cfg.wrist_tform_tool_m)
    target = _T(press.task_tform_desired_tool.points[0].pose)
    np.testing.assert_allclose(target[:3, 3], [1.04, 0.0, 1.0], atol=1e-9)
    np.testing.assert_allclose(target[:3, 0], [1.0, 0.0, 0.0], atol=1e-9)  # tool x into the wall
    assert press.task_tform_desired_tool.points[0].time_since_reference.seconds == 6
    assert steps[1].stall_ok
    assert steps[1].contact
    retreat = steps[2].command.synchronized_command.arm_command.arm_cartesian_command
    np.testing.assert_allclose(
        _T(retreat.pose_trajectory_in_task.points[0].pose)[:3, 3], [0.9, 0, 1], atol=1e-9
    )


def test_turn_commands() -> None:
    p = MotionPrimitive(MotionType.ROTATION, WALL.normal, WALL.center)
    steps = build_primitive_commands(p, WALL, SpotConfig())
    assert [s.name for s in steps] == ["approach", "turn", "retreat"]
    close = steps[0].command.synchronized_command.gripper_command.claw_gripper_command
    assert close.trajectory.points[0].point == 0.0
    assert close.maximum_open_close_velocity.value == 0.75
    turn = steps[1].command.synchronized_command.arm_command.arm_impedance_command
    a, b = (_T(pt.pose) for pt in turn.task_tform_desired_tool.points)
    rel = a[:3, :3].T @ b[:3, :3]
    assert math.degrees(math.acos((np.trace(rel) - 1) / 2)) == pytest.approx(70.0)
    assert rel[2, 1] > 0.9  # +70° about tool x: y turns into z
    w = turn.feed_forward_wrench_at_tool_in_desired_tool
    assert (w.force.x, w.torque.x) == (0.0, 0.0)
    assert steps[1].stall_ok  # the knob stops the fist short of its target; contact decides


def test_toggle_commands() -> None:
    p = MotionPrimitive(MotionType.ROTATION, [0.0, 1.0, 0.0], WALL.center)
    steps = build_primitive_commands(p, WALL)
    assert [s.name for s in steps] == ["approach", "contact", "sweep", "retreat"]
    sweep = steps[2].command.synchronized_command.arm_command.arm_impedance_command
    assert len(sweep.task_tform_desired_tool.points) == 4
    assert _which_arm(steps[1].command) == "arm_cartesian_command"


def test_the_lower_jaw_tip_lands_on_the_switch_centre() -> None:
    """Where the physical jaw tip is when the press's desired tool pose meets the wall plane."""
    from spotlight.robot.spot import WRIST_TFORM_JAW_TIP_M

    p = MotionPrimitive(MotionType.TRANSLATION, WALL.normal, WALL.center)
    press = build_primitive_commands(p, WALL)[1]
    imp = press.command.synchronized_command.arm_command.arm_impedance_command
    tool = imp.wrist_tform_tool.position
    wrist_T_tool = np.eye(4)
    wrist_T_tool[:3, 3] = (tool.x, tool.y, tool.z)
    T_tool = _T(imp.task_tform_desired_tool.points[0].pose)
    T_wrist = T_tool @ np.linalg.inv(wrist_T_tool)
    tip_in_wrist = np.array([*WRIST_TFORM_JAW_TIP_M, 1.0])
    tip = (T_wrist @ tip_in_wrist)[:3]
    direction = T_tool[:3, 0]  # the press moves the tip along tool x, into the wall
    # The tip's path crosses the wall plane (x = 1) at the switch centre.
    s = (WALL.center[0] - tip[0]) / direction[0]
    landing = tip + s * direction
    assert np.linalg.norm(landing - WALL.center) < 1e-9  # < 5 mm with room to spare
    # With the hand frame as the tool (the old default) the jaw tip landed 3.9 cm low.
    wrist_T_hand = np.eye(4)
    wrist_T_hand[0, 3] = 0.19557
    T_wrist_old = T_tool @ np.linalg.inv(wrist_T_hand)
    tip_old = (T_wrist_old @ tip_in_wrist)[:3]
    landing_old = tip_old + (WALL.center[0] - tip_old[0]) / direction[0] * direction
    assert np.linalg.norm(landing_old - WALL.center) == pytest.approx(0.03943, abs=1e-6)
