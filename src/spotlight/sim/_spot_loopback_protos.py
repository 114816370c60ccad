"""Protos the loopback Spot answers with: frame trees, robot state, images, command feedback.

Imports bosdyn at module level: import this module only where bosdyn is known to be there.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from bosdyn.api import (
    arm_command_pb2,
    basic_command_pb2,
    geometry_pb2,
    gripper_command_pb2,
    image_pb2,
    robot_command_pb2,
    robot_state_pb2,
)
from bosdyn.util import seconds_to_timestamp

from spotlight._typing import Mat4
from spotlight.geometry import CameraIntrinsics
from spotlight.sim._spot_loopback_arm import ImpedancePlan
from spotlight.sim._spot_loopback_geometry import (
    BODY,
    BODY_HEIGHT_M,
    FLAT_BODY,
    GPE,
    HAND,
    HAND_COLOR_SENSOR,
    HAND_DEPTH_SENSOR,
    ODOM,
    T_WR1_COLOR,
    T_WR1_HAND,
    T_WR1_TOF,
    VISION,
    WR1,
    se3_fields,
)
from spotlight.sim._spot_loopback_images import DEPTH_SCALE, TOF_INTRINSICS, HandShot
from spotlight.sim._spot_loopback_robot import LoopbackRobot, Part

__all__ = [
    "COLOR_SOURCE",
    "DEPTH_SOURCE",
    "REGISTERED_SOURCE",
    "command_feedback",
    "image_response",
    "image_sources",
    "robot_state",
    "timestamp",
]

COLOR_SOURCE = "hand_color_image"
REGISTERED_SOURCE = "hand_depth_in_hand_color_frame"
DEPTH_SOURCE = "hand_depth"

_Image = image_pb2.Image


def timestamp(seconds: float) -> Any:
    """A ``google.protobuf.Timestamp`` at ``seconds`` since the epoch."""
    return seconds_to_timestamp(seconds)


def _edge(snapshot: Any, child: str, parent: str, T_parent_child: Mat4) -> None:
    edge = snapshot.child_to_parent_edge_map[child]
    edge.parent_frame_name = parent
    edge.parent_tform_child.CopyFrom(geometry_pb2.SE3Pose(**se3_fields(T_parent_child)))


def _base_tree(robot: LoopbackRobot) -> tuple[Any, Mat4]:
    """A snapshot rooted at ``body`` with ``vision``, ``odom``, ``gpe``, ``flat_body``; ``T_body_vision``."""
    snap = geometry_pb2.FrameTreeSnapshot()
    snap.child_to_parent_edge_map[BODY].parent_frame_name = ""
    T_body_vision = np.linalg.inv(robot.T_vision_body()).astype(np.float64)
    _edge(snap, VISION, BODY, T_body_vision)
    _edge(snap, ODOM, BODY, T_body_vision @ np.linalg.inv(robot.T_vision_odom()))
    gpe = np.eye(4)
    gpe[2, 3] = -BODY_HEIGHT_M
    _edge(snap, GPE, BODY, gpe)
    _edge(snap, FLAT_BODY, BODY, np.eye(4))
    return snap, T_body_vision


def robot_state(robot: LoopbackRobot) -> Any:
    """``RobotState`` now: kinematic snapshot (``arm0.link_wr1`` → ``hand``), power, e-stop, gripper."""
    now = timestamp(robot.robot_time())
    snap, T_body_vision = _base_tree(robot)
    _edge(snap, WR1, BODY, T_body_vision @ robot.T_vision_wr1())
    _edge(snap, HAND, WR1, T_WR1_HAND)
    rs = robot_state_pb2
    state = rs.RobotState()
    state.kinematic_state.transforms_snapshot.CopyFrom(snap)
    state.kinematic_state.acquisition_timestamp.CopyFrom(now)
    power = rs.PowerState.STATE_ON if robot.powered else rs.PowerState.STATE_OFF
    state.power_state.motor_power_state = power
    state.power_state.timestamp.CopyFrom(now)
    estop = state.estop_states.add()
    estop.name, estop.type = "hardware_estop", rs.EStopState.TYPE_HARDWARE
    estop.state = (
        rs.EStopState.STATE_ESTOPPED if robot.estopped else rs.EStopState.STATE_NOT_ESTOPPED
    )
    m = state.manipulator_state
    m.gripper_open_percentage = 100.0 * robot.gripper_open
    m.is_gripper_holding_item = bool(robot.grasped)
    return state


def _source(name: str, K: CameraIntrinsics, *, depth: bool) -> Any:
    src = image_pb2.ImageSource(name=name, cols=K.width, rows=K.height)
    intr = src.pinhole.intrinsics
    intr.focal_length.x, intr.focal_length.y = K.fx, K.fy
    intr.principal_point.x, intr.principal_point.y = K.cx, K.cy
    if depth:
        src.depth_scale = DEPTH_SCALE
        src.image_type = image_pb2.ImageSource.IMAGE_TYPE_DEPTH
        src.pixel_formats.append(_Image.PIXEL_FORMAT_DEPTH_U16)
        src.image_formats.append(_Image.FORMAT_RAW)
    else:
        src.image_type = image_pb2.ImageSource.IMAGE_TYPE_VISUAL
        src.pixel_formats.extend([_Image.PIXEL_FORMAT_RGB_U8, _Image.PIXEL_FORMAT_GREYSCALE_U8])
        src.image_formats.extend([_Image.FORMAT_JPEG, _Image.FORMAT_RAW])
    return src


def image_sources(K_color: CameraIntrinsics) -> dict[str, Any]:
    """The hand's ``ImageSource`` s by name."""
    return {
        COLOR_SOURCE: _source(COLOR_SOURCE, K_color, depth=False),
        REGISTERED_SOURCE: _source(REGISTERED_SOURCE, K_color, depth=True),
        DEPTH_SOURCE: _source(DEPTH_SOURCE, TOF_INTRINSICS, depth=True),
    }


