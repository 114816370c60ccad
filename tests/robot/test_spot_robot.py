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
from spotlight.robot import OutcomeStatus, Robot, SE2Pose, SupportsTrajectory
from spotlight.robot.spot import SpotClients, SpotConfig, SpotRobot
from spotlight.robot.spot._sdk import transform_from_se3_proto
from spotlight.types import ElementPose, MotionPrimitive, MotionType

from .conftest import (
    FakeClock,
    FakeCommandClient,
    FakeImageClient,
    FakeStateClient,
    feedback,
    robot_state,
)
from .test_spot_images import color_response, depth_response

BODY = Transform.from_rt(np.eye(3), [0.3, 0.0, 0.5])  # body 0.7 m in front of the wall at x=1
WALL = ElementPose(center=[1.0, 0.0, 1.0], normal=[-1.0, 0.0, 0.0])
PUSH = MotionPrimitive(MotionType.TRANSLATION, WALL.normal, WALL.center, label="push")
TURN = MotionPrimitive(MotionType.ROTATION, WALL.normal, WALL.center, label="turn")
TOGGLE = MotionPrimitive(MotionType.ROTATION, [0.0, 1.0, 0.0], WALL.center, label="toggle")

RUNNING = {
    "arm_cartesian": feedback("arm_cartesian", "STATUS_IN_PROGRESS"),
    "arm_impedance": feedback("arm_impedance", "STATUS_IN_PROGRESS"),
    "gripper": feedback("gripper", "STATUS_IN_PROGRESS"),
}
DONE = {
    "arm_cartesian": feedback("arm_cartesian", "STATUS_TRAJECTORY_COMPLETE"),
    "arm_impedance": feedback("arm_impedance", "STATUS_TRAJECTORY_COMPLETE"),
    "gripper": feedback("gripper", "STATUS_AT_GOAL"),
}
PUSH_PARTS = ["gripper", "arm_cartesian", "arm_impedance", "arm_cartesian"]
TURN_PARTS = ["arm_cartesian", "gripper", "arm_impedance", "gripper", "arm_cartesian"]


def _robot(
    scripts, *, clock: FakeClock, body: Transform = BODY, images=(), send_error=None, **cfg
) -> tuple[SpotRobot, FakeCommandClient]:
    command = FakeCommandClient(scripts, send_error=send_error)
    clients = SpotClients(
        command=command, image=FakeImageClient(images), state=FakeStateClient(robot_state(body))
    )
    robot = SpotRobot(
        SpotConfig(**cfg), clients, clock=clock, sleep=clock.sleep, wall_clock=lambda: 5000.0
    )
    return robot, command


def _ok_script(parts):
    return [[RUNNING[p], RUNNING[p], DONE[p]] for p in parts]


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
        (feedback("mobility", generic="STATUS_ROBOT_FROZEN"), OutcomeStatus.FAILED, "frozen"),
    ],
    ids=["blocked", "overridden", "robot-timed-out", "frozen"],
)
def test_move_base_failures(fb, status: OutcomeStatus, words: str, clock: FakeClock) -> None:
    robot, _ = _robot([[feedback("mobility"), fb]], clock=clock)
    out = robot.move_base(SE2Pose(1.0, 0.0, 0.0))
    assert out.status is status
    assert words in out.reason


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
    [
        (PUSH, PUSH_PARTS),
        (TURN, TURN_PARTS),
        (TOGGLE, ["gripper"] + ["arm_cartesian"] * 2 + ["arm_impedance", "arm_cartesian"]),
    ],
    ids=["push", "turn", "toggle"],
)
def test_execute_complete(primitive, parts, clock: FakeClock) -> None:
    robot, cmd = _robot(_ok_script(parts), clock=clock)
    out = robot.execute(primitive, at=WALL, timeout_s=30.0)
    assert out.status is OutcomeStatus.SUCCESS, out.reason
    assert len(cmd.sent) == len(parts)
    assert all(n == 3 for n in cmd.polls.values())
    assert 0.0 < out.duration_s < 30.0


