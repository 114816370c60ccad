"""The loopback Spot through the real ``bosdyn.client`` classes: services, robot-shaped data, outcomes.

Everything here talks gRPC over TLS to a :class:`spotlight.sim.SpotLoopback` on 127.0.0.1 with
the SDK's own clients (``create_standard_sdk``, ``authenticate``, ``time_sync``,
``LeaseClient``, ``ImageClient``, ``RobotStateClient``, ``RobotCommandClient``); the end-to-end
tests drive ``Pipeline.operate`` and ``discover_wiring`` through ``SpotRobot`` on top of them.
"""

from __future__ import annotations

import math
import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest

pytest.importorskip(
    "bosdyn.client", reason="the loopback Spot needs the spot extra (bosdyn-client)"
)
if shutil.which("openssl") is None:  # pragma: no cover
    pytest.skip(
        "the loopback Spot needs the openssl command for its TLS certificate",
        allow_module_level=True,
    )

from bosdyn.api import image_pb2
from bosdyn.client import frame_helpers
from bosdyn.client.auth import InvalidLoginError
from bosdyn.client.exceptions import LeaseUseError, UnauthenticatedError
from bosdyn.client.image import ImageClient
from bosdyn.client.lease import LeaseClient, LeaseKeepAlive
from bosdyn.client.robot_command import NotPoweredOnError, RobotCommandBuilder, RobotCommandClient
from bosdyn.client.robot_state import RobotStateClient

from spotlight import sim
from spotlight.geometry import orthonormal_basis
from spotlight.robot import HAND_CAMERA, SE2Pose
from spotlight.robot.spot import SpotClients, SpotConfig, SpotRobot
from spotlight.sim._spot_loopback_geometry import T_WR1_COLOR, T_WR1_HAND

IDEAL = sim.SimulatedRobotConfig(
    localization_noise=0.0,
    heading_noise_deg=0.0,
    arm_position_noise=0.0,
    arm_rotation_noise_deg=0.0,
    gripper_noise=0.0,
)


@pytest.fixture(scope="module")
def loop() -> Iterator[sim.SpotLoopback]:
    with sim.SpotLoopback(sim.make_world("test_rig"), config=IDEAL, seed=3) as spot:
        yield spot


@pytest.fixture(scope="module")
def sdk_robot(loop: sim.SpotLoopback) -> Any:
    robot = loop.connect()
    robot.ensure_client(LeaseClient.default_service_name).take()  # other tests held it
    robot.power_on(timeout_sec=10)
    return robot


@contextmanager
def spot_robot(loop: sim.SpotLoopback) -> Iterator[SpotRobot]:
    """``SpotRobot`` as a user builds it on a real robot: lease, keep-alive, power on."""
    robot = loop.connect()
    lease_client = robot.ensure_client(LeaseClient.default_service_name)
    lease_client.take()  # acquire() on a robot nobody else uses; the shared loopback is used
    with LeaseKeepAlive(lease_client, must_acquire=False, return_at_exit=True):
        robot.power_on(timeout_sec=10)
        yield SpotRobot(SpotConfig(feedback_period_s=0.02), SpotClients.from_robot(robot))


# -- the services ------------------------------------------------------------------------------
def test_sdk_authenticates_time_syncs_and_finds_every_service(loop: sim.SpotLoopback) -> None:
    robot = loop.connect()
    skew = robot.time_sync.get_robot_clock_skew()
    assert abs(skew.seconds + skew.nanos * 1e-9 - 2.5) < 1e-6  # the loopback's clock offset
    names = {s.name for s in robot.list_services()}
    assert {"robot-command", "image", "robot-state", "lease", "time-sync"} <= names
    assert robot.get_id().serial_number == "loopback-0001"


def test_a_wrong_password_and_a_missing_token_are_refused(loop: sim.SpotLoopback) -> None:
    from bosdyn.client import create_standard_sdk

    sdk = create_standard_sdk("intruder", cert_resource_glob=str(loop.ca_cert))
    robot = sdk.create_robot(loop.hostname)
    robot.update_secure_channel_port(loop.port)
    with pytest.raises(InvalidLoginError):
        robot.authenticate(loop.username, "wrong")
    robot.sync_with_services_list([])  # no directory call: that would need a token too
    robot.service_type_by_name["robot-state"] = RobotStateClient.service_type
    robot.authorities_by_name["robot-state"] = "api.spot.robot"
    with pytest.raises(UnauthenticatedError):
        robot.ensure_client(RobotStateClient.default_service_name).get_robot_state()


