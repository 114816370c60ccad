"""ImageResponse protos → RGBDFrame, with synthetic responses."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("bosdyn.client")

from bosdyn.api import image_pb2

from spotlight.errors import RobotError, RobotFailure
from spotlight.geometry import Transform, rotation_about_axis
from spotlight.robot.spot import (
    decode_color,
    frame_from_image_responses,
    intrinsics_from_source,
)

from .conftest import make_snapshot

H, W = 48, 64
SENSOR = "hand_color_image_sensor"
WR1 = "arm0.link_wr1"
# A robot-shaped tree: ``body`` is the root, odom and vision hang below it, and the image chains
# its sensor to the wrist link; no ``hand`` node (only the robot-state snapshot has one).
T_VISION_BODY = Transform.from_rt(rotation_about_axis([0, 0, 1], 0.4), [2.0, 1.0, 0.5])
T_VISION_ODOM = Transform.from_rt(rotation_about_axis([0, 0, 1], -0.2), [0.3, -0.1, 0.0])
T_BODY_WR1 = Transform.from_rt(rotation_about_axis([0, 1, 0], 0.3), [0.5, 0.05, 0.3])
T_WR1_HAND = Transform.from_rt(np.eye(3), [0.19557, 0.0, 0.0])
T_WR1_SENSOR = Transform.from_rt(
    np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]), [0.215, 0.0, 0.01]
)
T_HAND_SENSOR = T_WR1_HAND.inverse() @ T_WR1_SENSOR  # the composed truth
T_BODY_HAND = T_BODY_WR1 @ T_WR1_HAND


def _body_edges() -> dict:
    return {
        "vision": ("body", T_VISION_BODY.inverse()),
        "odom": ("body", (T_VISION_ODOM.inverse() @ T_VISION_BODY).inverse()),
        WR1: ("body", T_BODY_WR1),
    }


def _snapshot():
    return make_snapshot({**_body_edges(), SENSOR: (WR1, T_WR1_SENSOR)}, root="body")


def state_snapshot():
    """The robot-state snapshot of the same instant: ``hand`` below the wrist."""
    return make_snapshot({**_body_edges(), "hand": (WR1, T_WR1_HAND)}, root="body")


def _source(name: str, *, fx=50.0, fy=51.0, cx=31.5, cy=23.5, depth_scale=0.0, model="pinhole"):
    src = image_pb2.ImageSource(name=name, cols=W, rows=H, depth_scale=depth_scale)
    k = (
        src.pinhole.intrinsics
        if model == "pinhole"
        else src.pinhole_brown_conrady.intrinsics.pinhole_intrinsics
        if model == "brown"
        else src.kannala_brandt.intrinsics.pinhole_intrinsics
    )
    k.focal_length.x, k.focal_length.y = fx, fy
    k.principal_point.x, k.principal_point.y = cx, cy
    return src


def color_response(rgb: np.ndarray, *, fmt: str = "jpeg", **source_kw) -> image_pb2.ImageResponse:
    resp = image_pb2.ImageResponse(status=image_pb2.ImageResponse.STATUS_OK)
    resp.source.CopyFrom(_source("hand_color_image", **source_kw))
    img = resp.shot.image
    img.rows, img.cols = rgb.shape[:2]
    if fmt == "jpeg":
        ok, buf = cv2.imencode(
            ".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 100]
        )
        assert ok
        img.format = image_pb2.Image.FORMAT_JPEG
        img.data = buf.tobytes()
    else:
        img.format = image_pb2.Image.FORMAT_RAW
        img.pixel_format = image_pb2.Image.PIXEL_FORMAT_RGB_U8
        img.data = np.ascontiguousarray(rgb).tobytes()
    resp.shot.frame_name_image_sensor = SENSOR
    resp.shot.transforms_snapshot.CopyFrom(_snapshot())
    resp.shot.acquisition_time.seconds = 1700000000
    resp.shot.acquisition_time.nanos = 250_000_000
    return resp


def depth_response(depth_mm: np.ndarray, *, depth_scale: float = 1000.0) -> image_pb2.ImageResponse:
    resp = image_pb2.ImageResponse(status=image_pb2.ImageResponse.STATUS_OK)
    resp.source.CopyFrom(_source("hand_depth_in_hand_color_frame", depth_scale=depth_scale))
    img = resp.shot.image
    img.rows, img.cols = depth_mm.shape
    img.format = image_pb2.Image.FORMAT_RAW
    img.pixel_format = image_pb2.Image.PIXEL_FORMAT_DEPTH_U16
    img.data = depth_mm.astype("<u2").tobytes()
    resp.shot.frame_name_image_sensor = SENSOR
    resp.shot.transforms_snapshot.CopyFrom(_snapshot())
    return resp


def _images(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[:, : W // 2] = (255, 0, 0)  # left half red, right half blue: catches BGR/RGB swaps
    rgb[:, W // 2 :] = (0, 0, 255)
    depth = rng.integers(300, 3000, size=(H, W)).astype(np.uint16)
    depth[0, 0] = 0  # no return
    return rgb, depth


@pytest.mark.parametrize("fmt", ["jpeg", "raw"])
def test_frame_from_responses(fmt: str, rng: np.random.Generator) -> None:
    rgb, depth = _images(rng)
    frame = frame_from_image_responses(color_response(rgb, fmt=fmt), depth_response(depth))
    assert frame.rgb.shape == (H, W, 3)
    assert frame.rgb.dtype == np.uint8
    if fmt == "raw":
        np.testing.assert_array_equal(frame.rgb, rgb)
    else:
        assert frame.rgb[H // 2, 5, 0] > 200
        assert frame.rgb[H // 2, 5, 2] < 50
        assert frame.rgb[H // 2, W - 5, 2] > 200
        assert frame.rgb[H // 2, W - 5, 0] < 50
    np.testing.assert_allclose(frame.depth, depth.astype(np.float32) / 1000.0, rtol=1e-6)
    assert frame.depth[0, 0] == 0.0
    assert not frame.valid_depth()[0, 0]
    K = frame.intrinsics
    assert (K.fx, K.fy, K.cx, K.cy, K.width, K.height) == (50.0, 51.0, 31.5, 23.5, W, H)
    expected = T_VISION_BODY.matrix @ T_BODY_WR1.matrix @ T_WR1_SENSOR.matrix
    np.testing.assert_allclose(frame.T_world_camera.matrix, expected, atol=1e-9)
    assert frame.timestamp == pytest.approx(1700000000.25)


def test_world_frame_odom(rng: np.random.Generator) -> None:
    rgb, depth = _images(rng)
    frame = frame_from_image_responses(
        color_response(rgb), depth_response(depth), world_frame="odom"
    )
    expected = (
        T_VISION_ODOM.inverse().matrix
        @ T_VISION_BODY.matrix
        @ T_BODY_WR1.matrix
        @ T_WR1_SENSOR.matrix
    )
    np.testing.assert_allclose(frame.T_world_camera.matrix, expected, atol=1e-9)


def test_points_land_where_the_camera_looks(rng: np.random.Generator) -> None:
    rgb, _ = _images(rng)
    depth = np.full((H, W), 1500, np.uint16)
    frame = frame_from_image_responses(color_response(rgb), depth_response(depth))
    pts = frame.points().points_world
    centre_ray = frame.T_world_camera.apply([0.0, 0.0, 1.5])
    assert np.min(np.linalg.norm(pts - centre_ray, axis=1)) < 0.03


def test_depth_scale_is_units_per_metre(rng: np.random.Generator) -> None:
    rgb, depth = _images(rng)
    frame = frame_from_image_responses(
        color_response(rgb), depth_response(depth, depth_scale=4000.0)
    )
    np.testing.assert_allclose(frame.depth, depth / 4000.0, rtol=1e-6)


def test_intrinsics_scale_with_a_resized_image() -> None:
    K = intrinsics_from_source(_source("s"), W // 2, H // 2)
    assert (K.fx, K.fy) == (25.0, 25.5)
    assert (K.cx, K.cy) == ((31.5 + 0.5) / 2 - 0.5, (23.5 + 0.5) / 2 - 0.5)
    Kb = intrinsics_from_source(_source("s", model="brown"), W, H)
    assert Kb.fx == 50.0
    with pytest.raises(RobotError) as err:
        intrinsics_from_source(_source("s", model="kb"), W, H)
    assert err.value.failure is RobotFailure.BAD_SOURCE


def test_bad_responses_raise_robot_error(rng: np.random.Generator) -> None:
    rgb, depth = _images(rng)
    bad = color_response(rgb)
    bad.status = image_pb2.ImageResponse.STATUS_UNKNOWN_CAMERA
    with pytest.raises(RobotError) as err:
        frame_from_image_responses(bad, depth_response(depth))
    assert err.value.failure is RobotFailure.NOT_CONFIGURED
    with pytest.raises(RobotError) as err:
        frame_from_image_responses(color_response(rgb), depth_response(depth[:, :-2].copy()))
    assert err.value.failure is RobotFailure.UNREGISTERED_DEPTH
    with pytest.raises(RobotError) as err:
        frame_from_image_responses(color_response(rgb), depth_response(depth, depth_scale=0.0))
    assert err.value.failure is RobotFailure.BAD_SOURCE
    broken = color_response(rgb)
    broken.shot.image.data = b"not a jpeg"
    with pytest.raises(RobotError) as err:
        frame_from_image_responses(broken, depth_response(depth))
    assert err.value.failure is RobotFailure.BAD_IMAGE
    short = color_response(rgb, fmt="raw")
    short.shot.image.data = short.shot.image.data[:-3]
    with pytest.raises(RobotError) as err:
        decode_color(short.shot.image)
    assert err.value.failure is RobotFailure.BAD_IMAGE
    lost = color_response(rgb)
    lost.shot.frame_name_image_sensor = "nowhere"
    with pytest.raises(RobotError) as err:
        frame_from_image_responses(lost, depth_response(depth))
    assert err.value.failure is RobotFailure.MISSING_FRAME


def test_greyscale_raw_becomes_rgb() -> None:
    img = image_pb2.Image(
        rows=2,
        cols=3,
        format=image_pb2.Image.FORMAT_RAW,
        pixel_format=image_pb2.Image.PIXEL_FORMAT_GREYSCALE_U8,
        data=bytes(range(6)),
    )
    rgb = decode_color(img)
    assert rgb.shape == (2, 3, 3)
    np.testing.assert_array_equal(rgb[..., 0], rgb[..., 2])
    assert rgb[1, 2, 1] == 5


@given(
    data=st.binary(max_size=64),
    fmt=st.sampled_from(["FORMAT_JPEG", "FORMAT_RAW", "FORMAT_RLE", "FORMAT_UNKNOWN"]),
    pixel=st.sampled_from(list(image_pb2.Image.PixelFormat.keys())),
    rows=st.integers(0, 4),
    cols=st.integers(0, 4),
)
@settings(max_examples=60, deadline=None)
def test_arbitrary_payloads_decode_or_raise_robot_error(data, fmt, pixel, rows, cols) -> None:
    img = image_pb2.Image(
        rows=rows,
        cols=cols,
        data=data,
        format=image_pb2.Image.Format.Value(fmt),
        pixel_format=image_pb2.Image.PixelFormat.Value(pixel),
    )
    try:
        rgb = decode_color(img)
    except RobotError:
        return
    assert rgb.dtype == np.uint8
    assert rgb.ndim == 3
    assert rgb.shape[2] == 3
