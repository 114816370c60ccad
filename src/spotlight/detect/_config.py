"""Settings of a detection call (the keyword arguments of ``YoloDetector.detect``)."""

from __future__ import annotations

from pydantic import Field

from spotlight._config import FrozenConfig

__all__ = ["DetectConfig"]


class DetectConfig(FrozenConfig):
    """Settings of ``YoloDetector.detect`` (pydantic, frozen; an impossible value names its field).

    Pass as ``detector.detect(rgb, **cfg.model_dump())``; the field names are the method's
    keyword arguments.

    Attributes:
        conf: Least confidence kept, in [0, 1].
        iou: NMS IoU threshold, in [0, 1].
        imgsz: Letterbox size in pixels (the network input is ``imgsz`` × ``imgsz``).
        max_det: Most detections returned per image.
        tile: Tiled inference for high-resolution frames: also detect in overlapping
            ``tile × tile`` windows at the full resolution (the model's native scale) and merge
            the boxes across windows; ``None``: off. Leave it out of the call when ``None``
            (``model_dump(exclude_none=True)``) for detectors without the keyword.
    """

    conf: float = Field(0.25, ge=0.0, le=1.0)
    iou: float = Field(0.7, ge=0.0, le=1.0)
    imgsz: int = Field(640, ge=32, le=4096)
    max_det: int = Field(50, ge=1)
    tile: int | None = Field(None, ge=32, le=4096)
