"""Actuating a switch a map knows: base-pose search, re-localisation close up, shifted execution."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from spotlight._steps import nearest_index
from spotlight.errors import InvalidInputError
from spotlight.pipeline._config import PipelineConfig
from spotlight.pipeline._results import ActuateResult, Candidate
from spotlight.robot import InteractionOutcome, OutcomeStatus, Robot, SE2Pose
from spotlight.robot.motion import (
    DriftCorrection,
    base_pose_candidates,
    look_from_base,
    shift_primitive,
)
from spotlight.types import ElementPose, MotionPrimitive, RGBDFrame

__all__ = ["Observe", "actuate_mapped", "relocalize_mapped"]

logger = logging.getLogger(__name__)

Observe = Callable[[RGBDFrame], Sequence[Candidate]]
"""Detection, box refinement and pose in one frame: :meth:`Pipeline.observe`'s candidates."""


def actuate_mapped(
    robot: Robot,
    element: ElementPose,
    primitive: MotionPrimitive,
    *,
    observe: Observe,
    config: PipelineConfig,
    obstacles: Sequence[Any] = (),
    bases: Sequence[SE2Pose] = (),
    drift: DriftCorrection | None = None,
) -> ActuateResult:
    """Execute ``primitive``, computed at the stored pose ``element``; see :meth:`Pipeline.actuate`."""
    cfg = config.actuate
    try:
        found = base_pose_candidates(
            element, distance=cfg.stand_off, footprint=cfg.footprint, obstacles=obstacles
        )
    except InvalidInputError:  # a vertical normal: no "in front" on the floor
        found = []
    candidates = list(bases) + [b for b in found if b not in bases]
    last = ActuateResult(InteractionOutcome(OutcomeStatus.UNREACHABLE, "no free base pose"))
    for base in candidates[: cfg.max_base_tries]:
        moved = robot.move_base(base, timeout_s=config.timeout_s)
        if not moved.ok:
            last = ActuateResult(moved, base)
            continue
        seen: ElementPose | None = None
        if cfg.relocalize:
            looked, seen = relocalize_mapped(robot, element, base, observe=observe, config=config)
            if not looked:
                unseen = InteractionOutcome(
                    OutcomeStatus.UNREACHABLE, "cannot look at the switch from here"
                )
                last = ActuateResult(unseen, base)
                continue
        offset = None if seen is None else float(np.linalg.norm(seen.center - element.center))
        if seen is not None and drift is not None:
            seen = drift.update(seen, element)
        at, prim = (
            (element, primitive)
            if seen is None
            else (seen, shift_primitive(primitive, element, seen))
        )
        outcome = robot.execute(prim, at=at, timeout_s=config.timeout_s)
        robot.stow()
        last = ActuateResult(outcome, base, seen, offset)
        if outcome.status is not OutcomeStatus.UNREACHABLE:
            return last
    return last


def relocalize_mapped(
    robot: Robot, element: ElementPose, base: SE2Pose, *, observe: Observe, config: PipelineConfig
) -> tuple[bool, ElementPose | None]:
    """Re-find a mapped switch from ``base``; see :meth:`Pipeline.relocalize`."""
    cfg = config.actuate

    def look(expected: ElementPose, distance: float, radius: float) -> ElementPose | bool | None:
        """The nearest candidate within ``radius`` of ``expected``; ``False``: cannot look."""
        T = look_from_base(expected, base, distance=distance)
        if not robot.move_camera(T, timeout_s=config.timeout_s).ok:
            return False
        candidates = observe(robot.capture(config.camera))
        i = nearest_index([c.pose.center for c in candidates], expected.center, radius=radius)
        return None if i is None else candidates[i].pose

    wide = look(element, cfg.look_distance, cfg.search_radius)
    if isinstance(wide, ElementPose):
        close = look(wide, cfg.close_distance, 0.25 * cfg.search_radius)
    else:
        close = look(element, cfg.close_distance, cfg.search_radius)
        if not isinstance(close, ElementPose):
            logger.info("re-localising: switch not found; using the stored pose")
            return wide is not False or close is not False, None
    seen = close if isinstance(close, ElementPose) else wide
    assert isinstance(seen, ElementPose)
    offset = float(np.linalg.norm(seen.center - element.center))
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(seen.normal @ element.normal)))))
    if offset > cfg.max_offset or tilt > cfg.max_normal_deg:
        logger.info("re-localising: implausible offset %.2f m / %.0f°; ignored", offset, tilt)
        return True, None
    logger.debug("re-localised: offset %.3f m", offset)
    return True, seen
