"""spotlight: find, understand and operate the functional elements of a home.

A re-implementation of *SpotLight: Robotic Scene Understanding through Interaction and
Affordance Detection*. ``import spotlight`` is light: every submodule (``spotlight.detect``,
``spotlight.sim`` ...) is imported when it is first used, so torch, open3d and the other heavy
parts load only when needed. The package root names the three entry points, ``Pipeline``,
``PipelineConfig`` and ``SceneGraph``; everything else lives in the submodule that owns it.
"""

from __future__ import annotations

import importlib
import logging
from typing import TYPE_CHECKING, Any

from spotlight._version import __version__

if TYPE_CHECKING:  # what the lazy __getattr__ below returns, for type checkers and IDEs
    from spotlight import affordance as affordance
    from spotlight import articulated as articulated
    from spotlight import bbox_refine as bbox_refine
    from spotlight import detect as detect
    from spotlight import errors as errors
    from spotlight import eval as eval
    from spotlight import explore as explore
    from spotlight import geometry as geometry
    from spotlight import lifting as lifting
    from spotlight import pipeline as pipeline
    from spotlight import pose as pose
    from spotlight import robot as robot
    from spotlight import scene_graph as scene_graph
    from spotlight import sim as sim
    from spotlight import types as types
    from spotlight import viz as viz
    from spotlight.pipeline import Pipeline as Pipeline
    from spotlight.pipeline import PipelineConfig as PipelineConfig
    from spotlight.scene_graph import SceneGraph as SceneGraph

__all__ = [
    "Pipeline",
    "PipelineConfig",
    "SceneGraph",
    "__version__",
]

logging.getLogger(__name__).addHandler(logging.NullHandler())

_SUBMODULES = {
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
