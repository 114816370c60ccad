"""``evaluate(detector, data)``: run a detector over a labelled dataset and score it."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from spotlight._progress import progress_iter
from spotlight.detect.metrics import DetectionMetrics, evaluate_detections
from spotlight.detect.train._data import read_rgb
from spotlight.detect.train._dataset import DetectionDataset, OnError, load_yolo_dataset
from spotlight.errors import InvalidInputError
from spotlight.types import BBox, Detection, SupportsDetect

__all__ = ["SupportsDetect", "evaluate"]


def evaluate(
    detector: SupportsDetect,
    data: DetectionDataset | str | os.PathLike[str] | Mapping[str, Any],
    *,
    split: str = "val",
    imgsz: int = 640,
    conf: float = 0.001,
    iou: float = 0.7,
    report_conf: float = 0.25,
    single_cls: bool = False,
    on_error: OnError = "skip",
    progress: bool = True,
) -> DetectionMetrics:
    """Detect on every image of a labelled dataset and compute COCO mAP plus P/R.

    Args:
        detector: An object with ``detect(rgb, conf=, iou=, imgsz=)`` (a ``YoloDetector``).
        data: A :class:`DetectionDataset`, or a YOLO ``data.yaml`` path/mapping (then ``split``
            is read).
        split: Split of a ``data.yaml`` to evaluate.
        imgsz: Inference size passed to ``detect``.
        conf: Confidence threshold of the detections fed to mAP (keep it low, 0.001 as YOLO's val).
        iou: NMS IoU threshold.
        report_conf: The stated confidence of ``precision``/``recall`` in the result.
        single_cls: Collapse the dataset's classes into class 0 (and count every detection as
            class 0).
        on_error: Bad-label policy when reading ``data`` (see ``load_yolo_dataset``).
        progress: Show a progress bar.

    Returns:
        :class:`~spotlight.detect.metrics.DetectionMetrics`.

    Raises:
        InvalidInputError: If ``detector`` has no ``detect`` method or ``data`` is unusable.
    """
    if not callable(getattr(detector, "detect", None)):
        raise InvalidInputError(
            f"detector: needs a detect(rgb, ...) method, got {type(detector).__name__}",
            argument="detector",
        )
    ds = (
        data
        if isinstance(data, DetectionDataset)
        else load_yolo_dataset(data, split, on_error=on_error, single_cls=single_cls)
    )
    gt: dict[str, list[tuple[int, BBox]]] = {}
    preds: dict[str, list[Detection]] = {}
    for i, s in enumerate(progress_iter(ds.samples, desc="evaluate", progress=progress)):
        key = f"{i}:{s.image}"
        g = s.bboxes()
        dets = list(detector.detect(read_rgb(s.image), conf=conf, iou=iou, imgsz=imgsz))
        if single_cls:
            g = [(0, b) for _, b in g]
            dets = [Detection(d.bbox, d.score, 0, d.label) for d in dets]
        gt[key] = g
        preds[key] = dets
    names = [ds.names[0]] if single_cls else list(ds.names)
    return evaluate_detections(gt, preds, conf=report_conf, names=names)