def _image_tree(robot: LoopbackRobot, T_vision_color: Mat4) -> Any:
    snap, T_body_vision = _base_tree(robot)
    T_vision_wr1 = T_vision_color @ np.linalg.inv(T_WR1_COLOR)
    _edge(snap, WR1, BODY, T_body_vision @ T_vision_wr1)
    _edge(snap, HAND_COLOR_SENSOR, WR1, T_WR1_COLOR)
    _edge(snap, HAND_DEPTH_SENSOR, WR1, T_WR1_TOF)
    return snap


def _encode_color(rgb: np.ndarray, request: Any) -> tuple[Any, str]:
    fmt = request.image_format or _Image.FORMAT_JPEG
    pixel = request.pixel_format or _Image.PIXEL_FORMAT_RGB_U8
    if pixel not in (_Image.PIXEL_FORMAT_RGB_U8, _Image.PIXEL_FORMAT_GREYSCALE_U8):
        return None, "STATUS_UNSUPPORTED_PIXEL_FORMAT_REQUESTED"
    H, W = rgb.shape[:2]
    img = rgb if pixel == _Image.PIXEL_FORMAT_RGB_U8 else cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    if fmt == _Image.FORMAT_JPEG:
        q = int(request.quality_percent) if request.quality_percent > 0 else 75
        bgr = cv2.cvtColor(img, cv2.COLOR_RGB2BGR) if img.ndim == 3 else img
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, min(max(q, 1), 100)])
        data = buf.tobytes() if ok else b""
    elif fmt == _Image.FORMAT_RAW:
        data = np.ascontiguousarray(img).tobytes()
    else:
        return None, "STATUS_UNSUPPORTED_IMAGE_FORMAT_REQUESTED"
    return _Image(cols=W, rows=H, data=data, format=fmt, pixel_format=pixel), "STATUS_OK"


def _encode_depth(depth: np.ndarray, request: Any) -> tuple[Any, str]:
    if request.pixel_format not in (0, _Image.PIXEL_FORMAT_DEPTH_U16):
        return None, "STATUS_UNSUPPORTED_PIXEL_FORMAT_REQUESTED"
    if request.image_format not in (0, _Image.FORMAT_RAW):
        return None, "STATUS_UNSUPPORTED_IMAGE_FORMAT_REQUESTED"
    H, W = depth.shape
    data = depth.astype("<u2").tobytes()
    return _Image(
        cols=W, rows=H, data=data, format=_Image.FORMAT_RAW,
        pixel_format=_Image.PIXEL_FORMAT_DEPTH_U16,
    ), "STATUS_OK"  # fmt: skip


def image_response(
    robot: LoopbackRobot,
    request: Any,
    sources: dict[str, Any],
    shot: HandShot,
    T_vision_color: Mat4,
    acquired: float,
) -> Any:
    """The ``ImageResponse`` to one ``ImageRequest`` from one hand shot."""
    name = request.image_source_name
    response = image_pb2.ImageResponse()
    response.source.name = name
    if name not in sources:
        response.status = image_pb2.ImageResponse.STATUS_UNKNOWN_CAMERA
        return response
    response.source.CopyFrom(sources[name])
    if name == COLOR_SOURCE:
        image, status = _encode_color(shot.rgb, request)
        sensor = HAND_COLOR_SENSOR
    else:
        image, status = _encode_depth(
            shot.registered if name == REGISTERED_SOURCE else shot.tof, request
        )
        sensor = HAND_COLOR_SENSOR if name == REGISTERED_SOURCE else HAND_DEPTH_SENSOR
    response.status = image_pb2.ImageResponse.Status.Value(status)
    if image is None:
        return response
    shot_pb = response.shot
    shot_pb.image.CopyFrom(image)
    shot_pb.acquisition_time.CopyFrom(timestamp(acquired))
    shot_pb.frame_name_image_sensor = sensor
    shot_pb.transforms_snapshot.CopyFrom(_image_tree(robot, T_vision_color))
    return response


