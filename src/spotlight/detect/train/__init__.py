"""Training and evaluation of the detector: datasets, augmentation, assignment, loss, trainer.

``spotlight.detect.train`` (the attribute of :mod:`spotlight.detect`) is the :func:`train`
function; import the other names from this subpackage with
``from spotlight.detect.train import load_yolo_dataset``.
"""

from __future__ import annotations

from spotlight.detect.train._dataset import load_coco_dataset, load_yolo_dataset, split_dataset
from spotlight.detect.train._trainer import TrainConfig, TrainResult, train

__all__ = [
    "TrainConfig",
    "TrainResult",
    "load_coco_dataset",
    "load_yolo_dataset",
    "split_dataset",
    "train",
]
