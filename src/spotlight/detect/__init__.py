"""Light-switch (and general) object detection: YOLOv8 in plain PyTorch.

Loads ultralytics ``.pt`` checkpoints without ultralytics and without running pickled code, and the
library's own ``.safetensors`` + JSON metadata format; ultralytics-equivalent letterbox, decoding and
(pure torch) NMS; optional reference post-filters; ONNX export and an onnxruntime backend.
Training lives in :mod:`spotlight.detect.train` (``train``, ``TrainConfig``, datasets) and the
metrics in :mod:`spotlight.detect.metrics`.

Examples:
    >>> import spotlight as sl  # doctest: +SKIP
    >>> det = sl.detect.YoloDetector.from_checkpoint("weights.pt")  # doctest: +SKIP
    >>> dets = det.detect(rgb, conf=0.25, iou=0.7, imgsz=640)  # doctest: +SKIP
"""

from __future__ import annotations

from spotlight.detect._checkpoint import load_checkpoint
from spotlight.detect._config import DetectConfig
from spotlight.detect._detector import YoloDetector
from spotlight.detect._model import build_model
from spotlight.detect._onnx import OnnxDetector
from spotlight.detect.train._evaluate import evaluate

__all__ = [
    "DetectConfig",
    "OnnxDetector",
    "YoloDetector",
    "build_model",
    "evaluate",
    "load_checkpoint",
]
