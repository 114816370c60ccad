"""spotlight: find, understand and operate the functional elements of a home.

A re-implementation of *SpotLight: Robotic Scene Understanding through Interaction and
Affordance Detection*. ``import spotlight`` is light: torch, open3d and the other heavy
parts are imported only when the submodule that needs them is first used
(``spotlight.detect``, ``spotlight.sim`` ...).
"""

from __future__ import annotations

import importlib
import logging
from typing import TYPE_CHECKING, Any

from spotlight import errors, geometry, types
from spotlight._version import __version__
from spotlight.errors import (
    InvalidInputError,
    SpotlightError,
)
from spotlight.geometry import CameraIntrinsics, Transform
from spotlight.types import BBox, Detection, ElementPose, MotionPrimitive, MotionType, RGBDFrame

if TYPE_CHECKING:
    from spotlight import (
        affordance,
        articulated,
        bbox_refine,
        detect,
        eval,
        explore,
        lifting,
        pipeline,
        pose,
        robot,
        scene_graph,
        sim,
        viz,
    )
    from spotlight.pipeline import Pipeline, PipelineConfig
    from spotlight.scene_graph import SceneGraph

__all__ = [
    "BBox",
    "CameraIntrinsics",
    "Detection",
    "ElementPose",
    "InvalidInputError",
    "MotionPrimitive",
    "MotionType",
    "Pipeline",
    "PipelineConfig",
    "RGBDFrame",
    "SceneGraph",
    "SpotlightError",
    "Transform",
    "__version__",
    "affordance",
    "articulated",
    "bbox_refine",
    "detect",
    "errors",
    "eval",
    "explore",
    "geometry",
    "lifting",
    "pipeline",
    "pose",
    "robot",
    "scene_graph",
    "sim",
    "types",
    "viz",
]

logging.getLogger(__name__).addHandler(logging.NullHandler())

_SUBMODULES = {
    "affordance",
    "articulated",
    "bbox_refine",
    "detect",
    "eval",
    "explore",
    "lifting",
    "pipeline",
    "pose",
    "robot",
    "scene_graph",
    "sim",
    "viz",
}
_LAZY_NAMES = {
    "Pipeline": "spotlight.pipeline",
    "PipelineConfig": "spotlight.pipeline",
    "SceneGraph": "spotlight.scene_graph",
}


def __getattr__(name: str) -> Any:
    """Import submodules and heavy public names on first use."""
    if name in _SUBMODULES:
        return importlib.import_module(f"spotlight.{name}")
    if name in _LAZY_NAMES:
        return getattr(importlib.import_module(_LAZY_NAMES[name]), name)
    raise AttributeError(f"module 'spotlight' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
