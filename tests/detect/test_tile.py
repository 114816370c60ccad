"""Tiled inference: windows cover the frame, boxes merge across tiles, far switches are found."""

from __future__ import annotations

import numpy as np
import pytest

from spotlight.detect import DetectConfig, YoloDetector
from spotlight.detect._tile import Window, merge_detections, tile_windows
from spotlight.errors import InvalidInputError
from spotlight.types import BBox, Detection


def _det(x1: float, y1: float, x2: float, y2: float, score: float = 0.9) -> Detection:
    return Detection(BBox(x1, y1, x2, y2), score, 0, "switch")


def _boxes(dets: list[Detection]) -> list[tuple[float, float, float, float]]:
    return [(d.bbox.x1, d.bbox.y1, d.bbox.x2, d.bbox.y2) for d in dets]


@pytest.mark.parametrize(("h", "w"), [(1080, 1920), (480, 640), (700, 2000)], ids=str)
def test_windows_cover_the_frame_with_overlap(h: int, w: int) -> None:
    wins = tile_windows(h, w, 640)
    cover = np.zeros((h, w), dtype=np.int32)
    for v in wins:
        assert 0 <= v.x0 < v.x1 <= w
        assert 0 <= v.y0 < v.y1 <= h
        assert v.x1 - v.x0 == min(640, w)
        assert v.y1 - v.y0 == min(640, h)
        cover[v.y0 : v.y1, v.x0 : v.x1] += 1
    assert cover.min() >= 1
    # any 160 px object (25 % of the tile) lies whole inside some window
    for x in range(0, w - 160, 37):
        for y in range(0, h - 160, 41):
            assert any(
                v.x0 <= x and x + 160 <= v.x1 and v.y0 <= y and y + 160 <= v.y1 for v in wins
            )


def test_small_image_is_one_window() -> None:
    assert tile_windows(300, 500, 640) == [Window(0, 0, 500, 300)]


@pytest.mark.parametrize(
    ("kw", "arg"),
    [({"tile": 16}, "tile"), ({"overlap": 0.95}, "overlap"), ({"height": 0}, "height")],
    ids=["tile", "overlap", "height"],
)
def test_bad_window_arguments_name_the_argument(kw: dict[str, float], arg: str) -> None:
    args = {"height": 100, "width": 100, "tile": 64, **kw}
    with pytest.raises(InvalidInputError) as ei:
        tile_windows(**args)  # type: ignore[arg-type]
    assert ei.value.argument == arg


_LEFT, _RIGHT = Window(0, 0, 640, 640), Window(480, 0, 1120, 640)


def _merge(passes: list[tuple[Window | None, list[Detection]]]) -> list[Detection]:
    return merge_detections(passes, 640, 1120, iou=0.7, max_det=50, large=160.0)


def test_object_cut_by_both_tiles_becomes_the_union() -> None:
    # a 300 px object (longer than the overlap) from x=400 to 700: each tile sees a piece
    out = _merge([(_LEFT, [_det(400, 100, 640, 200)]), (_RIGHT, [_det(480, 100, 700, 200, 0.8)])])
    assert _boxes(out) == [(400, 100, 700, 200)]
    assert out[0].score == pytest.approx(0.9)


def test_whole_box_in_one_tile_beats_its_cut_piece_in_the_other() -> None:
    # a 60 px switch at x=600..660: whole in the right tile, cut by the left tile's edge
    out = _merge([(_LEFT, [_det(600, 50, 640, 80, 0.95)]), (_RIGHT, [_det(600, 50, 660, 80)])])
    assert _boxes(out) == [(600, 50, 660, 80)]


def test_lone_small_cut_sliver_is_dropped() -> None:
    # a piece cut by the left tile's edge that the right tile (holding it whole) did not confirm
    assert _merge([(_LEFT, [_det(630, 10, 640, 40)]), (_RIGHT, [])]) == []


def test_large_whole_frame_box_beats_a_part_of_it_in_a_tile() -> None:
    # a close-up: the whole-frame pass boxes the plate, one tile boxes one gang of it
    out = _merge([(None, [_det(100, 100, 500, 500, 0.7)]), (_LEFT, [_det(120, 120, 300, 480)])])
    assert _boxes(out) == [(100, 100, 500, 500)]


