"""``ImageResponse`` protos → :class:`~spotlight.types.RGBDFrame`; frames read from the robot."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from spotlight._typing import ImageU8
from spotlight.errors import RobotError, RobotFailure
from spotlight.geometry import WORLD, CameraIntrinsics, Transform
from spotlight.robot import HAND_CAMERA
from spotlight.robot.spot._builders import build_image_requests
from spotlight.robot.spot._config import CameraSources, SpotConfig
from spotlight.robot.spot._frames import hand_tform_sensor, snapshot_transform
from spotlight.robot.spot._sdk import call_sdk, sdk
from spotlight.types import RGBDFrame

__all__ = [
    "IMAGE_STATUS_FAILURES",
    "decode_color",
    "decode_depth",
    "frame_from_image_responses",
    "hand_camera_extrinsics",
    "intrinsics_from_source",
    "read_body_pose",
    "read_hand_camera_extrinsics",
    "read_image_pair",
]

logger = logging.getLogger(__name__)


IMAGE_STATUS_FAILURES: dict[str, RobotFailure | None] = {
    "STATUS_OK": None,
    "STATUS_UNKNOWN": RobotFailure.SOURCE_STATUS,
    "STATUS_UNKNOWN_CAMERA": RobotFailure.NOT_CONFIGURED,
    "STATUS_SOURCE_DATA_ERROR": RobotFailure.BAD_SOURCE,
    "STATUS_IMAGE_DATA_ERROR": RobotFailure.BAD_IMAGE,
    "STATUS_UNSUPPORTED_IMAGE_FORMAT_REQUESTED": RobotFailure.REFUSED,
    "STATUS_UNSUPPORTED_PIXEL_FORMAT_REQUESTED": RobotFailure.REFUSED,
    "STATUS_UNSUPPORTED_RESIZE_RATIO_REQUESTED": RobotFailure.REFUSED,
    "STATUS_CUSTOM_PARAMS_ERROR": RobotFailure.REFUSED,
}
"""``ImageResponse.Status`` name → the ``RobotError.failure`` it raises (``None``: usable).

A status this table does not know (a newer SDK) raises ``SOURCE_STATUS``."""


def _check_ok(response: Any) -> None:
    statuses = sdk().image_pb2.ImageResponse.Status
    code = int(response.status)
    name = statuses.Name(code) if code in statuses.values() else f"status {code}"
    failure = IMAGE_STATUS_FAILURES.get(name, RobotFailure.SOURCE_STATUS)
    if failure is not None:
        raise RobotError(f"image source {response.source.name!r} answered {name}", failure=failure)


def _cv2() -> Any:
    from spotlight._deps import require

    return require("cv2", extra="core")


def _enum_name(enum: Any, value: int) -> str:
    """An enum value's name, or ``"<number>"`` for a value this SDK does not define."""
    return str(enum.Name(value)) if int(value) in enum.values() else f"<{int(value)}>"


def decode_color(image: Any) -> ImageU8:
    """Decode a ``bosdyn.api.Image`` (JPEG or RAW; greyscale, RGB or RGBA) to (H, W, 3) RGB uint8.

    Raises:
        RobotError: For an unsupported format or a corrupt payload.
    """
    pb = sdk().image_pb2.Image
    rows, cols = int(image.rows), int(image.cols)
    if image.format == pb.FORMAT_JPEG:
        cv2 = _cv2()
        buf = np.frombuffer(image.data, dtype=np.uint8)
        arr = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if buf.size else None
        if arr is None:
            raise RobotError(
                "colour image: JPEG payload could not be decoded", failure=RobotFailure.BAD_IMAGE
            )
        if arr.ndim == 2:
            rgb = np.repeat(arr[:, :, None], 3, axis=2)
        elif arr.shape[2] == 4:
            rgb = cv2.cvtColor(arr, cv2.COLOR_BGRA2RGB)
        else:
            rgb = cv2.cvtColor(arr, cv2.COLOR_BGR2RGB)  # OpenCV decodes to BGR
    elif image.format == pb.FORMAT_RAW:
        channels = {
            pb.PIXEL_FORMAT_GREYSCALE_U8: 1,
            pb.PIXEL_FORMAT_RGB_U8: 3,
            pb.PIXEL_FORMAT_RGBA_U8: 4,
        }.get(image.pixel_format)
        if channels is None:
            raise RobotError(
                f"colour image: unsupported pixel format {_enum_name(pb.PixelFormat, image.pixel_format)}",
                failure=RobotFailure.BAD_IMAGE,
            )
        flat = np.frombuffer(image.data, dtype=np.uint8)
        if flat.size != rows * cols * channels:
            raise RobotError(
                f"colour image: {flat.size} bytes for {rows}x{cols}x{channels} pixels",
                failure=RobotFailure.BAD_IMAGE,
            )
        arr = flat.reshape(rows, cols, channels)
        rgb = np.repeat(arr, 3, axis=2) if channels == 1 else arr[:, :, :3]
    else:
        raise RobotError(
            f"colour image: unsupported format {_enum_name(pb.Format, image.format)}",
            failure=RobotFailure.BAD_IMAGE,
        )
    if rows and cols and rgb.shape[:2] != (rows, cols):
        raise RobotError(
            f"colour image: decoded {rgb.shape[:2]}, header says {(rows, cols)}",
            failure=RobotFailure.BAD_IMAGE,
        )
    return np.ascontiguousarray(rgb, dtype=np.uint8)


