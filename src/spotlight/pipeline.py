"""The Pipeline: the thin composition of detection, box refinement, pose, affordance and action.

It owns no algorithm: every step calls a pure function of another module and keeps the
intermediates in a frozen result, so a failed attempt can be inspected and drawn
(``spotlight.viz``).
"""

from __future__ import annotations

import enum
import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from spotlight import affordance, bbox_refine, pose
from spotlight._steps import (
    close_up_distance,
    drive_near,
    execute_all,
    gaze_pose,
    horizontal_fov,
    metric_size,
    nearest_index,
    target_point,
    touches_border,
)
from spotlight.affordance import AffordanceConfig
from spotlight.bbox_refine import RefineConfig
from spotlight.detect import DetectConfig
from spotlight.errors import AffordanceError, InvalidInputError, PoseError, RobotError, VLMError
from spotlight.geometry import HAND_CAMERA, look_at
from spotlight.pose import PoseConfig
from spotlight.robot import InteractionOutcome, OutcomeStatus, Robot
from spotlight.types import (
    BBox,
    Detection,
    ElementPose,
    MotionPrimitive,
    RGBDFrame,
    SupportsDetect,
)

if TYPE_CHECKING:
    from spotlight.affordance import SwitchAffordance, VLMClient

__all__ = [
    "AffordResult",
    "Candidate",
    "InteractionResult",
    "LocateResult",
    "Pipeline",
    "PipelineConfig",
    "RefineResult",
    "Stage",
    "ViewResult",
]

logger = logging.getLogger(__name__)


class PipelineConfig(BaseModel):
    """Everything the Pipeline decides; the paper's values are the defaults where it has one.

    Load with :meth:`from_file` (JSON) or build in code; nested configs mirror the keyword
    arguments of the functions they feed.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")
    camera: str = HAND_CAMERA
    locate_detect: DetectConfig = Field(
        DetectConfig(), description="detection in the coarse (far) view"
    )
    detect: DetectConfig = Field(
        DetectConfig(),
        description="detection in the close-ups; 640 px, the default model's native scale (the six "
        "experiments at 640 against 320: CF 100 / 98.9 %, CF-1R 95.6 / 93.3 %, the others equal)",
    )
    refine_boxes: bool = True
    refine: RefineConfig = RefineConfig()
    pose: PoseConfig = PoseConfig()
    affordance: AffordanceConfig = AffordanceConfig()
    viewpoints: int = Field(4, ge=1, le=32, description="close-up refinement views (paper: 4)")
    view_distance: float = Field(
        0.3, gt=0.0, le=2.0, description="camera-to-element distance of the close-up views, m"
    )
    view_fill: float = Field(
        0.3,
        gt=0.0,
        le=1.0,
        description="close-ups stand back so the element spans at most this share of the image width "
        "(a four-gang plate otherwise fills the view and the detector boxes one gang)",
    )
    view_radius: float = Field(
        0.05,
        gt=0.0,
        description="a view is accepted within this distance of the coarse pose, m (paper: 5 cm)",
    )
    max_tries: int = Field(
        5, ge=1, le=20, description="repeat the views while none was accepted (paper: 5)"
    )
    reanchor_radius: float | None = Field(
        0.15,
        gt=0.0,
        description="when no view is within view_radius of the coarse pose, accept the views that "
        "agree with each other within view_radius and lie within this distance of it (odometry "
        "drift between the coarse look and the close-ups), m; None: the paper's gate only",
    )
    averaging: Literal["mean", "robust"] = "robust"
    stand_off: float = Field(
        0.9, gt=0.0, le=5.0, description="base distance in front of the element for close-ups, m"
    )
    target_radius: float = Field(
        0.2, gt=0.0, description="a candidate matches the target within this radius, m"
    )
    crop_margin: float = Field(
        0.25, ge=0.0, le=3.0, description="crop for the VLM: box grown by this fraction per side"
    )
    press_offset: float = Field(
        0.015, gt=0.0, le=0.1, description="offset of eccentric presses from a button centre, m"
    )
    timeout_s: float = Field(15.0, gt=0.0, description="timeout of each robot motion, s")
    approach_distance: float = Field(
        1.5, gt=0.0, le=5.0, description="base distance from the element for the coarse look, m"
    )
    camera_height: float = Field(
        1.1, gt=0.0, le=3.0, description="hand-camera height for the coarse look, m"
    )
    camera_forward: float = Field(
        0.45,
        ge=0.0,
        le=1.5,
        description="hand camera ahead of the base centre for the coarse look, m",
    )

    @classmethod
    def from_file(cls, path: str | Path) -> PipelineConfig:
        """Read a JSON config file.

        Raises:
            InvalidInputError: If the file is missing or a field is invalid (the message names it).
        """
        p = Path(path)
        if not p.is_file():
            raise InvalidInputError(f"path: no config file at {p.resolve()}", argument="path")
        try:
            return cls.model_validate_json(p.read_text())
        except ValidationError as exc:
            raise InvalidInputError(f"{p}: {exc}", argument="path") from exc


class Stage(str, enum.Enum):
    """Where an attempt failed, in the paper's taxonomy plus the interaction itself."""

    DETECTION = "detection"
    REFINEMENT = "refinement"
    AFFORDANCE = "affordance"
    INTERACTION = "interaction"


