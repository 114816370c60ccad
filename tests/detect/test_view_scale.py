"""The Pipeline picks the detection input from the view's distance (far: tiles, near: one pass)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from spotlight.detect import DetectConfig
from spotlight.geometry import CameraIntrinsics
from spotlight.pipeline._view_scale import detect_kwargs, view_distance
from spotlight.types import RGBDFrame


def _frame(h: int, w: int, depth_m: float) -> RGBDFrame:
    K = CameraIntrinsics(0.5 * w, 0.5 * w, (w - 1) / 2, (h - 1) / 2, w, h)
    depth = np.full((h, w), depth_m, np.float32)
    return RGBDFrame(np.zeros((h, w, 3), np.uint8), depth, K, np.eye(4))


@pytest.mark.parametrize(
    ("h", "w", "depth", "tile"),
    [
        (1080, 1920, 2.5, 640),  # coarse far look at full resolution: tiled at native scale
        (1080, 1920, 0.3, None),  # close-up: one letterboxed pass
        (480, 640, 2.5, None),  # a frame that fits in one tile: nothing to tile
    ],
    ids=["far-hires", "near-hires", "far-small-frame"],
)
def test_tiles_only_far_high_resolution_views(
    h: int, w: int, depth: float, tile: int | None
) -> None:
    kw = detect_kwargs(_frame(h, w, depth), DetectConfig(imgsz=640), tile_beyond=1.0)
    assert kw.get("tile") == tile
    assert kw["imgsz"] == 640


def test_config_tile_side_is_kept_and_off_switch() -> None:
    far = _frame(1080, 1920, 3.0)
    assert detect_kwargs(far, DetectConfig(tile=512), tile_beyond=1.0)["tile"] == 512
    near = _frame(1080, 1920, 0.4)
    assert "tile" not in detect_kwargs(near, DetectConfig(tile=512), tile_beyond=1.0)
    kw: dict[str, Any] = detect_kwargs(near, DetectConfig(tile=512), tile_beyond=None)
    assert kw["tile"] == 512  # None: the config as given


def test_no_depth_means_the_config_as_given() -> None:
    f = _frame(1080, 1920, 0.0)
    assert view_distance(f) is None
    assert "tile" not in detect_kwargs(f, DetectConfig(), tile_beyond=1.0)


def test_distance_is_the_median_of_valid_depth() -> None:
    f = _frame(100, 100, 2.0)
    d = f.depth.copy()
    d[:30] = np.nan
    d[30:45] = 0.5
    g = RGBDFrame(f.rgb, d, f.intrinsics, np.eye(4))
    assert view_distance(g) == pytest.approx(2.0)


class _Recorder:
    """A detector that records the keyword arguments of each call and finds nothing."""

    def __init__(self) -> None:
        self.calls: list[dict[str, Any]] = []

    def detect(self, rgb: Any, **kw: Any) -> list[Any]:
        self.calls.append(kw)
        return []


@pytest.mark.parametrize(("depth", "tile"), [(3.0, 640), (0.3, None)], ids=["far", "near"])
def test_pipeline_observe_tiles_the_far_view(depth: float, tile: int | None) -> None:
    from spotlight.pipeline import Pipeline, PipelineConfig

    rec = _Recorder()
    pipe = Pipeline(PipelineConfig(), rec, vlm=None)  # type: ignore[arg-type]
    pipe.observe(_frame(1080, 1920, depth), detect=PipelineConfig().locate_detect)
    assert rec.calls[0].get("tile") == tile
    assert rec.calls[0]["imgsz"] == 640