def decode_depth(image: Any) -> np.ndarray:
    """Decode a RAW ``PIXEL_FORMAT_DEPTH_U16`` image to (H, W) uint16 units.

    Raises:
        RobotError: For another format or a payload of the wrong size.
    """
    pb = sdk().image_pb2.Image
    if image.format != pb.FORMAT_RAW or image.pixel_format != pb.PIXEL_FORMAT_DEPTH_U16:
        raise RobotError(
            f"depth image: expected RAW DEPTH_U16, got {_enum_name(pb.Format, image.format)} "
            f"{_enum_name(pb.PixelFormat, image.pixel_format)}",
            failure=RobotFailure.BAD_IMAGE,
        )
    rows, cols = int(image.rows), int(image.cols)
    flat = np.frombuffer(image.data, dtype="<u2")
    if flat.size != rows * cols:
        raise RobotError(
            f"depth image: {len(image.data)} bytes for {rows}x{cols} uint16 pixels",
            failure=RobotFailure.BAD_IMAGE,
        )
    return flat.reshape(rows, cols).astype(np.uint16)


def intrinsics_from_source(source: Any, width: int, height: int) -> CameraIntrinsics:
    """Pinhole intrinsics of an ``ImageSource``, scaled to a ``width`` × ``height`` image.

    A Brown–Conrady source gives its pinhole part (its distortion is not applied; logged).

    Raises:
        RobotError: For a Kannala–Brandt (fisheye) or missing camera model.
    """
    model = source.WhichOneof("camera_models")
    if model == "pinhole":
        k = source.pinhole.intrinsics
    elif model == "pinhole_brown_conrady":
        logger.warning("source %r: Brown-Conrady distortion is ignored", source.name)
        k = source.pinhole_brown_conrady.intrinsics.pinhole_intrinsics
    else:
        raise RobotError(
            f"image source {source.name!r}: camera model {model!r} is not a pinhole model",
            failure=RobotFailure.BAD_SOURCE,
        )
    sx = width / source.cols if source.cols else 1.0
    sy = height / source.rows if source.rows else 1.0
    fx, fy = k.focal_length.x * sx, k.focal_length.y * sy
    if not (fx > 0 and fy > 0):
        raise RobotError(
            f"image source {source.name!r}: focal length is not positive",
            failure=RobotFailure.BAD_SOURCE,
        )
    # Pixel centres at integer coordinates (OpenCV); scaling keeps them as in CameraIntrinsics.scaled.
    cx = (k.principal_point.x + 0.5) * sx - 0.5
    cy = (k.principal_point.y + 0.5) * sy - 0.5
    return CameraIntrinsics(fx, fy, cx, cy, int(width), int(height))