def test_commands_need_power_and_the_current_lease(loop: sim.SpotLoopback) -> None:
    first = loop.connect("first")
    lease = first.ensure_client(LeaseClient.default_service_name)
    lease.take()
    command = first.ensure_client(RobotCommandClient.default_service_name)
    if first.is_powered_on():
        first.power_off(cut_immediately=True)
    with pytest.raises(NotPoweredOnError):
        command.robot_command(RobotCommandBuilder.claw_gripper_open_fraction_command(1.0))
    first.power_on(timeout_sec=10)
    second = loop.connect("second")
    second.ensure_client(LeaseClient.default_service_name).take()  # another client takes it
    with pytest.raises(LeaseUseError):
        command.robot_command(RobotCommandBuilder.claw_gripper_open_fraction_command(1.0))


# -- robot-shaped data -------------------------------------------------------------------------
def test_hand_sources_are_shaped_as_a_spot_sends_them(
    loop: sim.SpotLoopback, sdk_robot: Any
) -> None:
    image = sdk_robot.ensure_client(ImageClient.default_service_name)
    sources = {s.name: s for s in image.list_image_sources()}
    assert (sources["hand_color_image"].cols, sources["hand_color_image"].rows) == (640, 480)
    assert (sources["hand_depth"].cols, sources["hand_depth"].rows) == (224, 171)
    registered = sources["hand_depth_in_hand_color_frame"]
    assert (registered.cols, registered.rows, registered.depth_scale) == (640, 480, 1000.0)
    color, depth = image.get_image_from_sources(
        ["hand_color_image", "hand_depth_in_hand_color_frame"]
    )
    assert color.shot.image.format == image_pb2.Image.FORMAT_JPEG
    assert depth.shot.image.pixel_format == image_pb2.Image.PIXEL_FORMAT_DEPTH_U16
    units = np.frombuffer(depth.shot.image.data, dtype="<u2").reshape(480, 640)
    valid = units > 0
    assert 0.5 < valid.mean() < 1.0  # registered time-of-flight: mostly filled, with holes
    edges = color.shot.transforms_snapshot.child_to_parent_edge_map
    assert "hand" not in edges
    assert edges[color.shot.frame_name_image_sensor].parent_frame_name == "arm0.link_wr1"
    state = sdk_robot.ensure_client(RobotStateClient.default_service_name).get_robot_state()
    frames = set(state.kinematic_state.transforms_snapshot.child_to_parent_edge_map)
    assert {"hand", "body", "odom", "vision", "gpe", "arm0.link_wr1"} <= frames


def test_frames_compose_to_the_reported_poses(loop: sim.SpotLoopback, sdk_robot: Any) -> None:
    image = sdk_robot.ensure_client(ImageClient.default_service_name)
    (color,) = image.get_image_from_sources(["hand_color_image"])
    snap = color.shot.transforms_snapshot
    T = frame_helpers.get_a_tform_b(snap, "vision", color.shot.frame_name_image_sensor).to_matrix()
    np.testing.assert_allclose(T, loop.simulated_robot.T_world_camera.matrix, atol=1e-9)
    state = sdk_robot.ensure_client(RobotStateClient.default_service_name).get_robot_state()
    T_vision_hand = frame_helpers.get_a_tform_b(
        state.kinematic_state.transforms_snapshot, "vision", "hand"
    ).to_matrix()
    T_hand_sensor = np.linalg.inv(T_vision_hand) @ T
    np.testing.assert_allclose(T_hand_sensor, np.linalg.inv(T_WR1_HAND) @ T_WR1_COLOR, atol=1e-9)
    T_odom_vision = frame_helpers.get_a_tform_b(snap, "odom", "vision").to_matrix()
    assert np.linalg.norm(T_odom_vision[:3, 3]) > 1.0  # odom and vision really differ


def test_spot_robot_capture_reports_the_loopback_camera(loop: sim.SpotLoopback) -> None:
    with spot_robot(loop) as spot:
        frame = spot.capture(HAND_CAMERA)
    assert frame.rgb.shape == (480, 640, 3) and frame.depth.shape == (480, 640)
    np.testing.assert_allclose(
        frame.T_world_camera.matrix, loop.simulated_robot.T_world_camera.matrix, atol=1e-9
    )
    z = frame.depth  # float32 metres after the adapter applied depth_scale
    assert 0.3 < float(np.median(z[z > 0])) < 3.0


