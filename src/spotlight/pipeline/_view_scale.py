"""Detection settings for one view, picked from how far the camera is from what it sees."""

from __future__ import annotations

from typing import Any

import numpy as np

from spotlight.detect import DetectConfig
from spotlight.types import RGBDFrame

__all__ = ["detect_kwargs", "view_distance"]


def view_distance(frame: RGBDFrame) -> float | None:
    """Median measured depth of a frame, metres, or ``None`` when no pixel has a measurement.

    The robot's own sensor reading: how far the surfaces in view are.
    """
    d = frame.depth
    valid = d[np.isfinite(d) & (d > 0)]
    return float(np.median(valid)) if valid.size else None


def detect_kwargs(
    frame: RGBDFrame, config: DetectConfig, *, tile_beyond: float | None
) -> dict[str, Any]:
    """Keyword arguments of ``detector.detect`` for this view.

    A far view (median depth ≥ ``tile_beyond`` metres: the coarse look, where far switches are
    small) is detected in native-scale tiles of ``config.tile`` px, or of ``config.imgsz`` when
    unset, merged with a whole-frame pass at ``config.imgsz`` (a frame that fits in one tile is
    detected as it is). A near view (a close-up, where the switch fills the frame) gets one
    letterboxed pass at ``config.imgsz`` and no tiles. With ``tile_beyond=None`` or no depth,
    ``config`` is used as it is. ``tile`` is passed only when it is used, for detectors
    without the keyword.
    """
    kw = config.model_dump(exclude_none=True)
    distance = view_distance(frame)
    if tile_beyond is None or distance is None:
        return kw
    kw.pop("tile", None)
    tile = config.tile or config.imgsz
    if distance >= tile_beyond and max(frame.rgb.shape[:2]) > tile:
        kw["tile"] = tile
    return kw
