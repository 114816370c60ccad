"""The Pipeline class: thin methods over the switch flow here and the flows of its siblings."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from spotlight import affordance, bbox_refine, pose
from spotlight._steps import (
    close_up_distance,
    horizontal_fov,
    metric_size,
    nearest_index,
    target_point,
    touches_border,
)
from spotlight.detect import DetectConfig
from spotlight.errors import InvalidInputError, PoseError
from spotlight.geometry import look_at
from spotlight.pipeline._actuate import actuate_mapped, relocalize_mapped
from spotlight.pipeline._config import PipelineConfig
from spotlight.pipeline._open import open_front
from spotlight.pipeline._results import (
    ActuateResult,
    AffordResult,
    Candidate,
    InteractionResult,
    LocateResult,
    RefineResult,
    Stage,
    ViewResult,
)
from spotlight.pipeline._stages import StageFailedError, safe_stow, stage
from spotlight.pipeline._view_scale import detect_kwargs
from spotlight.robot import InteractionOutcome, Robot, SE2Pose, SupportsTrajectory
from spotlight.robot.motion import DriftCorrection, drive_near, execute_all, gaze_pose
from spotlight.types import BBox, Detection, ElementPose, MotionPrimitive, RGBDFrame, SupportsDetect

if TYPE_CHECKING:
    from spotlight.affordance import VLMClient

__all__ = ["Pipeline"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Pipeline:
    """Compose the modules to find, understand and operate a functional element.

    Args:
        config: A :class:`PipelineConfig`.
        detector: A ``YoloDetector`` (or anything with its ``detect``: :class:`SupportsDetect`).
        vlm: A :class:`~spotlight.affordance.VLMClient`.
        articulated_detector: The detector of door/drawer fronts and handles :meth:`open` uses
            (labels ``config.open.handle_labels`` / ``front_labels``); ``None``: no doors.
    """

    config: PipelineConfig
    detector: SupportsDetect
    vlm: VLMClient
    articulated_detector: SupportsDetect | None = None

    @classmethod
    def default(cls, *, vlm: VLMClient, config: PipelineConfig | None = None) -> Pipeline:
        """The packaged default detector, the improved refinement and robust averaging."""
        from spotlight.detect import YoloDetector

        return cls(config or PipelineConfig(), YoloDetector.default(), vlm)

    def observe(
        self, frame: RGBDFrame, *, detect: DetectConfig | None = None
    ) -> tuple[list[Detection], list[Candidate]]:
        """Detect in one frame, refine each box (if configured) and estimate its pose.

        ``detect`` overrides the close-up detection settings (``config.detect``).
        """
        kw = detect_kwargs(frame, detect or self.config.detect, tile_beyond=self.config.tile_beyond)
        detections = self.detector.detect(frame.rgb, **kw)
        candidates = []
        for det in detections:
            box = self._refined(frame, det.bbox)
            try:
                estimate = pose.estimate_pose(frame, box, config=self.config.pose)
            except PoseError as exc:
                logger.debug("no pose for %s: %s", box, exc)
                continue
            size = metric_size(frame, box, estimate.pose.center)
            fov = horizontal_fov(frame.intrinsics)
            candidates.append(Candidate(det, box, estimate.pose, size, fov, estimate))
        return detections, candidates

    def _refined(self, frame: RGBDFrame, box: BBox) -> BBox:
        if not self.config.refine_boxes:
            return box
        return bbox_refine.refine_bbox(frame.rgb, box, config=self.config.refine).box

    def approach(self, robot: Robot, target: Any) -> InteractionOutcome:
        """Drive to ``approach_distance`` in front of a known element and aim the camera at it (coarse look)."""
        element = _element_pose(target, "approach")
        moved, base = drive_near(
            robot, element, distance=self.config.approach_distance, timeout_s=self.config.timeout_s
        )
        if not moved.ok or base is None:
            return moved
        T = gaze_pose(
            base,
            element.center,
            height=self.config.camera_height,
            forward=self.config.camera_forward,
        )
        return robot.move_camera(T, timeout_s=self.config.timeout_s)

    def locate(self, robot: Robot) -> LocateResult:
        """Coarse detection from the robot's current camera view."""
        frame = robot.capture(self.config.camera)
        detections, candidates = self.observe(frame, detect=self.config.locate_detect)
        logger.info("located %d candidates (%d detections)", len(candidates), len(detections))
        return LocateResult(frame, detections, candidates)

    def refine(self, robot: Robot, candidate: Candidate) -> RefineResult:
        """Close-up views around a candidate, gated by distance to it, then averaged."""
        cfg = self.config
        _check(
            drive_near(robot, candidate.pose, distance=cfg.stand_off, timeout_s=cfg.timeout_s)[0]
        )
        views: list[ViewResult] = []
        for _ in range(cfg.max_tries):
            views += [self._view(robot, T, candidate.pose) for T in self._viewpoints(candidate)]
            if not any(v.accepted for v in views) and cfg.reanchor_radius is not None:
                views = _reanchor(views, candidate.pose, cfg.view_radius, cfg.reanchor_radius)
            if any(v.accepted for v in views):
                break
        accepted = [v for v in views if v.accepted and v.candidate is not None]
        if not accepted:
            return RefineResult(views, None, None)
        poses = [v.candidate.estimate or v.candidate.pose for v in accepted if v.candidate]
        averaged = pose.average_poses(poses, method=cfg.averaging, reference=candidate.pose)
        return RefineResult(views, averaged, _best_view(accepted))

    def _viewpoints(self, candidate: Candidate) -> list[Any]:
        cfg = self.config
        distance = close_up_distance(
            candidate.size, candidate.fov, fill=cfg.view_fill, minimum=cfg.view_distance
        )
        return pose.refinement_viewpoints(candidate.pose, cfg.viewpoints, distance=distance)

    def _view(self, robot: Robot, T_world_camera: Any, coarse: ElementPose) -> ViewResult:
        outcome = robot.move_camera(T_world_camera, timeout_s=self.config.timeout_s)
        if not outcome.ok:
            return ViewResult(outcome, None, None, False)
        frame = robot.capture(self.config.camera)
        _, candidates = self.observe(frame)
        gate = pose.gate_view(
            coarse, [c.pose for c in candidates], max_distance=self.config.view_radius
        )
        return ViewResult(
            outcome,
            frame,
            candidates[gate.index] if gate.accepted else None,
            gate.accepted,
            tuple(candidates),
        )

    def _find(self, robot: Robot, point: Any) -> tuple[LocateResult, Candidate | None]:
        """Locate, and pick the candidate nearest ``point`` within ``target_radius``."""
        located = self.locate(robot)
        centers = [c.pose.center for c in located.candidates]
        i = nearest_index(centers, point, radius=self.config.target_radius)
        return located, None if i is None else located.candidates[i]

    def afford(self, view: ViewResult, element_pose: ElementPose) -> AffordResult:
        """Ask the VLM what the element in the best view affords and map it to primitives."""
        if view.frame is None or view.candidate is None:
            raise InvalidInputError("view: has no frame or candidate", argument="view")
        crop = affordance.crop_image(
            view.frame.rgb, view.candidate.bbox, margin=self.config.crop_margin
        )
        aff = affordance.predict_affordance(
            self.vlm, crop, config=self.config.affordance
        ).affordance
        prims = affordance.motion_primitives(aff, element_pose, offset=self.config.press_offset)
        return AffordResult(crop, aff, prims)

    def operate(self, robot: Robot, target: Any) -> InteractionResult:
        """Locate, refine, afford and execute on the element nearest ``target`` (a world point or pose).

        Never raises for a failure of the robot, the detector or the VLM: the result names the
        stage that failed, and the robot is stowed.
        """
        point = target_point(target)
        return _run(
            robot,
            target,
            lambda parts, timings: _operate_switch(self, robot, point, parts, timings),
        )

    def actuate(
        self,
        robot: Robot,
        element: ElementPose,
        primitive: MotionPrimitive,
        *,
        obstacles: Sequence[Any] = (),
        bases: Sequence[SE2Pose] = (),
        drift: DriftCorrection | None = None,
    ) -> ActuateResult:
        """Execute ``primitive``, computed at the stored pose ``element``, on a switch a map knows.

        Base poses facing the switch are tried in turn (``bases`` first, e.g. the one that worked
        last time, then :func:`~spotlight.robot.motion.base_pose_candidates` at
        ``config.actuate.stand_off`` clear of ``obstacles``). From the first one reached, the
        switch is re-found (:meth:`relocalize`), the primitive moved by the offset
        (:func:`~spotlight.robot.motion.shift_primitive`), executed, and the arm stowed; a base
        from which the primitive is out of reach gives way to the next. With ``drift`` every
        re-found switch also corrects the drift estimate (``robot`` is then its
        :class:`~spotlight.robot.motion.DriftCorrectedRobot`).

        Raises:
            RobotError: Whatever the robot raises propagates.
        """
        return actuate_mapped(
            robot,
            element,
            primitive,
            observe=self._candidates,
            config=self.config,
            obstacles=obstacles,
            bases=bases,
            drift=drift,
        )

    def relocalize(
        self, robot: Robot, element: ElementPose, base: SE2Pose
    ) -> tuple[bool, ElementPose | None]:
        """Re-find a mapped switch from the base at ``base``: a wide look, then a close one.

        Each look aims the hand camera at the switch
        (:func:`~spotlight.robot.motion.look_from_base`), runs :meth:`observe` and keeps the
        candidate nearest where the switch is expected, within ``config.actuate.search_radius``
        (a quarter of it for the close look, centred on what the wide look found).

        Returns:
            Whether the camera could look at all, and the switch's pose as seen now (``None``
            when it was not found, or found implausibly far or tilted from ``element``).
        """
        return relocalize_mapped(robot, element, base, observe=self._candidates, config=self.config)

    def _candidates(self, frame: RGBDFrame) -> list[Candidate]:
        return self.observe(frame)[1]

    def open(self, robot: Robot, target: Any) -> InteractionResult:
        """Open the door or drawer whose handle a map puts at ``target`` (an ElementPose).

        A far look at the whole front finds the handle and its front (``articulated_detector``),
        :func:`~spotlight.articulated.estimate_articulation` gives the hinge or the pull axis,
        the base drives within reach, a close look re-locates the handle
        (:func:`~spotlight.articulated.locate_handle`) and the robot follows
        :func:`~spotlight.articulated.opening_trajectory`. Never raises for a failure of the
        robot, the detector or the estimation: the result names the stage (``REFINEMENT`` for
        the articulation) and the robot is stowed.

        Raises:
            InvalidInputError: If the pipeline has no ``articulated_detector``, the robot is not
                :class:`~spotlight.robot.SupportsTrajectory`, or ``target`` is not a pose.
        """
        if self.articulated_detector is None:
            raise InvalidInputError(
                "articulated_detector: open needs a door/drawer and handle detector",
                argument="articulated_detector",
            )
        if not isinstance(robot, SupportsTrajectory):
            raise InvalidInputError(
                "robot: open needs a robot with follow_trajectory (SupportsTrajectory)",
                argument="robot",
            )
        handle = _element_pose(target, "open")
        return _run(
            robot,
            target,
            lambda parts, timings: open_front(
                robot,
                handle,
                detector=self.articulated_detector,  # type: ignore[arg-type]
                config=self.config,
                parts=parts,
                timings=timings,
            ),
        )


