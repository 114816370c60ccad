"""Frames as a real Spot reports them: robot-shaped snapshots, cycles, missing edges, statuses."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("bosdyn.client")

from bosdyn.api import image_pb2, robot_state_pb2
from bosdyn.client.frame_helpers import get_a_tform_b

from spotlight.errors import RobotError, RobotFailure
from spotlight.geometry import Transform, rotation_about_axis
from spotlight.robot.spot import (
    IMAGE_STATUS_FAILURES,
    decode_color,
    decode_depth,
    frame_from_image_responses,
    hand_tform_sensor,
    snapshot_transform,
)
from spotlight.robot.spot._images import hand_camera_extrinsics
from spotlight.robot.spot._sdk import transform_from_se3_proto

from .conftest import make_snapshot
from .test_spot_images import (
    SENSOR,
    T_HAND_SENSOR,
    T_VISION_BODY,
    T_WR1_SENSOR,
    WR1,
    _images,
    _snapshot,
    color_response,
    depth_response,
    state_snapshot,
)


def _state(snapshot) -> robot_state_pb2.RobotState:
    state = robot_state_pb2.RobotState()
    state.kinematic_state.transforms_snapshot.CopyFrom(snapshot)
    return state


def test_image_snapshot_has_no_hand_node_and_the_pose_resolves_through_the_wrist() -> None:
    snap = _snapshot()
    assert "hand" not in snap.child_to_parent_edge_map
    assert snap.child_to_parent_edge_map[SENSOR].parent_frame_name == WR1
    T = snapshot_transform(snap, "vision", SENSOR)
    truth = T_VISION_BODY @ snapshot_transform(snap, "body", WR1) @ T_WR1_SENSOR
    np.testing.assert_allclose(T.matrix, truth.matrix, atol=1e-9)
    sdk_pose = transform_from_se3_proto(get_a_tform_b(snap, "vision", SENSOR))
    np.testing.assert_allclose(T.matrix, sdk_pose.matrix, atol=1e-9)  # agrees with the SDK


@settings(max_examples=25, deadline=None)
@given(
    angles=st.lists(st.floats(-3.0, 3.0), min_size=4, max_size=4),
    shifts=st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4),
)
def test_camera_pose_equals_the_composed_truth(angles: list[float], shifts: list[float]) -> None:
    axes = ([0, 0, 1], [0, 1, 0], [1, 0, 0], [1, 1, 0])
    Ts = [
        Transform.from_rt(rotation_about_axis(a, ang), [s, -s / 2, s / 3])
        for a, ang, s in zip(axes, angles, shifts, strict=True)
    ]
    T_vision_body, T_body_wr1, T_wr1_sensor, T_body_odom = Ts
    snap = make_snapshot(
        {
            "vision": ("body", T_vision_body.inverse()),
            "odom": ("body", T_body_odom),
            WR1: ("body", T_body_wr1),
            SENSOR: (WR1, T_wr1_sensor),
        },
        root="body",
    )
    truth = T_vision_body @ T_body_wr1 @ T_wr1_sensor
    np.testing.assert_allclose(
        snapshot_transform(snap, "vision", SENSOR).matrix, truth.matrix, atol=1e-9
    )
    truth_odom = T_body_odom.inverse() @ T_body_wr1 @ T_wr1_sensor
    np.testing.assert_allclose(
        snapshot_transform(snap, "odom", SENSOR).matrix, truth_odom.matrix, atol=1e-9
    )


def test_hand_to_camera_is_composed_from_the_state_and_the_image_chain() -> None:
    T = hand_tform_sensor(state_snapshot(), _snapshot(), SENSOR)
    np.testing.assert_allclose(T.matrix, T_HAND_SENSOR.matrix, atol=1e-9)
    rgb, _ = _images(np.random.default_rng(0))
    T2 = hand_camera_extrinsics(color_response(rgb), _state(state_snapshot()))
    np.testing.assert_allclose(T2.matrix, T_HAND_SENSOR.matrix, atol=1e-9)


def test_a_state_without_hand_or_a_shared_frame_names_what_is_missing() -> None:
    no_hand = make_snapshot({"vision": ("body", T_VISION_BODY.inverse())}, root="body")
    with pytest.raises(RobotError) as err:
        hand_tform_sensor(no_hand, _snapshot(), SENSOR)
    assert err.value.failure is RobotFailure.MISSING_FRAME
    assert "'hand'" in str(err.value)
    other_tree = make_snapshot({"hand": ("elsewhere", np.eye(4))}, root="elsewhere")
    with pytest.raises(RobotError) as err:
        hand_tform_sensor(other_tree, _snapshot(), SENSOR)
    assert err.value.failure is RobotFailure.MISSING_FRAME


def test_a_cycle_raises_frame_cycle() -> None:
    snap = make_snapshot(
        {"a": ("b", np.eye(4)), "b": ("c", np.eye(4)), "c": ("a", np.eye(4))}, root="vision"
    )
    with pytest.raises(RobotError) as err:
        snapshot_transform(snap, "vision", "a")
    assert err.value.failure is RobotFailure.FRAME_CYCLE
    rgb, depth = _images(np.random.default_rng(0))
    color = color_response(rgb)
    color.shot.transforms_snapshot.child_to_parent_edge_map[WR1].parent_frame_name = SENSOR
    with pytest.raises(RobotError) as err:
        frame_from_image_responses(color, depth_response(depth))
    assert err.value.failure is RobotFailure.FRAME_CYCLE


def test_a_missing_edge_is_named() -> None:
    snap = _snapshot()
    snap.child_to_parent_edge_map[WR1].parent_frame_name = "arm0.link_wr0"  # not in the map
    with pytest.raises(RobotError) as err:
        snapshot_transform(snap, "vision", SENSOR)
    assert err.value.failure is RobotFailure.MISSING_FRAME
    assert "arm0.link_wr0" in str(err.value)
    with pytest.raises(RobotError) as err:
        snapshot_transform(_snapshot(), "vision", "no_such_sensor")
    assert err.value.failure is RobotFailure.MISSING_FRAME
    assert "no_such_sensor" in str(err.value)
    disjoint = make_snapshot({"x": ("island", np.eye(4))}, root="vision")
    disjoint.child_to_parent_edge_map["island"].parent_frame_name = ""
    with pytest.raises(RobotError) as err:
        snapshot_transform(disjoint, "vision", "x")
    assert err.value.failure is RobotFailure.MISSING_FRAME


def test_every_image_status_the_sdk_defines_has_a_documented_failure() -> None:
    names = set(image_pb2.ImageResponse.Status.keys())
    assert set(IMAGE_STATUS_FAILURES) == names
    rgb, depth = _images(np.random.default_rng(0))
    for name in names:
        response = color_response(rgb)
        response.status = image_pb2.ImageResponse.Status.Value(name)
        if IMAGE_STATUS_FAILURES[name] is None:
            frame_from_image_responses(response, depth_response(depth))
            continue
        with pytest.raises(RobotError) as err:
            frame_from_image_responses(response, depth_response(depth))
        assert err.value.failure is IMAGE_STATUS_FAILURES[name], name
    newer = color_response(rgb)
    newer.status = 99  # a status a newer robot might send
    with pytest.raises(RobotError) as err:
        frame_from_image_responses(newer, depth_response(depth))
    assert err.value.failure is RobotFailure.SOURCE_STATUS


def test_unknown_pixel_formats_raise_bad_image() -> None:
    rgb, depth = _images(np.random.default_rng(0))
    raw = color_response(rgb, fmt="raw")
    for fmt in (image_pb2.Image.PIXEL_FORMAT_UNKNOWN, image_pb2.Image.PIXEL_FORMAT_DEPTH_U16, 77):
        raw.shot.image.pixel_format = fmt
        with pytest.raises(RobotError) as err:
            decode_color(raw.shot.image)
        assert err.value.failure is RobotFailure.BAD_IMAGE
    d = depth_response(depth)
    d.shot.image.pixel_format = image_pb2.Image.PIXEL_FORMAT_GREYSCALE_U16
    with pytest.raises(RobotError) as err:
        decode_depth(d.shot.image)
    assert err.value.failure is RobotFailure.BAD_IMAGE
    d.shot.image.format = image_pb2.Image.FORMAT_RLE
    with pytest.raises(RobotError) as err:
        decode_depth(d.shot.image)
    assert err.value.failure is RobotFailure.BAD_IMAGE
