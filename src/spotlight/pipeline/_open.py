"""Opening a swing door or a drawer: a far look, the articulation, a close re-look, the trajectory."""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from spotlight import articulated
from spotlight.articulated import Articulation
from spotlight.errors import InvalidInputError, PoseError
from spotlight.pipeline._config import PipelineConfig
from spotlight.pipeline._results import Stage
from spotlight.pipeline._stages import StageFailedError, stage
from spotlight.robot import Robot, SE2Pose, SupportsTrajectory
from spotlight.robot.motion import drive_near, gaze_pose
from spotlight.types import BBox, Detection, ElementPose, RGBDFrame, SupportsDetect

__all__ = ["open_front"]

logger = logging.getLogger(__name__)


def open_front(
    robot: Robot,
    handle: ElementPose,
    *,
    detector: SupportsDetect,
    config: PipelineConfig,
    parts: dict[str, Any],
    timings: dict[str, float],
) -> None:
    """Open the front whose handle is expected at ``handle``; see :meth:`Pipeline.open`.

    Fills ``parts`` (``articulation``, ``outcomes``) and ``timings`` as it goes.

    Raises:
        StageFailedError: At the first stage that fails.
    """
    cfg = config.open
    with stage(Stage.DETECTION, timings):
        moved, base = drive_near(
            robot, handle, distance=cfg.view_distance, timeout_s=config.timeout_s
        )
        if not moved.ok or base is None:
            raise StageFailedError(Stage.DETECTION, "no base pose to view the front from")
        look = gaze_pose(base, handle.center, height=cfg.view_height, forward=cfg.camera_forward)
        robot.move_camera(look, timeout_s=config.timeout_s)
        frame = robot.capture(config.camera)
        dets = detector.detect(frame.rgb, **config.locate_detect.model_dump(exclude_none=True))
        front_box, handle_box = _front_and_handle(frame, dets, handle.center, config)
    with stage(Stage.REFINEMENT, timings):
        parts["articulation"] = art = articulated.estimate_articulation(
            frame, front_box, handle_box
        )
    with stage(Stage.INTERACTION, timings):
        moved, base = drive_near(
            robot, art.handle_pose, distance=cfg.grasp_distance, timeout_s=config.timeout_s
        )
        if not moved.ok or base is None:
            raise StageFailedError(Stage.INTERACTION, "no base pose within reach of the handle")
        parts["articulation"] = art = _relocate_handle(robot, art, base, detector, config)
        waypoints = articulated.opening_trajectory(
            art, angle=cfg.angle, steps=cfg.steps, distance=cfg.distance, include_grasp=True
        )
        assert isinstance(robot, SupportsTrajectory)  # checked by Pipeline.open
        outcome = robot.follow_trajectory(waypoints, timeout_s=cfg.timeout_s)
        parts["outcomes"] = [outcome]
        if not outcome.ok:
            raise StageFailedError(Stage.INTERACTION, outcome.reason)


def _front_and_handle(
    frame: RGBDFrame, detections: Sequence[Detection], point: Any, config: PipelineConfig
) -> tuple[BBox, BBox]:
    """The detected handle nearest ``point`` (world) in the image, and the front that contains it."""
    cfg = config.open
    fronts = [d for d in detections if d.label in cfg.front_labels]
    handles = [d for d in detections if d.label in cfg.handle_labels]
    pairs = [
        (f.bbox, h.bbox)
        for f, h in articulated.match_handles(fronts, handles)
        if isinstance(f, Detection) and isinstance(h, Detection)
    ]
    handle = nearest_box(frame, [h for _, h in pairs], point, cfg.target_radius)
    if handle is None:
        raise StageFailedError(Stage.DETECTION, "no handle with its front near the target")
    return next(f for f, h in pairs if h == handle), handle


def _relocate_handle(
    robot: Robot,
    art: Articulation,
    base: SE2Pose,
    detector: SupportsDetect,
    config: PipelineConfig,
) -> Articulation:
    """Look at the handle again after the drive and shift the articulation onto where it is now.

    The drive from the far look to the grasp pose changes the base's localisation error by
    centimetres, more than a grasp tolerates; the hinge axis's direction from the far look
    stays, its position follows the handle's centre seen up close.
    """
    cfg = config.open
    height = float(art.handle_center[2])
    look = gaze_pose(base, art.handle_center, height=height, forward=cfg.camera_forward)
    if not robot.move_camera(look, timeout_s=config.timeout_s).ok:
        return art
    frame = robot.capture(config.camera)
    dets = detector.detect(frame.rgb, **config.detect.model_dump(exclude_none=True))
    boxes = [d.bbox for d in dets if d.label in cfg.handle_labels]
    box = nearest_box(frame, boxes, art.handle_center, cfg.target_radius)
    if box is None:
        return art
    K = frame.intrinsics
    around = box.expand(cfg.handle_context).clip(K.width, K.height)
    try:
        seen = articulated.locate_handle(frame, around, box)
    except (PoseError, InvalidInputError) as exc:
        logger.info("handle not re-located up close (%s); keeping the far estimate", exc)
        return art
    return articulated.shift_articulation(art, seen.center - art.handle_center)


def nearest_box(frame: RGBDFrame, boxes: Sequence[BBox], point: Any, radius: float) -> BBox | None:
    """The box whose centre is nearest ``point`` (world, (3,)) in ``frame``, within ``radius`` m at its depth."""
    p_cam = frame.T_world_camera.inverse().apply(np.asarray(point, dtype=np.float64))
    if p_cam[2] <= 0 or not boxes:
        return None
    u, v = frame.intrinsics.project(p_cam[None, :])[0]
    pixels = [math.hypot((b.x1 + b.x2) / 2 - u, (b.y1 + b.y2) / 2 - v) for b in boxes]
    i = int(np.argmin(pixels))
    return boxes[i] if pixels[i] * p_cam[2] / frame.intrinsics.fx <= radius else None
