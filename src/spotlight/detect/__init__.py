"""Light-switch (and general) object detection: YOLOv8 in plain PyTorch.

Loads ultralytics ``.pt`` checkpoints without ultralytics and without running pickled code, and the
library's own ``.safetensors`` + JSON metadata format; ultralytics-equivalent letterbox, decoding and
(pure torch) NMS; optional reference post-filters; ONNX export and an onnxruntime backend.
Importing the package is light: torch loads with the first detector, model or checkpoint.
Training lives in :mod:`spotlight.detect.train` (``train``, ``TrainConfig``, datasets) and the
metrics in :mod:`spotlight.detect.metrics`.

Examples:
    >>> import spotlight as sl  # doctest: +SKIP
    >>> det = sl.detect.YoloDetector.from_checkpoint("weights.pt")  # doctest: +SKIP
    >>> dets = det.detect(rgb, conf=0.25, iou=0.7, imgsz=640)  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from spotlight.detect._config import DetectConfig
from spotlight.detect._limits import LoadLimits

if TYPE_CHECKING:  # loaded on first use (torch): what __getattr__ below returns
    from spotlight.detect._checkpoint import load_checkpoint as load_checkpoint
    from spotlight.detect._detector import YoloDetector as YoloDetector
    from spotlight.detect._model import build_model as build_model
    from spotlight.detect._onnx import OnnxDetector as OnnxDetector
    from spotlight.detect.train._evaluate import evaluate as evaluate

__all__ = [
    "DetectConfig",
    "LoadLimits",
    "OnnxDetector",
    "YoloDetector",
    "build_model",
    "evaluate",
    "load_checkpoint",
]

_LAZY = {
    "OnnxDetector": "spotlight.detect._onnx",
    "YoloDetector": "spotlight.detect._detector",
    "build_model": "spotlight.detect._model",
    "evaluate": "spotlight.detect.train._evaluate",
    "load_checkpoint": "spotlight.detect._checkpoint",
}


def __getattr__(name: str) -> Any:
    """Import the torch-backed names on first use, so configs load without torch."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'spotlight.detect' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