def _operate_switch(
    pipe: Pipeline, robot: Robot, point: Any, parts: dict[str, Any], timings: dict[str, float]
) -> None:
    """The stages of :meth:`Pipeline.operate`; fills ``parts`` and ``timings`` as it goes."""
    with stage(Stage.DETECTION, timings):
        parts["locate"], parts["candidate"] = located, candidate = pipe._find(robot, point)
        # missed, or cut by the image border: look straight at it and locate again (the
        # detector's own box says whether it was cut; box refinement may pull a cut box
        # off the border without seeing the rest of the element); if the second look
        # misses what the first one cut, go on with the cut one (the close-ups re-detect it)
        if candidate is None or touches_border(candidate.detection.bbox, located.frame.shape):
            first = located, candidate
            aim = point if candidate is None else candidate.pose.center
            robot.move_camera(look_at(located.frame.T_world_camera.translation, aim))
            parts["locate"], parts["candidate"] = located, candidate = pipe._find(robot, point)
            if candidate is None and first[1] is not None:
                parts["locate"], parts["candidate"] = located, candidate = first
        if candidate is None:
            raise StageFailedError(Stage.DETECTION, "no candidate near the target")
    with stage(Stage.REFINEMENT, timings):
        parts["refine"] = refined = pipe.refine(robot, candidate)
        if refined.pose is None or refined.best is None:
            raise StageFailedError(Stage.REFINEMENT, "no close-up view was accepted")
    with stage(Stage.AFFORDANCE, timings):
        parts["afford"] = afforded = pipe.afford(refined.best, refined.pose)
    with stage(Stage.INTERACTION, timings):
        parts["outcomes"] = outcomes = execute_all(
            robot, afforded.primitives, refined.pose, timeout_s=pipe.config.timeout_s
        )
        failed = [o for o in outcomes if not o.ok]
        if failed:
            raise StageFailedError(Stage.INTERACTION, failed[0].reason)


