"""Training and evaluation of the detector: datasets, augmentation, assignment, loss, trainer.

``spotlight.detect.train`` (the attribute of :mod:`spotlight.detect`) is the :func:`train`
function; import the other names from this subpackage with
``from spotlight.detect.train import load_yolo_dataset``.
"""

from __future__ import annotations

from spotlight.detect.train._assigner import TaskAlignedAssigner, bbox_iou
from spotlight.detect.train._augment import (
    AugmentParams,
    hflip,
    letterbox,
    mosaic4,
    random_affine,
    random_hsv,
)
from spotlight.detect.train._dataset import (
    DatasetReport,
    DetectionDataset,
    LabelIssue,
    Sample,
    load_coco_dataset,
    load_dataset_splits,
    load_yolo_dataset,
    save_coco_json,
    save_yolo_dataset,
    split_dataset,
)
from spotlight.detect.train._evaluate import evaluate
from spotlight.detect.train._loss import DetectionLoss, dfl_loss
from spotlight.detect.train._trainer import TrainConfig, TrainingError, TrainResult, train

__all__ = [
    "AugmentParams",
    "DatasetReport",
    "DetectionDataset",
    "DetectionLoss",
    "LabelIssue",
    "Sample",
    "TaskAlignedAssigner",
    "TrainConfig",
    "TrainResult",
    "TrainingError",
    "bbox_iou",
    "dfl_loss",
    "evaluate",
    "hflip",
    "letterbox",
    "load_coco_dataset",
    "load_dataset_splits",
    "load_yolo_dataset",
    "mosaic4",
    "random_affine",
    "random_hsv",
    "save_coco_json",
    "save_yolo_dataset",
    "split_dataset",
    "train",
]
