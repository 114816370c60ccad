"""What the Pipeline's flows return: frozen results that keep every intermediate."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from spotlight.articulated import Articulation
from spotlight.pose import PoseEstimate
from spotlight.robot import InteractionOutcome, SE2Pose
from spotlight.types import BBox, Detection, ElementPose, MotionPrimitive, RGBDFrame

if TYPE_CHECKING:
    from spotlight.affordance import SwitchAffordance

__all__ = [
    "ActuateResult",
    "AffordResult",
    "Candidate",
    "InteractionResult",
    "LocateResult",
    "RefineResult",
    "Stage",
    "ViewResult",
]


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
    the close-ups stand back, see :func:`~spotlight._steps.close_up_distance`). ``estimate`` is
    the pose estimate with its quality (what robust averaging weighs views by).
    """

    detection: Detection
    bbox: BBox
    pose: ElementPose
    size: float = 0.0
    fov: float = 1.0
    estimate: PoseEstimate | None = None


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
    """Everything one ``operate`` or ``open`` call did. ``failed_stage`` is ``None`` on success.

    The intermediates are frozen records of their stage: ``locate`` (the coarse view's frame,
    detections and posed candidates), ``candidate`` (the one picked), ``refine`` (every close-up
    view, accepted or not, and the averaged pose), ``afford`` (the VLM crop, its answer and the
    primitives), ``outcomes`` (one per primitive executed) and, for ``open``, ``articulation``.
    Each is ``None`` (or empty) when the flow stopped before its stage.
    """

    target: Any
    locate: LocateResult | None = None
    candidate: Candidate | None = None
    refine: RefineResult | None = None
    afford: AffordResult | None = None
    outcomes: list[InteractionOutcome] = field(default_factory=list)
    articulation: Articulation | None = None  # open(): the door's or drawer's estimated motion
    failed_stage: Stage | None = None
    reason: str = ""
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """Whether every stage ran and every primitive was executed successfully."""
        return (
            self.failed_stage is None and bool(self.outcomes) and all(o.ok for o in self.outcomes)
        )


@dataclass(frozen=True, slots=True)
class ActuateResult:
    """What one :meth:`Pipeline.actuate` did: the last outcome, where the base stood, what it saw.

    ``observed`` is the switch's pose as re-found (``None`` when it was not, and the stored pose
    was used); ``offset`` its distance from the stored pose, m.
    """

    outcome: InteractionOutcome
    base: SE2Pose | None = None
    observed: ElementPose | None = None
    offset: float | None = None

    @property
    def ok(self) -> bool:
        """Whether the primitive was executed successfully."""
        return self.outcome.ok
