"""Light-switch (and general) object detection: YOLOv8 in plain PyTorch.

Loads ultralytics ``.pt`` checkpoints without ultralytics and without running pickled code, and the
library's own ``.safetensors`` + JSON metadata format.
"""

from __future__ import annotations

from spotlight.detect._checkpoint import (
    LoadedCheckpoint,
    load_checkpoint,
    read_torch_pickle,
    save_safetensors,
)
from spotlight.detect._model import SCALES, ModelConfig, YoloV8, build_model

__all__ = [
    "SCALES",
    "LoadedCheckpoint",
    "ModelConfig",
    "YoloV8",
    "build_model",
    "load_checkpoint",
    "read_torch_pickle",
    "save_safetensors",
]
