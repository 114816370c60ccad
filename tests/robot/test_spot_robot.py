"""SpotRobot against scripted fake SDK clients: every outcome, the timeout path, SDK errors."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("bosdyn.client")

from bosdyn.api import robot_command_pb2
from bosdyn.client.exceptions import LeaseUseError, UnableToConnectToRobotError
from bosdyn.client.lease import NoSuchLease

from spotlight.articulated import (
    Articulation,
    ArticulationKind,
    ArticulationQuality,
    HandleAxis,
    opening_trajectory,
)
from spotlight.errors import InvalidInputError, RobotError, RobotFailure
from spotlight.geometry import Transform, look_at
from spotlight.robot import HAND_CAMERA, OutcomeStatus, Robot, SE2Pose, SupportsTrajectory
from spotlight.robot.spot import (
    SpotClients,
    SpotConfig,
    SpotRobot,
    build_plan_commands,
    plan_primitive,
)
from spotlight.robot.spot._sdk import transform_from_se3_proto
from spotlight.types import ElementPose, MotionPrimitive, MotionType

from .conftest import (
    FakeClock,
    FakeCommandClient,
    FakeImageClient,
    FakeStateClient,
    feedback,
    kinds,
    robot_state,
)
from .test_spot_images import color_response, depth_response

BODY = Transform.from_rt(np.eye(3), [0.3, 0.0, 0.5])  # body 0.7 m in front of the wall at x=1
WALL = ElementPose(center=[1.0, 0.0, 1.0], normal=[-1.0, 0.0, 0.0])
PUSH = MotionPrimitive(MotionType.TRANSLATION, WALL.normal, WALL.center, label="push")
TURN = MotionPrimitive(MotionType.ROTATION, WALL.normal, WALL.center, label="turn")
TOGGLE = MotionPrimitive(MotionType.ROTATION, [0.0, 1.0, 0.0], WALL.center, label="toggle")
PRESSING = 8.0  # measured force (N) of an impedance step pressing on something

MC = "arm_cartesian+gripper"
RUNNING = {
    "arm_cartesian": feedback("arm_cartesian", "STATUS_IN_PROGRESS"),
    MC: feedback(MC, "STATUS_IN_PROGRESS", gripper="STATUS_IN_PROGRESS"),
    "arm_impedance": feedback("arm_impedance", "STATUS_IN_PROGRESS", force=PRESSING),
    "gripper": feedback("gripper", "STATUS_IN_PROGRESS"),
    "stow": feedback("stow", "STATUS_IN_PROGRESS", gripper="STATUS_IN_PROGRESS"),
}
DONE = {
    "arm_cartesian": feedback("arm_cartesian", "STATUS_TRAJECTORY_COMPLETE"),
    MC: feedback(MC, "STATUS_TRAJECTORY_COMPLETE", gripper="STATUS_AT_GOAL"),
    "arm_impedance": feedback("arm_impedance", "STATUS_TRAJECTORY_COMPLETE", force=PRESSING),
    "gripper": feedback("gripper", "STATUS_AT_GOAL"),
    "grasp": feedback("gripper", "STATUS_APPLYING_FORCE"),
    "stow": feedback("stow", "STATUS_COMPLETE"),
}
PUSH_PARTS = [MC, "arm_impedance", "arm_cartesian"]
TURN_PARTS = [MC, "arm_impedance", "arm_cartesian"]
TOGGLE_PARTS = [MC, "arm_cartesian", "arm_impedance", "arm_cartesian"]


def _robot(
    scripts,
    *,
    clock: FakeClock,
    body: Transform = BODY,
    images=(),
    send_error=None,
    send_errors=None,
    holding=None,
    **cfg,
) -> tuple[SpotRobot, FakeCommandClient]:
    command = FakeCommandClient(scripts, send_error=send_error, send_errors=send_errors)
    clients = SpotClients(
        command=command,
        image=FakeImageClient(images),
        state=FakeStateClient(robot_state(body, holding=holding)),
    )
    robot = SpotRobot(
        SpotConfig(**cfg), clients, clock=clock, sleep=clock.sleep, wall_clock=lambda: 5000.0
    )
    return robot, command


def _ok_script(parts):
    return [[RUNNING[p.replace("grasp", "gripper")], DONE[p]] for p in parts]


def test_conforms_to_the_robot_protocol(clock: FakeClock) -> None:
    robot, _ = _robot([[DONE["gripper"]]], clock=clock)
    assert isinstance(robot, Robot)
    _: Robot = robot


def test_constructor_checks_types() -> None:
    clients = SpotClients(command=None, image=None, state=None)
    with pytest.raises(InvalidInputError) as err:
        SpotRobot({}, clients)  # type: ignore[arg-type]
    assert err.value.argument == "config"
    with pytest.raises(InvalidInputError) as err:
        SpotRobot(SpotConfig(), object())  # type: ignore[arg-type]
    assert err.value.argument == "clients"


# -- move_base --------------------------------------------------------------------------------
def test_move_base_success_waits_until_settled(clock: FakeClock) -> None:
    moving_at_goal = feedback("mobility", "STATUS_AT_GOAL", body="BODY_STATUS_MOVING")
    settled = feedback("mobility", "STATUS_AT_GOAL", body="BODY_STATUS_SETTLED")
    robot, cmd = _robot([[feedback("mobility"), moving_at_goal, settled]], clock=clock)
    out = robot.move_base(SE2Pose(1.0, 2.0, 0.5), timeout_s=30.0)
    assert out.status is OutcomeStatus.SUCCESS, out.reason
    assert cmd.polls == {1: 3}
    sent, end_time = cmd.sent[0]
    req = sent.synchronized_command.mobility_command.se2_trajectory_request
    assert req.se2_frame_name == "vision"
    assert req.trajectory.points[0].pose.position.x == 1.0
    assert end_time == pytest.approx(5000.0 + 30.0)  # the robot stops it at our deadline
    assert out.duration_s == pytest.approx(2 * robot.config.feedback_period_s)


def test_move_base_settle_not_required(clock: FakeClock) -> None:
    moving_at_goal = feedback("mobility", "STATUS_AT_GOAL", body="BODY_STATUS_MOVING")
    robot, cmd = _robot([[moving_at_goal]], clock=clock, base_require_settled=False)
    assert robot.move_base(SE2Pose(0, 0, 0)).ok
    assert cmd.polls == {1: 1}


@pytest.mark.parametrize(
    ("fb", "status", "words"),
    [
        (feedback("mobility", final="FINAL_GOAL_STATUS_BLOCKED"), OutcomeStatus.STALLED, "blocked"),
        (
            feedback("mobility", generic="STATUS_COMMAND_OVERRIDDEN"),
            OutcomeStatus.CANCELLED,
            "overridden",
        ),
        (
            feedback("mobility", generic="STATUS_COMMAND_TIMED_OUT"),
            OutcomeStatus.TIMEOUT,
            "end time",
        ),
    ],
    ids=["blocked", "overridden", "robot-timed-out"],
)
def test_move_base_failures(fb, status: OutcomeStatus, words: str, clock: FakeClock) -> None:
    robot, cmd = _robot([[feedback("mobility"), fb], [DONE["arm_cartesian"]]], clock=clock)
    out = robot.move_base(SE2Pose(1.0, 0.0, 0.0))
    assert out.status is status
    assert words in out.reason
    if status is OutcomeStatus.STALLED:  # the robot may resume when the path clears: stop it
        assert kinds(cmd.sent) == ["walk", "stop"]
        assert cmd.sent[1][0].synchronized_command.mobility_command.HasField("stop_request")


def test_move_base_asks_for_a_valid_locomotion_hint(clock: FakeClock) -> None:
    from bosdyn.api.spot import robot_command_pb2 as spot_pb2

    settled = feedback("mobility", "STATUS_AT_GOAL", body="BODY_STATUS_SETTLED")
    robot, cmd = _robot([[settled]], clock=clock)
    assert robot.move_base(SE2Pose(0.0, 0.0, 0.0)).ok
    params = spot_pb2.MobilityParams()
    cmd.sent[0][0].synchronized_command.mobility_command.params.Unpack(params)
    assert params.locomotion_hint == spot_pb2.HINT_AUTO != spot_pb2.HINT_UNKNOWN


def test_estopped_robot_raises_estopped_and_stops(clock: FakeClock) -> None:
    frozen = feedback("mobility", generic="STATUS_ROBOT_FROZEN")
    robot, cmd = _robot([[feedback("mobility"), frozen]], clock=clock)
    with pytest.raises(RobotError) as info:
        robot.move_base(SE2Pose(1.0, 0.0, 0.0))
    assert info.value.failure is RobotFailure.ESTOPPED


def test_move_base_never_finishing_times_out_and_stops(clock: FakeClock) -> None:
    robot, cmd = _robot([[feedback("mobility")], [feedback("mobility")]], clock=clock)
    t0 = clock.now
    out = robot.move_base(SE2Pose(1.0, 0.0, 0.0), timeout_s=3.0)
    assert out.status is OutcomeStatus.TIMEOUT
    assert "move_base" in out.reason
    assert clock.now - t0 == pytest.approx(3.0, abs=0.11)
    assert out.duration_s == pytest.approx(clock.now - t0)
    stop = cmd.sent[-1][0].synchronized_command
    assert stop.mobility_command.HasField("stop_request")


def test_move_base_rejects_bad_arguments(clock: FakeClock) -> None:
    robot, cmd = _robot([[feedback("mobility")]], clock=clock)
    with pytest.raises(InvalidInputError) as err:
        robot.move_base(SE2Pose(0, 0, 0), timeout_s=0.0)
    assert err.value.argument == "timeout_s"
    with pytest.raises(InvalidInputError) as err:
        robot.move_base((0, 0, 0))  # type: ignore[arg-type]
    assert err.value.argument == "pose"
    assert cmd.sent == []


# -- execute ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("primitive", "parts"),
    [(PUSH, PUSH_PARTS), (TURN, TURN_PARTS), (TOGGLE, TOGGLE_PARTS)],
    ids=["push", "turn", "toggle"],
)
def test_execute_complete(primitive, parts, clock: FakeClock) -> None:
    robot, cmd = _robot(_ok_script(parts), clock=clock)
    out = robot.execute(primitive, at=WALL, timeout_s=30.0)
    assert out.status is OutcomeStatus.SUCCESS, out.reason
    assert len(cmd.sent) == len(parts)
    assert all(n == 2 for n in cmd.polls.values())
    assert 0.0 < out.duration_s < 30.0


def _timed_script(robot: SpotRobot, primitive, done_of) -> list[list]:
    """Each command in progress for its own nominal duration, then done (a robot on time)."""
    steps = build_plan_commands(plan_primitive(primitive, WALL, robot.config), robot.config)
    period = robot.config.feedback_period_s
    out = []
    for st in steps:
        key = "+".join(st.parts)
        n = int(np.ceil(st.duration_s / period))
        out.append([RUNNING[key]] * n + [done_of(key)])
    return out


@pytest.mark.parametrize("primitive", [PUSH, TURN, TOGGLE], ids=["push", "turn", "toggle"])
def test_a_primitive_on_time_fits_the_pipeline_budget(primitive, clock: FakeClock) -> None:
    probe, _ = _robot([[]], clock=clock)
    robot, cmd = _robot(_timed_script(probe, primitive, DONE.get), clock=clock)
    t0 = clock.now
    out = robot.execute(primitive, at=WALL, timeout_s=15.0)  # Pipeline's default per motion
    assert out.status is OutcomeStatus.SUCCESS, out.reason
    nominal, budget = robot.plan_budget_s(plan_primitive(primitive, WALL, robot.config))
    assert nominal <= 15.0 < budget  # the blanket 15 s would have cut the slack-padded plan
    assert clock.now - t0 == pytest.approx(nominal, abs=0.5)


def test_claw_moves_are_timed_from_their_speed(clock: FakeClock) -> None:
    cfg = SpotConfig()
    assert cfg.gripper_duration_s == pytest.approx(1.5708 / 0.75)  # 2.09 s per open or close
    robot, cmd = _robot(_ok_script(PUSH_PARTS), clock=clock)
    assert robot.execute(PUSH, at=WALL).ok
    approach = cmd.sent[0][0].synchronized_command
    assert approach.HasField("gripper_command") and approach.arm_command.HasField(
        "arm_cartesian_command"
    )


def test_press_into_air_is_no_effect_and_backs_off_and_stows(clock: FakeClock) -> None:
    scripts = _ok_script(PUSH_PARTS)
    air = feedback("arm_impedance", "STATUS_TRAJECTORY_COMPLETE", force=0.2, tracking=0.03)
    scripts[1:] = [[feedback("arm_impedance", force=0.1, tracking=0.0), air]]
    scripts += [[DONE["arm_cartesian"]], [DONE["stow"]]]
    robot, cmd = _robot(scripts, clock=clock)
    out = robot.execute(PUSH, at=WALL)
    assert out.status is OutcomeStatus.NO_EFFECT, out.reason
    assert "press" in out.reason
    assert kinds(cmd.sent) == ["move+claw", "impedance", "move", "stow"]


def test_press_stalled_against_the_surface_counts_as_pressed(clock: FakeClock) -> None:
    scripts = _ok_script(PUSH_PARTS)
    stalled = feedback("arm_impedance", "STATUS_TRAJECTORY_STALLED", force=7.5, tracking=-0.04)
    scripts[1] = [RUNNING["arm_impedance"], stalled]
    robot, cmd = _robot(scripts, clock=clock)
    assert robot.execute(PUSH, at=WALL).ok
    assert kinds(cmd.sent) == ["move+claw", "impedance", "move"]  # no stop: the press held


def test_press_held_short_by_the_surface_counts_without_force(clock: FakeClock) -> None:
    scripts = _ok_script(PUSH_PARTS)
    short = feedback("arm_impedance", "STATUS_TRAJECTORY_STALLED", force=0.0, tracking=-0.03)
    scripts[1] = [short]
    robot, _ = _robot(scripts, clock=clock)
    assert robot.execute(PUSH, at=WALL).ok


def test_turn_that_loses_the_knob_is_contact_lost(clock: FakeClock) -> None:
    scripts = _ok_script(TURN_PARTS)
    gone = feedback("arm_impedance", "STATUS_TRAJECTORY_COMPLETE", force=0.0, tracking=0.0)
    scripts[1:] = [[RUNNING["arm_impedance"], RUNNING["arm_impedance"], gone]]
    scripts += [[DONE["arm_cartesian"]], [DONE["stow"]]]
    robot, cmd = _robot(scripts, clock=clock)
    out = robot.execute(TURN, at=WALL)
    assert out.status is OutcomeStatus.CONTACT_LOST, out.reason
    assert kinds(cmd.sent)[-2:] == ["move", "stow"]


def test_turn_that_never_touches_is_no_effect(clock: FakeClock) -> None:
    scripts = _ok_script(TURN_PARTS)
    scripts[1:] = [[feedback("arm_impedance", "STATUS_TRAJECTORY_COMPLETE", force=0.0)]]
    scripts += [[DONE["arm_cartesian"]], [DONE["stow"]]]
    robot, _ = _robot(scripts, clock=clock)
    assert robot.execute(TURN, at=WALL).status is OutcomeStatus.NO_EFFECT


def test_approach_cancelled_stops_stows_and_does_not_back_off(clock: FakeClock) -> None:
    scripts = _ok_script(PUSH_PARTS)
    scripts[0] = [RUNNING[MC], feedback(MC, "STATUS_TRAJECTORY_CANCELLED")]
    scripts[1:] = [[DONE["arm_cartesian"]], [DONE["stow"]]]
    robot, cmd = _robot(scripts, clock=clock)
    out = robot.execute(PUSH, at=WALL)
    assert out.status is OutcomeStatus.CANCELLED
    assert "approach" in out.reason
    assert kinds(cmd.sent) == ["move+claw", "stop", "stow"]


def test_turn_impedance_cancelled_backs_off_and_stows(clock: FakeClock) -> None:
    scripts = _ok_script(TURN_PARTS)
    scripts[1] = [feedback("arm_impedance", "STATUS_TRAJECTORY_CANCELLED", force=PRESSING)]
    scripts[2:] = [[DONE["arm_cartesian"]], [DONE["arm_cartesian"]], [DONE["stow"]]]
    robot, cmd = _robot(scripts, clock=clock)
    out = robot.execute(TURN, at=WALL)
    assert out.status is OutcomeStatus.CANCELLED
    assert "backed off" in out.reason and "stowed" in out.reason
    assert kinds(cmd.sent) == ["move+claw", "impedance", "stop", "move", "stow"]


def test_feedback_that_never_completes_times_out_stops_and_stows(clock: FakeClock) -> None:
    scripts = [[RUNNING[MC]], [DONE["arm_cartesian"]], [DONE["stow"]]]
    robot, cmd = _robot(scripts, clock=clock)
    t0 = clock.now
    out = robot.execute(PUSH, at=WALL, timeout_s=15.0)
    assert out.status is OutcomeStatus.TIMEOUT
    assert "approach" in out.reason
    cfg = robot.config
    step_budget = max(cfg.arm_move_duration_s, cfg.gripper_duration_s) + cfg.feedback_slack_s
    # The approach's own budget ran out (not the call's 15 s); then a stop and the stow.
    assert clock.now - t0 == pytest.approx(step_budget, abs=0.25)
    assert kinds(cmd.sent) == ["move+claw", "stop", "stow"]


def test_a_plan_longer_than_the_timeout_does_not_start(clock: FakeClock) -> None:
    robot, cmd = _robot(_ok_script(PUSH_PARTS), clock=clock)
    out = robot.execute(PUSH, at=WALL, timeout_s=5.0)
    assert out.status is OutcomeStatus.TIMEOUT
    assert "not started" in out.reason
    assert cmd.sent == []


def test_unreachable_primitive_moves_nothing(clock: FakeClock) -> None:
    far_body = Transform.from_rt(np.eye(3), [-2.0, 0.0, 0.5])
    robot, cmd = _robot(_ok_script(PUSH_PARTS), clock=clock, body=far_body)
    out = robot.execute(PUSH, at=WALL)
    assert out.status is OutcomeStatus.UNREACHABLE
    assert "reach" in out.reason
    assert cmd.sent == []


def test_a_translation_along_the_surface_is_failed_without_moving(clock: FakeClock) -> None:
    robot, cmd = _robot(_ok_script(PUSH_PARTS), clock=clock)
    slide = MotionPrimitive(MotionType.TRANSLATION, [0.0, 1.0, 0.0], WALL.center)
    out = robot.execute(slide, at=WALL)
    assert out.status is OutcomeStatus.FAILED
    assert cmd.sent == []


def test_arm_commands_carry_body_assist_and_the_jaw_tip_tool(clock: FakeClock) -> None:
    from bosdyn.api.spot import robot_command_pb2 as spot_pb2

    robot, cmd = _robot(_ok_script(PUSH_PARTS), clock=clock)
    assert robot.execute(PUSH, at=WALL).ok
    for sent, end_time in cmd.sent:
        sc = sent.synchronized_command
        assert sc.mobility_command.HasField("stand_request")
        params = spot_pb2.MobilityParams()
        sc.mobility_command.params.Unpack(params)
        assist = params.body_control.body_assist_for_manipulation
        assert assist.enable_hip_height_assist and assist.enable_body_yaw_assist
        assert params.locomotion_hint == spot_pb2.HINT_AUTO
        assert end_time is None  # the robot applies end times to mobility/velocity only
    press = cmd.sent[1][0].synchronized_command.arm_command.arm_impedance_command
    tool = press.wrist_tform_tool.position
    assert (tool.x, tool.y, tool.z) == pytest.approx((0.23589, 0.0, -0.03943))
    approach = cmd.sent[0][0].synchronized_command.arm_command.arm_cartesian_command
    assert approach.max_pos_tracking_error.value == pytest.approx(0.05)


# -- bad input: refused, lease, e-stop, SDK errors ---------------------------------------------
def test_a_refused_command_raises_refused_after_stopping_and_stowing(clock: FakeClock) -> None:
    from bosdyn.client.robot_command import UnknownFrameError

    response = robot_command_pb2.RobotCommandResponse()
    response.status = robot_command_pb2.RobotCommandResponse.STATUS_UNKNOWN_FRAME
    scripts = [_ok_script(PUSH_PARTS)[0], [DONE["arm_cartesian"]], [DONE["stow"]]]  # 2: the stop
    refused = UnknownFrameError(response, "unknown frame 'vision'")
    robot, cmd = _robot(scripts, clock=clock, send_errors={2: refused})
    with pytest.raises(RobotError) as info:
        robot.execute(PUSH, at=WALL)
    assert info.value.failure is RobotFailure.REFUSED
    assert isinstance(info.value.__cause__, UnknownFrameError)
    assert kinds(cmd.sent) == ["move+claw", "stop", "stow"]


def test_lost_connection_raises_robot_error_with_the_sdk_message(clock: FakeClock) -> None:
    lost = UnableToConnectToRobotError(None, "robot at 10.0.0.3 unreachable")
    robot, _ = _robot([[feedback("mobility"), lost]], clock=clock)
    with pytest.raises(RobotError) as info:
        robot.move_base(SE2Pose(1.0, 0.0, 0.0))
    assert info.value.failure is RobotFailure.SDK
    assert isinstance(info.value.__cause__, UnableToConnectToRobotError)


def test_a_lease_taken_by_another_client_raises_lease(clock: FakeClock) -> None:
    response = robot_command_pb2.RobotCommandResponse()
    response.header.error.message = "lease is older than the current lease"
    robot, _ = _robot([[DONE["gripper"]]], clock=clock, send_error=LeaseUseError(response, None))
    with pytest.raises(RobotError) as info:
        robot.execute(PUSH, at=WALL)
    assert info.value.failure is RobotFailure.LEASE
    assert isinstance(info.value.__cause__, LeaseUseError)
    robot2, _ = _robot([[DONE["gripper"]]], clock=clock, send_error=NoSuchLease("arm"))
    with pytest.raises(RobotError) as info:
        robot2.stow()
    assert info.value.failure is RobotFailure.LEASE
    assert isinstance(info.value.__cause__, NoSuchLease)


def test_an_estop_mid_primitive_raises_estopped(clock: FakeClock) -> None:
    scripts = _ok_script(PUSH_PARTS)
    scripts[1] = [
        RUNNING["arm_impedance"],
        feedback("arm_impedance", generic="STATUS_ROBOT_FROZEN"),
    ]
    scripts += [[DONE["stow"]]]
    robot, cmd = _robot(scripts, clock=clock)
    with pytest.raises(RobotError) as info:
        robot.execute(PUSH, at=WALL)
    assert info.value.failure is RobotFailure.ESTOPPED
    assert kinds(cmd.sent)[-2:] == ["stop", "stow"]


def test_a_powered_off_robot_raises_estopped(clock: FakeClock) -> None:
    from bosdyn.client.robot_command import NotPoweredOnError

    response = robot_command_pb2.RobotCommandResponse()
    robot, _ = _robot(
        [[DONE["stow"]]], clock=clock, send_error=NotPoweredOnError(response, "motors off")
    )
    with pytest.raises(RobotError) as info:
        robot.stow()
    assert info.value.failure is RobotFailure.ESTOPPED


def test_state_client_error_is_wrapped(clock: FakeClock) -> None:
    class Broken:
        def get_robot_state(self):
            raise UnableToConnectToRobotError(None, "state service down")

    clients = SpotClients(
        command=FakeCommandClient([[]]), image=FakeImageClient([]), state=Broken()
    )
    robot = SpotRobot(SpotConfig(), clients, clock=clock, sleep=clock.sleep)
    with pytest.raises(RobotError) as info:
        robot.execute(PUSH, at=WALL)
    assert info.value.failure is RobotFailure.SDK
    assert isinstance(info.value.__cause__, UnableToConnectToRobotError)


# -- stow -------------------------------------------------------------------------------------
def test_stow_waits_for_arm_and_gripper(clock: FakeClock) -> None:
    script = [
        feedback("stow", "STATUS_IN_PROGRESS", gripper="STATUS_IN_PROGRESS"),
        feedback("stow", "STATUS_COMPLETE", gripper="STATUS_IN_PROGRESS"),
        feedback("stow", "STATUS_COMPLETE", gripper="STATUS_APPLYING_FORCE"),
    ]
    robot, cmd = _robot([script], clock=clock)
    assert robot.stow().ok
    assert cmd.polls == {1: 3}
    stalled, _ = _robot(
        [[feedback("stow", "STATUS_STALLED_HOLDING_ITEM")], [DONE["stow"]]], clock=clock
    )
    out = stalled.stow()
    assert out.status is OutcomeStatus.STALLED
    assert "arm_named" in out.reason


# -- capture and move_camera ------------------------------------------------------------------
def _images():
    rgb = np.full((48, 64, 3), 128, np.uint8)
    depth = np.full((48, 64), 1000, np.uint16)
    return [color_response(rgb), depth_response(depth)]


def test_capture_uses_the_shared_camera_vocabulary(clock: FakeClock) -> None:
    robot, _ = _robot([[]], clock=clock, images=_images())
    frame = robot.capture(HAND_CAMERA)
    assert frame.shape == (48, 64)
    assert float(frame.depth.mean()) == pytest.approx(1.0)
    reqs = robot.clients.image.requests[0]
    assert [r.image_source_name for r in reqs] == [
        "hand_color_image",
        "hand_depth_in_hand_color_frame",
    ]
    for bad in ("hand", "nose"):
        with pytest.raises(InvalidInputError) as err:
            robot.capture(bad)
        assert err.value.argument == "camera"
        assert HAND_CAMERA in str(err.value)  # the available names are listed
    with pytest.raises(RobotError) as info:
        robot.capture("frontleft")  # no response for that source
    assert info.value.failure is RobotFailure.NO_RESPONSE


def test_move_camera_composes_hand_to_camera_from_state_and_image(clock: FakeClock) -> None:
    robot, cmd = _robot(
        [[RUNNING["arm_cartesian"], DONE["arm_cartesian"]]], clock=clock, images=_images()
    )
    target = look_at([0.7, 0.0, 1.0], [1.0, 0.0, 1.0])
    out = robot.move_camera(target)  # no capture yet: reads one image and the state
    assert out.ok, out.reason
    req = cmd.sent[0][0].synchronized_command.arm_command.arm_cartesian_command
    T_world_hand = transform_from_se3_proto(req.pose_trajectory_in_task.points[0].pose)
    tool = req.wrist_tform_tool.position
    assert (tool.x, tool.y, tool.z) == pytest.approx((0.19557, 0.0, 0.0))  # the hand frame
    from .test_spot_images import T_HAND_SENSOR

    np.testing.assert_allclose((T_world_hand @ T_HAND_SENSOR).matrix, target.matrix, atol=1e-9)
    far = look_at([3.0, 0.0, 1.0], [4.0, 0.0, 1.0])
    out = robot.move_camera(far)
    assert out.status is OutcomeStatus.UNREACHABLE
    assert len(cmd.sent) == 1


def test_clients_from_robot() -> None:
    class FakeSdkRobot:
        def __init__(self) -> None:
            self.asked: list[str] = []

        def ensure_client(self, name: str) -> str:
            self.asked.append(name)
            return f"client:{name}"

    r = FakeSdkRobot()
    clients = SpotClients.from_robot(r)
    assert r.asked == ["robot-command", "image", "robot-state"]
    assert clients.command == "client:robot-command"


# -- follow_trajectory and pulls ---------------------------------------------------------------
HANDLE = ElementPose(center=[1.0, 0.2, 1.0], normal=[-1.0, 0.0, 0.0])
DRAG_PARTS = [MC, "arm_cartesian", "grasp", "arm_impedance", "gripper", "arm_cartesian"]


def _door_path() -> list[Transform]:
    # a door hinged at (1, -0.6) about +z, opening towards the robot: 30° in 3 steps
    door = Articulation(
        ArticulationKind.DOOR,
        MotionPrimitive(MotionType.ROTATION, [0.0, 0.0, 1.0], [1.0, -0.6, 1.0]),
        np.asarray(HANDLE.center),
        np.asarray(HANDLE.normal),
        0.8,
        1,
        HandleAxis(np.array([0.0, 0.0, 1.0]), 0.13, 0.02, False),
        0.0,
        ArticulationQuality(1.0, 0, 0, 0.0),
    )
    return opening_trajectory(door, angle=np.radians(30), steps=3, include_grasp=True)


def test_follow_trajectory_grasps_and_drags_along_the_waypoints(clock: FakeClock) -> None:
    robot, cmd = _robot(_ok_script(DRAG_PARTS), clock=clock, holding=True)
    assert isinstance(robot, SupportsTrajectory)
    path = _door_path()
    out = robot.follow_trajectory(path, timeout_s=60.0)
    assert out.status is OutcomeStatus.SUCCESS, out.reason
    assert kinds(cmd.sent) == ["move+claw", "move", "claw", "impedance", "claw", "move"]
    sync = [c.synchronized_command for c, _ in cmd.sent]
    claw = [
        sync[k].gripper_command.claw_gripper_command.trajectory.points[0].point for k in (0, 2, 4)
    ]
    assert claw[0] < -1.5 and claw[1] == 0.0 and claw[2] < -1.5  # open, grasp, release
    reach = sync[1].arm_command.arm_cartesian_command
    assert reach.wrist_tform_tool.position.x == pytest.approx(0.19557)  # grasp between the jaws
    pose = reach.pose_trajectory_in_task.points[0].pose
    np.testing.assert_allclose(transform_from_se3_proto(pose).matrix, path[0].matrix, atol=1e-9)
    drag = sync[3].arm_command.arm_impedance_command
    points = drag.task_tform_desired_tool.points
    assert len(points) == len(path) - 1
    for point, T in zip(points, path[1:], strict=True):
        np.testing.assert_allclose(transform_from_se3_proto(point.pose).matrix, T.matrix, atol=1e-9)
    seconds = [p.time_since_reference.seconds + p.time_since_reference.nanos * 1e-9 for p in points]
    step = np.linalg.norm(path[1].translation - path[0].translation)
    np.testing.assert_allclose(seconds[0], step / robot.config.trajectory_speed_mps, rtol=1e-6)
    assert seconds == sorted(seconds)


def test_a_grasp_that_closes_on_nothing_is_contact_lost(clock: FakeClock) -> None:
    scripts = _ok_script(DRAG_PARTS)
    scripts[2] = [feedback("gripper", "STATUS_AT_GOAL")]  # fully closed: nothing in the jaws
    scripts[3:] = [[DONE["gripper"]], [DONE["arm_cartesian"]], [DONE["stow"]]]
    robot, cmd = _robot(scripts, clock=clock, holding=False)
    out = robot.follow_trajectory(_door_path())
    assert out.status is OutcomeStatus.CONTACT_LOST, out.reason
    assert "grasp" in out.reason
    assert kinds(cmd.sent) == ["move+claw", "move", "claw", "claw", "move", "stow"]


def test_a_handle_lost_during_the_pull_is_contact_lost(clock: FakeClock) -> None:
    scripts = _ok_script(DRAG_PARTS)
    scripts[4:] = [[DONE["gripper"]], [DONE["arm_cartesian"]], [DONE["stow"]]]
    robot, _ = _robot(scripts, clock=clock, holding=False)
    out = robot.follow_trajectory(_door_path())
    assert out.status is OutcomeStatus.CONTACT_LOST, out.reason
    assert "drag" in out.reason


def test_follow_trajectory_out_of_reach_moves_nothing(clock: FakeClock) -> None:
    far_body = Transform.from_rt(np.eye(3), [-2.0, 0.0, 0.5])
    robot, cmd = _robot(_ok_script(DRAG_PARTS), clock=clock, body=far_body)
    out = robot.follow_trajectory(_door_path())
    assert out.status is OutcomeStatus.UNREACHABLE
    assert cmd.sent == []


def test_follow_trajectory_drag_stalled_releases_backs_off_and_stows(clock: FakeClock) -> None:
    scripts = _ok_script(DRAG_PARTS)
    scripts[3] = [feedback("arm_impedance", "STATUS_TRAJECTORY_STALLED")]
    scripts[4:] = [[DONE["arm_cartesian"]], [DONE["gripper"]], [DONE["arm_cartesian"]]]
    scripts.append([DONE["stow"]])  # slots: stop, release, back-off, stow
    robot, cmd = _robot(scripts, clock=clock, holding=True)
    out = robot.follow_trajectory(_door_path())
    assert out.status is OutcomeStatus.STALLED
    assert "drag" in out.reason and "backed off" in out.reason
    assert kinds(cmd.sent) == [
        "move+claw",
        "move",
        "claw",
        "impedance",
        "stop",
        "claw",
        "move",
        "stow",
    ]


def test_follow_trajectory_needs_two_waypoints(clock: FakeClock) -> None:
    robot, cmd = _robot(_ok_script(DRAG_PARTS), clock=clock)
    with pytest.raises(InvalidInputError) as info:
        robot.follow_trajectory(_door_path()[:1])
    assert info.value.argument == "waypoints"
    assert cmd.sent == []


@pytest.mark.parametrize(
    ("primitive", "moved"),
    [
        (MotionPrimitive(MotionType.TRANSLATION, -HANDLE.normal, HANDLE.center), "line"),
        (MotionPrimitive(MotionType.ROTATION, [0.0, 0.0, 1.0], [1.0, -0.6, 1.0]), "arc"),
    ],
    ids=["drawer-pull", "door-swing"],
)
def test_execute_pulls_drawers_and_swings_doors(primitive, moved, clock: FakeClock) -> None:
    robot, cmd = _robot(_ok_script(DRAG_PARTS), clock=clock, holding=True)
    out = robot.execute(primitive, at=HANDLE, timeout_s=30.0)
    assert out.status is OutcomeStatus.SUCCESS, out.reason
    drag = cmd.sent[3][0].synchronized_command.arm_command.arm_impedance_command
    ends = [
        transform_from_se3_proto(p.pose).translation for p in drag.task_tform_desired_tool.points
    ]
    cfg = robot.config
    if moved == "line":  # along +normal (towards the robot), pull_distance_m in total
        np.testing.assert_allclose(
            ends[-1] - HANDLE.center, cfg.pull_distance_m * HANDLE.normal, atol=1e-9
        )
    else:  # on the circle about the hinge, pull_angle_deg round
        hinge = np.array([1.0, -0.6])
        radii = [np.linalg.norm(e[:2] - hinge) for e in ends]
        np.testing.assert_allclose(radii, 0.8, atol=1e-9)
        a0 = np.arctan2(*(HANDLE.center[:2] - hinge)[::-1])
        a1 = np.arctan2(*(ends[-1][:2] - hinge)[::-1])
        assert np.degrees(a1 - a0) == pytest.approx(cfg.pull_angle_deg)