@dataclass(frozen=True, slots=True)
class Candidate:
    """A detected element: its detection, the (refined) box, its pose from that frame and its size.

    ``size`` is the larger side of the box in metres at the element's depth; ``fov`` the
    horizontal field of view of the camera that saw it, radians (together they set how far
    the close-ups stand back, see :func:`~spotlight._steps.close_up_distance`).
    """

    detection: Detection
    bbox: BBox
    pose: ElementPose
    size: float = 0.0
    fov: float = 1.0


@dataclass(frozen=True, slots=True)
class LocateResult:
    """The coarse view: its frame, raw detections and the candidates that got a pose."""

    frame: RGBDFrame
    detections: list[Detection]
    candidates: list[Candidate]


@dataclass(frozen=True, slots=True)
class ViewResult:
    """One close-up view: where the camera went, what it saw, and whether it was accepted."""

    outcome: InteractionOutcome
    frame: RGBDFrame | None
    candidate: Candidate | None
    accepted: bool
    candidates: tuple[Candidate, ...] = ()  # everything the view saw, accepted or not


@dataclass(frozen=True, slots=True)
class RefineResult:
    """All close-up views and their average; ``pose`` is ``None`` when no view was accepted."""

    views: list[ViewResult]
    pose: ElementPose | None
    best: ViewResult | None


@dataclass(frozen=True, slots=True)
class AffordResult:
    """The VLM's answer for the best close-up crop and the primitives it maps to."""

    crop: Any
    affordance: SwitchAffordance
    primitives: list[MotionPrimitive]


@dataclass(frozen=True, slots=True)
class InteractionResult:
    """Everything one ``operate`` call did. ``failed_stage`` is ``None`` on success."""

    target: Any
    locate: LocateResult | None = None
    candidate: Candidate | None = None
    refine: RefineResult | None = None
    afford: AffordResult | None = None
    outcomes: list[InteractionOutcome] = field(default_factory=list)
    failed_stage: Stage | None = None
    reason: str = ""
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """Whether every stage ran and every primitive was executed successfully."""
        return (
            self.failed_stage is None and bool(self.outcomes) and all(o.ok for o in self.outcomes)
        )


class _StageFailedError(Exception):
    def __init__(self, stage: Stage, reason: str) -> None:
        super().__init__(reason)
        self.stage, self.reason = stage, reason