def _generic(name: str) -> int:
    return int(basic_command_pb2.RobotCommandFeedbackStatus.Status.Value(name))


def _wrench(values: np.ndarray) -> Any:
    g = geometry_pb2
    v = [float(x) for x in values]
    return g.Wrench(force=g.Vec3(x=v[0], y=v[1], z=v[2]), torque=g.Vec3(x=v[3], y=v[4], z=v[5]))


def _tool_tree(
    robot: LoopbackRobot, tools: tuple[Mat4, Mat4, Mat4], plan: ImpedancePlan, frac: float
) -> Any:
    """Snapshot with ``desired_tool`` (where the trajectory is now) and ``tool`` (where it is)."""
    start, end, stop = tools
    desired = end.copy()
    desired[:3, 3] = start[:3, 3] + frac * (end[:3, 3] - start[:3, 3])
    actual = desired.copy()
    if plan.blocked and frac > plan.contact_fraction:
        actual[:3, 3] = stop[:3, 3]
    snap, _ = _base_tree(robot)
    _edge(snap, "desired_tool", VISION, desired)
    _edge(snap, "tool", VISION, actual)
    return snap


def _arm_feedback(robot: LoopbackRobot, cid: int, part: Part, out: Any) -> None:
    generic, specific = robot.status(cid, part)
    out.status = _generic(generic)
    a = arm_command_pb2
    frac = min(1.0, robot.elapsed(cid) / part.duration_s) if part.duration_s > 0 else 1.0
    if part.kind == "arm_cartesian":
        fb = out.arm_cartesian_feedback
        fb.status = a.ArmCartesianCommand.Feedback.Status.Value(specific)
        fb.measured_pos_distance_to_goal = (1.0 - frac) * part.distance
    elif part.kind == "arm_impedance" and part.plan is not None:
        fb = out.arm_impedance_feedback
        fb.status = a.ArmImpedanceCommand.Feedback.Status.Value(specific)
        touching = frac >= part.plan.contact_fraction and part.plan.action != ""
        measured = part.plan.wrench if touching else np.zeros(6)
        fb.total_measured_wrench_at_tool_in_desired_tool.CopyFrom(_wrench(measured))
        fb.total_commanded_wrench_at_tool_in_desired_tool.CopyFrom(_wrench(measured))
        if part.tools is not None:
            fb.transforms_snapshot.CopyFrom(_tool_tree(robot, part.tools, part.plan, frac))
    elif part.kind == "arm_named":
        fb = out.named_arm_position_feedback
        fb.status = a.NamedArmPositionsCommand.Feedback.Status.Value(specific)
    elif part.kind == "arm_stop":
        out.arm_stop_feedback.SetInParent()


def _mobility_feedback(robot: LoopbackRobot, cid: int, part: Part, out: Any) -> None:
    generic, specific = robot.status(cid, part)
    out.status = _generic(generic)
    if part.kind == "mobility_stand":
        cls_s = basic_command_pb2.StandCommand.Feedback
        out.stand_feedback.status = cls_s.STATUS_IS_STANDING
        return
    if part.kind != "mobility":
        out.stop_feedback.SetInParent()
        return
    cls = basic_command_pb2.SE2TrajectoryCommand.Feedback
    fb = out.se2_trajectory_feedback
    fb.status = cls.Status.Value(specific)
    done = part.applied
    fb.body_movement_status = (
        cls.BODY_STATUS_SETTLED if done or part.blocked else cls.BODY_STATUS_MOVING
    )
    fb.final_goal_status = (
        cls.FINAL_GOAL_STATUS_BLOCKED if part.blocked else cls.FINAL_GOAL_STATUS_ACHIEVABLE
    )


def _gripper_feedback(robot: LoopbackRobot, cid: int, part: Part, out: Any) -> None:
    generic, specific = robot.status(cid, part)
    out.status = _generic(generic)
    cls = gripper_command_pb2.ClawGripperCommand.Feedback
    out.claw_gripper_feedback.status = cls.Status.Value(specific)


def command_feedback(robot: LoopbackRobot, cid: int) -> Any:
    """``RobotCommandFeedback`` of command ``cid`` now (each part it had)."""
    fb = robot_command_pb2.RobotCommandFeedback()
    sf = fb.synchronized_feedback
    parts = robot.commands[cid].parts
    if "arm" in parts:
        _arm_feedback(robot, cid, parts["arm"], sf.arm_command_feedback)
    if "gripper" in parts:
        _gripper_feedback(robot, cid, parts["gripper"], sf.gripper_command_feedback)
    if "mobility" in parts:
        _mobility_feedback(robot, cid, parts["mobility"], sf.mobility_command_feedback)
    return fb