def _run(
    robot: Robot, target: Any, flow: Callable[[dict[str, Any], dict[str, float]], None]
) -> InteractionResult:
    """Run a flow that fills result parts and stage timings; a stage failure ends it, named."""
    timings: dict[str, float] = {}
    parts: dict[str, Any] = {}
    try:
        flow(parts, timings)
    except StageFailedError as exc:
        safe_stow(robot)
        at = target_point(target).round(3).tolist()
        logger.info("interaction at %s failed at %s: %s", at, exc.stage.value, exc.reason)
        return InteractionResult(
            target, **parts, failed_stage=exc.stage, reason=exc.reason, timings_s=timings
        )
    safe_stow(robot)
    return InteractionResult(target, **parts, timings_s=timings)


def _reanchor(
    views: list[ViewResult], coarse: ElementPose, radius: float, search_radius: float
) -> list[ViewResult]:
    """``views`` with those that agree with each other accepted (:func:`pose.consensus_gate`)."""
    picks = pose.consensus_gate(
        coarse,
        [[c.pose for c in v.candidates] for v in views],
        max_distance=radius,
        search_radius=search_radius,
    )
    if any(k is not None for k in picks):
        logger.info("no view within %.3f m of the coarse pose; re-anchored on %d agreeing views",
                    radius, sum(k is not None for k in picks))  # fmt: skip
    return [
        v if k is None else replace(v, candidate=v.candidates[k], accepted=True)
        for v, k in zip(views, picks, strict=True)
    ]


def _element_pose(target: Any, verb: str) -> ElementPose:
    """``target`` as an ElementPose (itself or its ``.pose``).

    Raises:
        InvalidInputError: If it is neither.
    """
    element = target if isinstance(target, ElementPose) else getattr(target, "pose", None)
    if not isinstance(element, ElementPose):
        raise InvalidInputError(
            f"target: {verb} needs an ElementPose (centre and normal)", argument="target"
        )
    return element


def _best_view(views: list[ViewResult]) -> ViewResult:
    """The accepted view whose box is largest (the closest, sharpest look)."""
    return max(views, key=lambda v: v.candidate.bbox.area if v.candidate else 0.0)


def _check(outcome: InteractionOutcome) -> None:
    if not outcome.ok:
        raise StageFailedError(Stage.REFINEMENT, f"base move failed: {outcome.reason}")