def test_push_stalled_press_counts_as_contact(clock: FakeClock) -> None:
    scripts = _ok_script(PUSH_PARTS)
    scripts[2] = [RUNNING["arm_impedance"], feedback("arm_impedance", "STATUS_TRAJECTORY_STALLED")]
    robot, cmd = _robot(scripts, clock=clock)
    assert robot.execute(PUSH, at=WALL).ok
    assert len(cmd.sent) == 4


def test_push_stalled_press_fails_when_configured_and_backs_off(clock: FakeClock) -> None:
    scripts = _ok_script(PUSH_PARTS)
    scripts[2] = [feedback("arm_impedance", "STATUS_TRAJECTORY_STALLED")]
    scripts.append([DONE["arm_cartesian"]])  # the back-off move
    robot, cmd = _robot(scripts, clock=clock, press_stall_is_contact=False)
    out = robot.execute(PUSH, at=WALL)
    assert out.status is OutcomeStatus.STALLED
    assert "press" in out.reason
    assert "backed off" in out.reason
    back = cmd.sent[3][0].synchronized_command.arm_command.arm_cartesian_command
    T = transform_from_se3_proto(back.pose_trajectory_in_task.points[0].pose)
    np.testing.assert_allclose(T.translation, [0.9, 0.0, 1.0], atol=1e-9)  # the retreat pose


def test_approach_cancelled_does_not_back_off(clock: FakeClock) -> None:
    scripts = _ok_script(PUSH_PARTS)
    scripts[1] = [
        RUNNING["arm_cartesian"],
        feedback("arm_cartesian", "STATUS_TRAJECTORY_CANCELLED"),
    ]
    robot, cmd = _robot(scripts, clock=clock)
    out = robot.execute(PUSH, at=WALL)
    assert out.status is OutcomeStatus.CANCELLED
    assert "approach" in out.reason
    assert len(cmd.sent) == 2


def test_turn_cancelled_releases_and_backs_off(clock: FakeClock) -> None:
    scripts = _ok_script(TURN_PARTS)
    scripts[2] = [feedback("arm_impedance", "STATUS_TRAJECTORY_CANCELLED")]
    scripts[3] = [DONE["gripper"]]  # release
    scripts[4] = [DONE["arm_cartesian"]]  # back-off
    robot, cmd = _robot(scripts, clock=clock)
    out = robot.execute(TURN, at=WALL)
    assert out.status is OutcomeStatus.CANCELLED
    release = cmd.sent[3][0].synchronized_command.gripper_command.claw_gripper_command
    assert release.trajectory.points[0].point < -1.5  # fully open
    assert cmd.sent[4][0].synchronized_command.arm_command.HasField("arm_cartesian_command")


def test_execute_never_finishing_times_out(clock: FakeClock) -> None:
    scripts = [[DONE["gripper"]], [RUNNING["arm_cartesian"]], [DONE["arm_cartesian"]]]
    robot, cmd = _robot(scripts, clock=clock)
    t0 = clock.now
    out = robot.execute(PUSH, at=WALL, timeout_s=15.0)
    assert out.status is OutcomeStatus.TIMEOUT
    assert "approach" in out.reason
    cfg = robot.config
    # The approach step's own budget (duration + slack) ran out before the overall timeout.
    assert clock.now - t0 == pytest.approx(cfg.arm_move_duration_s + cfg.feedback_slack_s, abs=0.11)
    assert cmd.sent[2][0].synchronized_command.arm_command.HasField("arm_stop_command")


def test_execute_overall_timeout(clock: FakeClock) -> None:
    scripts = [
        [RUNNING["gripper"], RUNNING["gripper"], DONE["gripper"]],
        [RUNNING["arm_cartesian"]],
    ]
    robot, _cmd = _robot(scripts, clock=clock)
    t0 = clock.now
    out = robot.execute(PUSH, at=WALL, timeout_s=1.0)
    assert out.status is OutcomeStatus.TIMEOUT
    assert clock.now - t0 <= 1.0 + 0.11