# -- commands and time-varying feedback -------------------------------------------------------
def test_feedback_changes_with_time_and_the_claw_moves(
    loop: sim.SpotLoopback, sdk_robot: Any
) -> None:
    from bosdyn.api import gripper_command_pb2

    command = sdk_robot.ensure_client(RobotCommandClient.default_service_name)
    sdk_robot.ensure_client(LeaseClient.default_service_name).take()  # other tests took it
    if not sdk_robot.is_powered_on():
        sdk_robot.power_on(timeout_sec=10)
    state = sdk_robot.ensure_client(RobotStateClient.default_service_name)
    target = 0.0 if state.get_robot_state().manipulator_state.gripper_open_percentage > 50 else 1.0
    # 0.2 rad/s: about 8 s of robot time, 0.4 s of wall time at time_scale 20
    claw = RobotCommandBuilder.claw_gripper_open_fraction_command(target, max_vel=0.2)
    cid = command.robot_command(claw)
    seen = []
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        fb = command.robot_command_feedback(cid).feedback
        seen.append(fb.synchronized_feedback.gripper_command_feedback.claw_gripper_feedback.status)
        if seen[-1] != seen[0]:
            break
        time.sleep(0.005)
    name = gripper_command_pb2.ClawGripperCommand.Feedback.Status.Name
    assert [name(seen[0]), name(seen[-1])] == ["STATUS_IN_PROGRESS", "STATUS_AT_GOAL"]
    opened = state.get_robot_state().manipulator_state.gripper_open_percentage
    assert opened == pytest.approx(100.0 * target)


def test_a_blocked_base_goal_is_reported_blocked(loop: sim.SpotLoopback) -> None:
    from spotlight.robot import OutcomeStatus

    start = loop.simulated_robot.base_pose
    with spot_robot(loop) as spot:
        out = spot.move_base(SE2Pose(-0.5, 0.0, math.pi), timeout_s=5.0)  # behind the rig's wall
    assert out.status is OutcomeStatus.STALLED
    assert loop.simulated_robot.base_pose == start  # it never walked into the wall


def test_bad_requests_get_the_sdk_statuses(loop: sim.SpotLoopback, sdk_robot: Any) -> None:
    from bosdyn.client.image import UnknownImageSourceError, UnsupportedPixelFormatRequestedError
    from bosdyn.client.robot_command import UnknownFrameError

    image = sdk_robot.ensure_client(ImageClient.default_service_name)
    bad = image_pb2.ImageRequest(
        image_source_name="hand_depth_in_hand_color_frame",
        pixel_format=image_pb2.Image.PIXEL_FORMAT_RGB_U8,
    )
    with pytest.raises(UnsupportedPixelFormatRequestedError):
        image.get_image([bad])
    with pytest.raises(UnknownImageSourceError):
        image.get_image_from_sources(["frontleft_fisheye_image"])
    sdk_robot.ensure_client(LeaseClient.default_service_name).take()
    if not sdk_robot.is_powered_on():
        sdk_robot.power_on(timeout_sec=10)
    command = sdk_robot.ensure_client(RobotCommandClient.default_service_name)
    walk = RobotCommandBuilder.synchro_se2_trajectory_point_command(0.0, 0.0, 0.0, "nowhere")
    with pytest.raises(UnknownFrameError):
        command.robot_command(walk, end_time_secs=time.time() + 5)


def test_loopback_rejects_bad_arguments() -> None:
    from spotlight.errors import InvalidInputError

    with pytest.raises(InvalidInputError) as err:
        sim.SpotLoopback("test_rig")  # type: ignore[arg-type]
    assert err.value.argument == "world"
    with pytest.raises(InvalidInputError) as err:
        sim.SpotLoopback(sim.make_world("test_rig"), time_scale=0.0)
    assert err.value.argument == "time_scale"
    with pytest.raises(InvalidInputError) as err:
        _ = sim.SpotLoopback(sim.make_world("test_rig")).ca_cert  # not started
    assert err.value.argument == "ca_cert"


# -- end to end --------------------------------------------------------------------------------
def _in_plane_error(world: sim.World, element_id: str, point: np.ndarray) -> float:
    e = world.element(element_id)
    lat, ver, _ = orthonormal_basis(np.asarray(e.normal))
    d = min((np.asarray(b.center) - point for b in e.buttons), key=np.linalg.norm)
    return math.hypot(float(d @ lat), float(d @ ver))


@pytest.fixture(scope="module")
def cf_pipeline() -> Any:
    """The paper's CF pipeline, standing 0.75 m off for close-ups (docs/spot.md: arm reach)."""
    from spotlight.detect import YoloDetector
    from spotlight.eval._experiments import EXPERIMENTS
    from spotlight.pipeline import Pipeline, PipelineConfig

    config = EXPERIMENTS["CF"].config(PipelineConfig(stand_off=0.75))
    return Pipeline(config, YoloDetector.default(), sim.SimulatedVLM(sim.make_world("test_rig")))


