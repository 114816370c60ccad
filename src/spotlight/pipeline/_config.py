"""The Pipeline's configuration: one validated object, a nested config per operator and flow."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from spotlight._config import FrozenConfig
from spotlight.affordance import AffordanceConfig
from spotlight.bbox_refine import RefineConfig
from spotlight.detect import DetectConfig
from spotlight.errors import InvalidInputError
from spotlight.pose import PoseConfig
from spotlight.robot import HAND_CAMERA

__all__ = ["ActuateConfig", "OpenConfig", "PipelineConfig"]


class ActuateConfig(FrozenConfig):
    """How :meth:`Pipeline.actuate` reaches a mapped switch, re-finds it and executes a primitive."""

    stand_off: float = Field(
        0.75, gt=0.0, le=3.0, description="preferred base distance from the switch, m"
    )
    footprint: float = Field(
        0.3, ge=0.0, le=1.0, description="base footprint radius that obstacles must clear, m"
    )
    max_base_tries: int = Field(12, ge=1, le=100, description="most base motions per actuation")
    relocalize: bool = Field(True, description="re-find the switch before executing")
    look_distance: float = Field(
        0.9, gt=0.0, le=3.0, description="camera distance of the first, wide look, m"
    )
    close_distance: float = Field(
        0.45, gt=0.0, le=2.0, description="camera distance of the close look, m"
    )
    search_radius: float = Field(
        0.3,
        gt=0.0,
        le=2.0,
        description="a detection counts as the switch within this distance of the stored pose, m",
    )
    max_offset: float = Field(
        0.6, gt=0.0, description="largest accepted offset of the re-found switch, m"
    )
    max_normal_deg: float = Field(
        30.0, gt=0.0, le=90.0, description="largest accepted tilt of the re-found normal, degrees"
    )


class OpenConfig(FrozenConfig):
    """How :meth:`Pipeline.open` looks at a door or drawer, grasps its handle and opens it."""

    view_distance: float = Field(
        2.8, gt=0.0, le=6.0, description="base distance of the far look (the whole leaf in view), m"
    )
    view_height: float = Field(1.3, gt=0.0, le=3.0, description="camera height of the far look, m")
    camera_forward: float = Field(
        0.3, ge=0.0, le=1.5, description="hand camera ahead of the base centre, m"
    )
    grasp_distance: float = Field(
        0.75, gt=0.0, le=2.0, description="base distance from the handle while opening, m"
    )
    handle_context: float = Field(
        3.0,
        gt=1.0,
        le=10.0,
        description="the close-up's front region: the handle box grown by this factor",
    )
    angle: float = Field(
        1.5707963267948966, gt=0.0, le=3.141592653589793, description="door opening angle, rad"
    )
    distance: float = Field(0.3, gt=0.0, le=1.0, description="drawer pull distance, m")
    steps: int = Field(6, ge=1, le=100, description="trajectory waypoints after the grasp")
    target_radius: float = Field(
        0.3, gt=0.0, description="a handle matches the target within this radius, m"
    )
    handle_labels: tuple[str, ...] = ("handle",)
    front_labels: tuple[str, ...] = ("door", "drawer", "front")
    timeout_s: float = Field(30.0, gt=0.0, description="timeout of the opening motion, s")


class PipelineConfig(FrozenConfig):
    """Everything the Pipeline decides; the paper's values are the defaults where it has one.

    Load with :meth:`from_file` (JSON) or build in code; nested configs mirror the keyword
    arguments of the functions they feed.
    """

    camera: str = HAND_CAMERA
    locate_detect: DetectConfig = Field(
        DetectConfig(), description="detection in the coarse (far) view"
    )
    detect: DetectConfig = Field(
        DetectConfig(),
        description="detection in the close-ups; 640 px, the default model's native scale (the six "
        "experiments at 640 against 320: CF 100 / 98.9 %, CF-1R 95.6 / 93.3 %, the others equal)",
    )
    tile_beyond: float | None = Field(
        1.0,
        gt=0.0,
        description="a view whose median depth is at least this far is detected in native-scale "
        "tiles (DetectConfig.tile, or its imgsz) plus a whole-frame pass; nearer views (close-ups) "
        "in one pass at imgsz; m; None: the DetectConfig as given",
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

    actuate: ActuateConfig = ActuateConfig()
    open: OpenConfig = OpenConfig()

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
            data = p.read_bytes()
        except OSError as exc:
            raise InvalidInputError(f"path: cannot read {p}: {exc}", argument="path") from exc
        try:
            return cls.model_validate_json(data)  # bytes: invalid UTF-8 is a validation error
        except InvalidInputError as exc:
            raise InvalidInputError(f"{p}: {exc}", argument=exc.argument) from exc
