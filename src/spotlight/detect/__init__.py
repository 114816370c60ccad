"""Light-switch (and general) object detection: YOLOv8 in plain PyTorch.

Loads ultralytics ``.pt`` checkpoints without ultralytics and without running pickled code, and the
library's own ``.safetensors`` + JSON metadata format; ultralytics-equivalent letterbox, decoding and
(pure torch) NMS; optional reference post-filters; ONNX export and an onnxruntime backend.

Examples:
    >>> import spotlight as sl  # doctest: +SKIP
    >>> det = sl.detect.YoloDetector.from_checkpoint("weights.pt")  # doctest: +SKIP
    >>> dets = det.detect(rgb, conf=0.25, iou=0.7, imgsz=640)  # doctest: +SKIP
"""

from __future__ import annotations

# Training / evaluation names (train, evaluate, metrics) are exported below by their module owner.
from spotlight.detect import metrics
from spotlight.detect._checkpoint import LoadedCheckpoint, load_checkpoint, read_torch_pickle
from spotlight.detect._config import DetectConfig
from spotlight.detect._detector import YoloDetector
from spotlight.detect._model import ModelConfig, YoloV8, build_model
from spotlight.detect._nms import NmsResult, box_iou, nms, non_max_suppression
from spotlight.detect._onnx import OnnxDetector
from spotlight.detect._postfilter import (
    filter_area,
    filter_detections,
    filter_nested,
    filter_squareness,
)
from spotlight.detect._preprocess import LetterboxInfo, letterbox, scale_boxes, to_input_tensor
from spotlight.detect.train import evaluate, train

__all__ = [
    "DetectConfig",
    "LetterboxInfo",
    "LoadedCheckpoint",
    "ModelConfig",
    "NmsResult",
    "OnnxDetector",
    "YoloDetector",
    "YoloV8",
    "box_iou",
    "build_model",
    "evaluate",
    "filter_area",
    "filter_detections",
    "filter_nested",
    "filter_squareness",
    "letterbox",
    "load_checkpoint",
    "metrics",
    "nms",
    "non_max_suppression",
    "read_torch_pickle",
    "scale_boxes",
    "to_input_tensor",
    "train",
]