def test_unreachable_primitive_moves_nothing(clock: FakeClock) -> None:
    far_body = Transform.from_rt(np.eye(3), [-2.0, 0.0, 0.5])
    robot, cmd = _robot(_ok_script(PUSH_PARTS), clock=clock, body=far_body)
    out = robot.execute(PUSH, at=WALL)
    assert out.status is OutcomeStatus.UNREACHABLE
    assert "reach" in out.reason
    assert cmd.sent == []


def test_pull_is_reported_failed_without_moving(clock: FakeClock) -> None:
    robot, cmd = _robot(_ok_script(PUSH_PARTS), clock=clock)
    pull = MotionPrimitive(MotionType.TRANSLATION, -WALL.normal, WALL.center)
    out = robot.execute(pull, at=WALL)
    assert out.status is OutcomeStatus.FAILED
    assert "pull" in out.reason
    assert cmd.sent == []


# -- SDK errors -------------------------------------------------------------------------------
def test_lost_connection_raises_robot_error_with_the_sdk_message(clock: FakeClock) -> None:
    lost = UnableToConnectToRobotError(None, "robot at 10.0.0.3 unreachable")
    robot, _ = _robot([[feedback("mobility"), lost]], clock=clock)
    with pytest.raises(RobotError) as info:
        robot.move_base(SE2Pose(1.0, 0.0, 0.0))
    assert info.value.failure is RobotFailure.SDK
    assert isinstance(info.value.__cause__, UnableToConnectToRobotError)


def test_lost_lease_raises_robot_error(clock: FakeClock) -> None:
    response = robot_command_pb2.RobotCommandResponse()
    response.header.error.message = "lease is older than the current lease"
    robot, _ = _robot([[DONE["gripper"]]], clock=clock, send_error=LeaseUseError(response, None))
    with pytest.raises(RobotError) as info:
        robot.execute(PUSH, at=WALL)
    assert info.value.failure is RobotFailure.SDK
    assert isinstance(info.value.__cause__, LeaseUseError)
    robot2, _ = _robot([[DONE["gripper"]]], clock=clock, send_error=NoSuchLease("arm"))
    with pytest.raises(RobotError) as info:
        robot2.stow()
    assert info.value.failure is RobotFailure.SDK
    assert isinstance(info.value.__cause__, NoSuchLease)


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
    stalled, _ = _robot([[feedback("stow", "STATUS_STALLED_HOLDING_ITEM")]], clock=clock)
    out = stalled.stow()
    assert out.status is OutcomeStatus.STALLED
    assert "arm_named" in out.reason


# -- capture and move_camera ------------------------------------------------------------------
def _images():
    rgb = np.full((48, 64, 3), 128, np.uint8)
    depth = np.full((48, 64), 1000, np.uint16)
    return [color_response(rgb), depth_response(depth)]


def test_capture_hand(clock: FakeClock) -> None:
    robot, _ = _robot([[]], clock=clock, images=_images())
    frame = robot.capture("hand")
    assert frame.shape == (48, 64)
    assert float(frame.depth.mean()) == pytest.approx(1.0)
    reqs = robot.clients.image.requests[0]
    assert [r.image_source_name for r in reqs] == [
        "hand_color_image",
        "hand_depth_in_hand_color_frame",
    ]
    with pytest.raises(InvalidInputError) as bad:
        robot.capture("nose")
    assert bad.value.argument == "camera"
    with pytest.raises(RobotError) as info:
        robot.capture("frontleft")  # no response for that source
    assert info.value.failure is RobotFailure.NO_RESPONSE