def frame_from_image_responses(color: Any, depth: Any, *, world_frame: str = "vision") -> RGBDFrame:
    """Turn a colour and a registered depth ``ImageResponse`` into a posed :class:`RGBDFrame`.

    Args:
        color: ``ImageResponse`` of the colour source (JPEG or RAW).
        depth: ``ImageResponse`` of the depth source registered to it (RAW DEPTH_U16, same size,
            ``source.depth_scale`` units per metre).
        world_frame: Spot frame used as spotlight's world frame (``"vision"`` or ``"odom"``).

    Returns:
        The frame: RGB, depth in metres (0 = no return), intrinsics from the colour source's
        pinhole model, ``T_world_camera`` from the colour shot's transforms snapshot
        (world frame → ``frame_name_image_sensor``, an OpenCV-style optical frame), and the
        acquisition time in seconds (robot clock).

    Raises:
        RobotError: A source answered with an error status, an unsupported format or camera
            model, mismatched sizes, or a snapshot without the needed frames.
    """
    _check_ok(color)
    _check_ok(depth)
    rgb = decode_color(color.shot.image)
    raw = decode_depth(depth.shot.image)
    if raw.shape != rgb.shape[:2]:
        raise RobotError(
            f"depth source {depth.source.name!r} is {raw.shape[1]}x{raw.shape[0]} but colour "
            f"{color.source.name!r} is {rgb.shape[1]}x{rgb.shape[0]}: request a depth source "
            "registered to the colour camera (…_depth_in_…_frame)",
            failure=RobotFailure.UNREGISTERED_DEPTH,
        )
    scale = float(depth.source.depth_scale)
    if not scale > 0:
        raise RobotError(
            f"depth source {depth.source.name!r}: depth_scale must be positive",
            failure=RobotFailure.BAD_SOURCE,
        )
    K = intrinsics_from_source(color.source, rgb.shape[1], rgb.shape[0])
    shot = color.shot
    T = snapshot_transform(shot.transforms_snapshot, world_frame, shot.frame_name_image_sensor)
    stamp = shot.acquisition_time.seconds + shot.acquisition_time.nanos * 1e-9
    return RGBDFrame(
        rgb=rgb,
        depth=raw,
        intrinsics=K,
        T_world_camera=Transform(T.matrix, WORLD, "camera"),
        timestamp=float(stamp) if shot.HasField("acquisition_time") else None,
        depth_scale=1.0 / scale,
    )


def hand_camera_extrinsics(color: Any, state: Any) -> Transform:
    """``T_hand_camera``: the robot state's ``hand`` joined to a colour image's sensor chain.

    Args:
        color: A hand colour ``ImageResponse`` (its snapshot chains the sensor to the wrist).
        state: A ``RobotState`` (its kinematic snapshot holds ``hand``).

    Raises:
        RobotError: ``MISSING_FRAME`` / ``FRAME_CYCLE`` when the snapshots do not join.
    """
    shot = color.shot
    return hand_tform_sensor(
        state.kinematic_state.transforms_snapshot,
        shot.transforms_snapshot,
        shot.frame_name_image_sensor,
    )


def read_image_pair(image: Any, sources: CameraSources, config: SpotConfig) -> tuple[Any, Any]:
    """Ask an ``ImageClient`` for one camera's colour and registered depth responses.

    Returns:
        ``(color, depth)`` ``ImageResponse`` s.

    Raises:
        RobotError: If the SDK call fails or a source did not answer.
    """
    requests = build_image_requests(
        sources.color,
        sources.depth,
        quality_percent=config.image_quality_percent,
        color_format=config.color_format,
    )
    responses = call_sdk("get_image", image.get_image, requests)
    by_name = {r.source.name: r for r in responses}
    missing = [n for n in (sources.color, sources.depth) if n not in by_name]
    if missing:
        raise RobotError(
            f"get_image: no response for source(s) {missing}", failure=RobotFailure.NO_RESPONSE
        )
    return by_name[sources.color], by_name[sources.depth]


def read_hand_camera_extrinsics(image: Any, state: Any, config: SpotConfig) -> Transform:
    """``T_hand_camera`` from one hand colour image and the robot state.

    Raises:
        RobotError: If the SDK call fails, no image came, or the snapshots do not join.
    """
    sources = config.cameras[HAND_CAMERA]
    request = build_image_requests(
        sources.color, sources.depth, quality_percent=config.image_quality_percent
    )[:1]
    responses = call_sdk("get_image", image.get_image, request)
    if not responses:
        raise RobotError(
            f"get_image: no response for {sources.color!r}", failure=RobotFailure.NO_RESPONSE
        )
    _check_ok(responses[0])
    return hand_camera_extrinsics(responses[0], call_sdk("get_robot_state", state.get_robot_state))


def read_body_pose(state: Any, world_frame: str) -> Transform:
    """``T_world_body`` from a ``RobotStateClient``'s kinematic state.

    Raises:
        RobotError: If the SDK call fails or the snapshot lacks the frames.
    """
    robot_state = call_sdk("get_robot_state", state.get_robot_state)
    return snapshot_transform(robot_state.kinematic_state.transforms_snapshot, world_frame, "body")