def test_small_whole_frame_box_takes_the_tile_box_or_goes() -> None:
    coarse = _det(98, 98, 124, 126, 0.6)
    out = _merge([(None, [coarse]), (_LEFT, [_det(100, 100, 120, 124, 0.5)])])
    assert _boxes(out) == [(100, 100, 120, 124)]
    assert out[0].score == pytest.approx(0.6)
    assert _merge([(None, [coarse]), (_LEFT, [])]) == []


def test_separate_objects_and_duplicates() -> None:
    a, b = _det(500, 300, 530, 330), _det(560, 300, 590, 330, 0.8)
    out = _merge([(_LEFT, [a, b]), (_RIGHT, [_det(501, 300, 530, 331, 0.85), b])])
    assert sorted(_boxes(out)) == [(500, 300, 530, 330), (560, 300, 590, 330)]


def test_tile_setting_is_validated() -> None:
    with pytest.raises(InvalidInputError) as ei:
        DetectConfig(tile=8)
    assert ei.value.argument == "tile"


@pytest.fixture(scope="module")
def default_detector() -> YoloDetector:
    return YoloDetector.default()


def test_tiling_is_a_no_op_when_the_frame_fits_a_tile(default_detector: YoloDetector) -> None:
    rgb = np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8)
    plain = default_detector.detect(rgb, conf=0.01)
    assert _boxes(default_detector.detect(rgb, conf=0.01, tile=640)) == _boxes(plain)


def test_bad_tile_names_the_argument(default_detector: YoloDetector) -> None:
    rgb = np.zeros((1080, 1920, 3), np.uint8)
    with pytest.raises(InvalidInputError) as ei:
        default_detector.detect(rgb, tile=0)
    assert ei.value.argument == "tile"


def _far_view(seed: int) -> tuple[np.ndarray, list[BBox]]:
    """A 1920×1080 render of a wall 2.5–6 m away and its switch boxes of ≥ 12 px."""
    import math

    from spotlight.geometry import CameraIntrinsics
    from spotlight.sim import SensorModel, random_wall_world, render
    from spotlight.sim._views import random_camera_pose

    rng = np.random.default_rng([25, seed])
    world = random_wall_world(rng, n_switches=(2, 4), shelf_fraction=0.25)
    f = 960 / math.tan(math.radians(float(rng.uniform(55.0, 75.0))) / 2)
    K = CameraIntrinsics(f, f, 959.5, 539.5, 1920, 1080)
    target = world.switches[int(rng.integers(len(world.switches)))].center
    T = random_camera_pose(
        target, (1.0, 0.0, 0.0), rng, distance=(2.5, 6.0), max_angle_deg=45.0, min_height=0.25
    )
    sensor = SensorModel(exposure=float(np.exp(rng.normal(0.0, 0.3))), rgb_noise=2.0)
    out = render(world, T, K, rng=rng, sensor=sensor, min_pixels=20, with_depth=False)
    boxes = [t.bbox.clip(1920, 1080) for t in out.truth if t.kind == "switch"]
    return out.frame.rgb, [b for b in boxes if min(b.width, b.height) >= 12]


def _found(truth: list[BBox], dets: list[Detection]) -> int:
    return sum(any(d.bbox.iou(b) >= 0.5 for d in dets) for b in truth)


def test_tiles_find_small_far_switches_the_letterboxed_pass_misses(
    default_detector: YoloDetector,
) -> None:
    # seed 2 of the benchmark's tuning views: two switches of 14 and 16 px at 1920x1080
    rgb, truth = _far_view(2)
    assert len(truth) == 2
    assert max(min(b.width, b.height) for b in truth) < 24
    plain = default_detector.detect(rgb, imgsz=640)
    tiled = default_detector.detect(rgb, imgsz=640, tile=640)
    assert _found(truth, plain) == 0  # 3x smaller in a 640 letterbox: 5 px
    assert _found(truth, tiled) == 2