def test_move_camera(clock: FakeClock) -> None:
    robot, cmd = _robot(
        [[RUNNING["arm_cartesian"], DONE["arm_cartesian"]]], clock=clock, images=_images()
    )
    target = look_at([0.7, 0.0, 1.0], [1.0, 0.0, 1.0])
    out = robot.move_camera(target)
    assert out.ok, out.reason
    req = cmd.sent[0][0].synchronized_command.arm_command.arm_cartesian_command
    T_world_hand = transform_from_se3_proto(req.pose_trajectory_in_task.points[0].pose)
    from .test_spot_images import T_HAND_SENSOR

    np.testing.assert_allclose((T_world_hand @ T_HAND_SENSOR).matrix, target.matrix, atol=1e-9)
    # Out of reach: nothing is sent.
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


# -- follow_trajectory ------------------------------------------------------------------------
HANDLE = ElementPose(center=[1.0, 0.2, 1.0], normal=[-1.0, 0.0, 0.0])
DRAG_PARTS = [
    "gripper",
    "arm_cartesian",
    "arm_cartesian",
    "gripper",
    "arm_impedance",
    "gripper",
    "arm_cartesian",
]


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
    robot, cmd = _robot(_ok_script(DRAG_PARTS), clock=clock)
    assert isinstance(robot, SupportsTrajectory)
    path = _door_path()
    out = robot.follow_trajectory(path, timeout_s=60.0)
    assert out.status is OutcomeStatus.SUCCESS, out.reason
    assert len(cmd.sent) == len(DRAG_PARTS)
    sync = [c.synchronized_command for c, _ in cmd.sent]
    claw = [
        sync[k].gripper_command.claw_gripper_command.trajectory.points[0].point for k in (0, 3, 5)
    ]
    assert claw[0] < -1.5 and claw[1] == 0.0 and claw[2] < -1.5  # open, grasp, release
    reach = sync[2].arm_command.arm_cartesian_command.pose_trajectory_in_task.points[0].pose
    np.testing.assert_allclose(transform_from_se3_proto(reach).matrix, path[0].matrix, atol=1e-9)
    drag = sync[4].arm_command.arm_impedance_command
    points = drag.task_tform_desired_tool.points
    assert len(points) == len(path) - 1
    for point, T in zip(points, path[1:], strict=True):
        np.testing.assert_allclose(transform_from_se3_proto(point.pose).matrix, T.matrix, atol=1e-9)
    seconds = [p.time_since_reference.seconds + p.time_since_reference.nanos * 1e-9 for p in points]
    step = np.linalg.norm(path[1].translation - path[0].translation)
    np.testing.assert_allclose(seconds[0], step / robot.config.trajectory_speed_mps, rtol=1e-6)
    assert seconds == sorted(seconds)


def test_follow_trajectory_out_of_reach_moves_nothing(clock: FakeClock) -> None:
    far_body = Transform.from_rt(np.eye(3), [-2.0, 0.0, 0.5])
    robot, cmd = _robot(_ok_script(DRAG_PARTS), clock=clock, body=far_body)
    out = robot.follow_trajectory(_door_path())
    assert out.status is OutcomeStatus.UNREACHABLE
    assert cmd.sent == []


def test_follow_trajectory_drag_stalled_releases_and_backs_off(clock: FakeClock) -> None:
    scripts = _ok_script(DRAG_PARTS)
    scripts[4] = [feedback("arm_impedance", "STATUS_TRAJECTORY_STALLED")]
    scripts[5] = [DONE["gripper"]]  # release
    scripts[6] = [DONE["arm_cartesian"]]  # back-off
    robot, cmd = _robot(scripts, clock=clock)
    out = robot.follow_trajectory(_door_path())
    assert out.status is OutcomeStatus.STALLED
    assert "drag" in out.reason
    assert "backed off" in out.reason
    assert len(cmd.sent) == 7


def test_follow_trajectory_needs_two_waypoints(clock: FakeClock) -> None:
    robot, cmd = _robot(_ok_script(DRAG_PARTS), clock=clock)
    with pytest.raises(InvalidInputError) as info:
        robot.follow_trajectory(_door_path()[:1])
    assert info.value.argument == "waypoints"
    assert cmd.sent == []