@dataclass(frozen=True)
class Pipeline:
    """Compose the modules to find, understand and operate a functional element.

    Args:
        config: A :class:`PipelineConfig`.
        detector: A ``YoloDetector`` (or anything with its ``detect``: :class:`SupportsDetect`).
        vlm: A :class:`~spotlight.affordance.VLMClient`.
    """

    config: PipelineConfig
    detector: SupportsDetect
    vlm: VLMClient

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
        detections = self.detector.detect(frame.rgb, **(detect or self.config.detect).model_dump())
        candidates = []
        for det in detections:
            box = self._refined(frame, det.bbox)
            try:
                element = pose.estimate_pose(frame, box, config=self.config.pose).pose
            except PoseError as exc:
                logger.debug("no pose for %s: %s", box, exc)
                continue
            size = metric_size(frame, box, element.center)
            candidates.append(Candidate(det, box, element, size, horizontal_fov(frame.intrinsics)))
        return detections, candidates

    def _refined(self, frame: RGBDFrame, box: BBox) -> BBox:
        if not self.config.refine_boxes:
            return box
        return bbox_refine.refine_bbox(frame.rgb, box, config=self.config.refine).box

    def approach(self, robot: Robot, target: Any) -> InteractionOutcome:
        """Drive to ``approach_distance`` in front of a known element and aim the camera at it (coarse look)."""
        element = target if isinstance(target, ElementPose) else getattr(target, "pose", None)
        if not isinstance(element, ElementPose):
            raise InvalidInputError(
                "target: approach needs an ElementPose (centre and normal)", argument="target"
            )
        moved, base = drive_near(
            robot, element, distance=self.config.approach_distance, timeout_s=self.config.timeout_s
        )
        if not moved.ok:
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
        poses = [v.candidate.pose for v in accepted if v.candidate is not None]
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
        timings: dict[str, float] = {}
        parts: dict[str, Any] = {}
        try:
            self._operate(robot, point, parts, timings)
        except _StageFailedError as exc:
            _safe_stow(robot)
            logger.info(
                "operate %s failed at %s: %s", point.round(3).tolist(), exc.stage.value, exc.reason
            )
            return InteractionResult(
                target, **parts, failed_stage=exc.stage, reason=exc.reason, timings_s=timings
            )
        _safe_stow(robot)
        return InteractionResult(target, **parts, timings_s=timings)

    def _operate(
        self, robot: Robot, point: Any, parts: dict[str, Any], timings: dict[str, float]
    ) -> None:
        with _stage(Stage.DETECTION, timings):
            parts["locate"], parts["candidate"] = located, candidate = self._find(robot, point)
            # missed, or cut by the image border: look straight at it and locate again (the
            # detector's own box says whether it was cut; box refinement may pull a cut box
            # off the border without seeing the rest of the element); if the second look
            # misses what the first one cut, go on with the cut one (the close-ups re-detect it)
            if candidate is None or touches_border(candidate.detection.bbox, located.frame.shape):
                first = located, candidate
                aim = point if candidate is None else candidate.pose.center
                robot.move_camera(look_at(located.frame.T_world_camera.translation, aim))
                parts["locate"], parts["candidate"] = located, candidate = self._find(robot, point)
                if candidate is None and first[1] is not None:
                    parts["locate"], parts["candidate"] = located, candidate = first
            if candidate is None:
                raise _StageFailedError(Stage.DETECTION, "no candidate near the target")
        with _stage(Stage.REFINEMENT, timings):
            parts["refine"] = refined = self.refine(robot, candidate)
            if refined.pose is None or refined.best is None:
                raise _StageFailedError(Stage.REFINEMENT, "no close-up view was accepted")
        with _stage(Stage.AFFORDANCE, timings):
            parts["afford"] = afforded = self.afford(refined.best, refined.pose)
        with _stage(Stage.INTERACTION, timings):
            parts["outcomes"] = outcomes = execute_all(
                robot, afforded.primitives, refined.pose, timeout_s=self.config.timeout_s
            )
            failed = [o for o in outcomes if not o.ok]
            if failed:
                raise _StageFailedError(Stage.INTERACTION, failed[0].reason)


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


def _best_view(views: list[ViewResult]) -> ViewResult:
    """The accepted view whose box is largest (the closest, sharpest look)."""
    return max(views, key=lambda v: v.candidate.bbox.area if v.candidate else 0.0)


def _check(outcome: InteractionOutcome) -> None:
    if not outcome.ok:
        raise _StageFailedError(Stage.REFINEMENT, f"base move failed: {outcome.reason}")


_STAGE_ERRORS = (RobotError, PoseError, VLMError, AffordanceError, InvalidInputError)


@contextmanager
def _stage(stage: Stage, timings: dict[str, float]) -> Iterator[None]:
    """Time a stage and turn the errors it may raise into a stage failure."""
    t0 = time.perf_counter()
    try:
        yield
    except _STAGE_ERRORS as exc:
        raise _StageFailedError(stage, f"{type(exc).__name__}: {exc}") from exc
    finally:
        timings[stage.value] = time.perf_counter() - t0


def _safe_stow(robot: Robot) -> None:
    try:
        outcome = robot.stow()
    except RobotError as exc:
        logger.warning("stow failed: %s", exc)
        return
    if outcome.status is not OutcomeStatus.SUCCESS:
        logger.warning("stow failed: %s", outcome.reason)