@pytest.mark.parametrize("index", [0, 4])  # a push button, the rotary knob
def test_pipeline_operates_rig_switches_through_the_sdk(index: int, cf_pipeline: Any) -> None:
    from spotlight.eval._experiments import robot_placement

    world = sim.make_world("test_rig", seed=0)
    element = world.switches[index]
    before = [b.state for b in element.buttons]
    pipe = cf_pipeline
    with (
        sim.SpotLoopback(world, seed=100 + index, time_scale=50.0) as loop,
        spot_robot(loop) as spot,
    ):
        base, T_gaze = robot_placement(world, 1.5, 0.0)
        assert spot.move_base(base).ok and spot.move_camera(T_gaze).ok
        result = pipe.operate(spot, element.pose)
        contacts = loop.contacts
    assert result.success, result.reason
    assert [b.state for b in element.buttons] != before  # the simulated switch toggled
    hits = [
        c for c in contacts if c.element_id == element.element_id and c.status.value == "success"
    ]
    assert len(hits) == 1
    if hits[0].kind == "press":
        assert _in_plane_error(world, element.element_id, hits[0].point) < 0.005


def test_discover_wiring_through_the_sdk_learns_a_switch() -> None:
    from spotlight.explore import WiringConfig, discover_wiring

    world = sim.make_world("apartment", seed=0)
    graph = sim.initial_scene_graph(world, seed=0)
    switch = sorted({s for s, _ in world.wiring})[0]
    truth = {e for e in world.wiring if e[0] == switch}
    unwired = sorted({lp.lamp_id for lp in world.lamps} - {lamp for _, lamp in truth})[:1]
    lamps = sorted({lamp for _, lamp in truth}) + unwired  # its lamps and one it does not switch
    with sim.SpotLoopback(world, seed=0, time_scale=50.0) as loop, spot_robot(loop) as spot:
        report = discover_wiring(
            spot,
            graph,
            sim.SimulatedVLM(world),
            WiringConfig(progress=False),
            switch_ids=[switch],
            lamp_ids=lamps,
        )
        pressed = [c for c in loop.contacts if c.element_id == switch]
    assert report.edges == truth
    assert any(c.status.value == "success" for c in pressed)


def test_follow_trajectory_pulls_a_drawer_through_the_sdk() -> None:
    from spotlight.articulated import opening_trajectory
    from spotlight.robot.motion import stand_off_pose
    from spotlight.sim._articulation import true_articulation
    from spotlight.types import ElementPose

    world = sim.make_world("apartment", seed=0)
    drawer = world.drawers[0]
    handle = world.element(drawer.handle_id)
    art = true_articulation(world, drawer.drawer_id)  # the pull is the adapter's, not perception's
    at = ElementPose(np.asarray(handle.center), np.asarray(handle.normal))
    with sim.SpotLoopback(world, config=IDEAL, time_scale=50.0) as loop, spot_robot(loop) as spot:
        assert spot.move_base(stand_off_pose(at, distance=0.8, angle=0.0)).ok
        out = spot.follow_trajectory(opening_trajectory(art, include_grasp=True, distance=0.2))
        drags = [c for c in loop.contacts if c.kind == "drag"]
    assert out.ok, out.reason
    assert [c.element_id for c in drags] == [drawer.handle_id]
    assert world.drawer(drawer.drawer_id).extension == pytest.approx(0.2, abs=0.01)


def _wr1_for_tip(tip: np.ndarray, x_axis: np.ndarray) -> np.ndarray:
    from spotlight.robot.spot._plan import tool_pose_facing
    from spotlight.sim._spot_loopback_geometry import T_WR1_JAW_TIP

    out: np.ndarray = tool_pose_facing(tip, x_axis).matrix @ np.linalg.inv(T_WR1_JAW_TIP)
    return out


@pytest.mark.parametrize("into_wall", [True, False])
def test_a_press_stops_at_the_surface_and_a_press_into_air_feels_nothing(into_wall: bool) -> None:
    from spotlight.sim._spot_loopback_arm import plan_impedance

    world = sim.make_world("test_rig")
    button = world.switches[0].buttons[0]
    c, n = np.asarray(button.center), np.asarray(world.switches[0].normal)
    start_tip = c + 0.05 * n if into_wall else c + 0.6 * n
    end_tip = start_tip - 0.09 * n
    start, end = _wr1_for_tip(start_tip, -n), _wr1_for_tip(end_tip, -n)
    plan = plan_impedance(
        world, np.eye(4), start, [end], [end], slip=np.zeros(3), grasped="",
        stiffness=(200.0, 500.0, 500.0, 60.0, 60.0, 60.0), feed_forward=(8.0, 0, 0, 0, 0, 0),
        max_force=20.0,
    )  # fmt: skip
    if into_wall:
        assert plan.action == "press" and plan.blocked
        assert 8.0 < plan.wrench[0] <= 20.0  # spring stretch plus feed-forward, capped
        assert abs(float((plan.touch - c) @ n)) < 0.002  # stopped on the button's face
        assert plan.apply(world, sim.SimulatedRobotConfig()).status.value == "success"
    else:
        assert plan.action == "" and not plan.blocked
        assert not plan.wrench.any()
