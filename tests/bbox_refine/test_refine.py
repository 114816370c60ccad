from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spotlight.bbox_refine import RefineConfig, RefinementResult, refine_bbox
from spotlight.bbox_refine._maps import box_loss, distance_map, line_mask
from spotlight.errors import InvalidInputError
from spotlight.types import BBox

from .conftest import PlateFactory, draw_plate


def test_config_is_frozen_and_strict() -> None:
    cfg = RefineConfig()
    with pytest.raises(ValueError, match="frozen"):
        cfg.lam = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="Extra inputs"):
        RefineConfig(unknown=1)  # type: ignore[call-arg]


def test_pipeline_style_call_with_config(plate: PlateFactory) -> None:
    img, truth = plate()
    res = refine_bbox(img, BBox(95, 66, 206, 152), config=RefineConfig())
    assert res.box.iou(truth) > 0.95
    assert res.box == refine_bbox(img, BBox(95, 66, 206, 152)).box


# --- accuracy on drawn plates ------------------------------------------------------------

PERTURBATIONS = {
    "shrunk": (6, 6, -6, -6),
    "grown": (-8, -7, 9, 8),
    "shifted": (7, -6, 7, -6),
    "mixed": (-9, 5, 4, -8),
}


@pytest.mark.parametrize("delta", list(PERTURBATIONS.values()), ids=list(PERTURBATIONS))
def test_default_snaps_to_outer_casing_edge(plate: PlateFactory, delta: tuple[int, ...]) -> None:
    img, truth = plate(noise=3.0)
    start = BBox(*(truth.xyxy() + np.array(delta, float)))
    res = refine_bbox(img, start)
    assert not res.fell_back, res.reason
    assert res.box.iou(truth) > 0.95 > start.iou(truth)
    np.testing.assert_allclose(res.box.xyxy(), truth.xyxy(), atol=2.0)


def test_inner_rocker_does_not_pull_the_box_in(plate: PlateFactory) -> None:
    # the box starts inside the plate, 10 % in on every side, close to the inner outline
    img, truth = plate(inner=True)
    w, h = truth.width, truth.height
    start = BBox(truth.x1 + 0.1 * w, truth.y1 + 0.1 * h, truth.x2 - 0.1 * w, truth.y2 - 0.1 * h)
    box = refine_bbox(img, start).box
    assert box.iou(truth) > 0.95


@pytest.mark.parametrize("angle", [2.0, 4.0], ids=["2deg", "4deg"])
def test_slightly_rotated_plate_reaches_the_corners(plate: PlateFactory, angle: float) -> None:
    # the snap moves each side to the extreme end of the slanted edge
    img, truth = plate(angle_deg=angle, inner=False)
    start = BBox(*(truth.xyxy() + np.array([5.0, 6.0, -6.0, -4.0])))
    box = refine_bbox(img, start).box
    assert box.iou(truth) > max(start.iou(truth) + 0.05, 0.9)


def test_non_square_plate_keeps_its_shape(plate: PlateFactory) -> None:
    img, truth = plate(plate=(60, 80, 260, 160))  # 2.5 : 1
    start = BBox(*(truth.xyxy() + np.array([8.0, -5.0, -10.0, 4.0])))
    assert refine_bbox(img, start).box.iou(truth) > 0.95
    # the paper's squareness prior pulls such a box towards a square
    paper = refine_bbox(img, start, config=RefineConfig(method="paper")).box
    assert paper.iou(truth) < refine_bbox(img, start).box.iou(truth)


def test_deterministic(plate: PlateFactory) -> None:
    img, truth = plate(noise=5.0)
    start = BBox(*(truth.xyxy() + 5.0))
    assert refine_bbox(img, start).box == refine_bbox(img, start).box


# --- the paper's method ------------------------------------------------------------------


def test_paper_method_whole_image_integer_box(plate: PlateFactory) -> None:
    img, truth = plate()
    res = refine_bbox(img, BBox(95.3, 66.2, 206.1, 152.7), config=RefineConfig(method="paper"))
    assert res.method == "paper"
    assert res.line_mask.shape == img.shape[:2] == res.distance_map.shape
    assert res.offset == (0, 0) and res.scale == 1.0
    assert all(float(v).is_integer() for v in res.box.xyxy())
    assert float(res.distance_map.min()) == 0.0 and float(res.distance_map.max()) == 1.0
    assert res.loss_after <= res.loss_before


def test_line_mask_finds_the_plate_outline(plate: PlateFactory) -> None:
    img, truth = plate(inner=False)
    mask, segs = line_mask(img)
    assert segs.shape[1] == 4 and len(segs) >= 4
    ys, xs = np.nonzero(mask)
    assert abs(xs.min() - truth.x1) <= 2 and abs(xs.max() - truth.x2) <= 2
    assert abs(ys.min() - truth.y1) <= 2 and abs(ys.max() - truth.y2) <= 2


def test_distance_map_truncated_and_minmax() -> None:
    mask = np.zeros((20, 30), bool)
    mask[10, :] = True
    D = distance_map(mask, scale=4.0)
    assert D.dtype == np.float32
    assert D[10, 5] == 0.0 and D[12, 5] == pytest.approx(0.5) and D[0, 5] == 1.0
    Dm = distance_map(mask)
    assert Dm.max() == pytest.approx(1.0) and Dm[10].max() == 0.0
    assert not distance_map(np.zeros((5, 5), bool)).any()


def test_box_loss_lowest_on_the_lines() -> None:
    mask = np.zeros((60, 60), bool)
    mask[10, 10:51] = mask[50, 10:51] = True
    mask[10:51, 10] = mask[10:51, 50] = True
    D = distance_map(mask, scale=5.0)
    on = box_loss(D, BBox(10, 10, 50, 50))
    assert on == pytest.approx(0.0, abs=1e-9)
    assert box_loss(D, BBox(12, 10, 50, 50)) > on
    assert box_loss(D, BBox(10, 10, 50, 30), rect_prior="none") > 0
    assert box_loss(D, BBox(10, 10, 50, 30)) > box_loss(D, BBox(10, 10, 50, 30), rect_prior="none")


def test_result_mapping_to_image(plate: PlateFactory) -> None:
    img, truth = plate()
    res = refine_bbox(img, BBox(*(truth.xyxy() + 4.0)))
    assert isinstance(res, RefinementResult)
    assert res.line_mask.dtype == bool and res.line_mask.shape == res.distance_map.shape
    assert 0.0 <= float(res.distance_map.min()) and float(res.distance_map.max()) <= 1.0
    x0, y0 = res.offset
    x, y = res.to_image(np.array([0.0]), np.array([0.0]))
    assert x[0] == pytest.approx((0.5 / res.scale) - 0.5 + x0)
    assert y[0] == pytest.approx((0.5 / res.scale) - 0.5 + y0)


# --- bad input ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "bbox",
    [
        (400.0, 300.0, 500.0, 400.0),
        (-50.0, -40.0, -10.0, -5.0),
        (10.0, 10.0, 10.0, 40.0),
        (30.0, 10.0, 20.0, 40.0),
        (float("nan"), 10.0, 40.0, 40.0),
        (10.0, 10.0, float("inf"), 40.0),
        (1.0, 2.0, 3.0),
    ],
    ids=["outside", "outside-negative", "zero-width", "negative-width", "nan", "inf", "short"],
)
def test_bad_boxes_raise(plate: PlateFactory, bbox: tuple[float, ...]) -> None:
    img, _ = plate()
    with pytest.raises(InvalidInputError) as info:
        refine_bbox(img, bbox)
    assert info.value.argument is not None and "bbox" in info.value.argument


@pytest.mark.parametrize(
    "image",
    [
        np.zeros((40, 40, 3), np.float32),
        np.zeros((40, 40, 2), np.uint8),
        np.zeros((2, 40, 40, 3), np.uint8),
        np.zeros((0, 40, 3), np.uint8),
        [[0, 1], [2, 3]],
    ],
    ids=["float", "two-channels", "4d", "empty", "list"],
)
def test_bad_images_raise(image: object) -> None:
    with pytest.raises(InvalidInputError) as err:
        refine_bbox(image, BBox(5, 5, 20, 20))
    assert err.value.argument == "image"


@pytest.mark.parametrize(
    "kwargs",
    [{"lam": -1.0}, {"method": "fancy"}, {"work_size": -1}, {"min_sides": 5}],
    ids=["lam", "method", "work_size", "min_sides"],
)
def test_bad_settings_raise(kwargs: dict[str, object]) -> None:
    (field,) = kwargs
    with pytest.raises(InvalidInputError, match=field) as info:
        RefineConfig(**kwargs)  # type: ignore[arg-type]
    assert info.value.argument == field


@pytest.mark.parametrize("config", [{"lam": 0.5}, None, "paper"], ids=["dict", "none", "str"])
def test_non_config_raises_naming_config(plate: PlateFactory, config: object) -> None:
    img, truth = plate()
    with pytest.raises(InvalidInputError) as info:
        refine_bbox(img, truth, config=config)  # type: ignore[arg-type]
    assert info.value.argument == "config"


@pytest.mark.parametrize("method", ["distance", "edges", "paper"])
def test_box_partly_outside_is_clipped(plate: PlateFactory, method: str) -> None:
    img, truth = plate(plate=(0, 60, 100, 160))
    h, w = img.shape[:2]
    res = refine_bbox(img, BBox(-30.0, 55.0, 104.0, 166.0), config=RefineConfig(method=method))  # type: ignore[arg-type]
    assert res.input_box == BBox(0.0, 55.0, 104.0, 166.0)
    assert 0 <= res.box.x1 < res.box.x2 <= w and 0 <= res.box.y1 < res.box.y2 <= h


def test_grayscale_equals_rgb(plate: PlateFactory) -> None:
    img, truth = plate(noise=2.0)
    start = BBox(*(truth.xyxy() + np.array([5.0, -4.0, -6.0, 3.0])))
    gray = img[:, :, 0]
    assert refine_bbox(gray, start).box == refine_bbox(img, start).box
    assert refine_bbox(gray[:, :, None], start).box == refine_bbox(img, start).box


@pytest.mark.parametrize("method", ["distance", "edges", "paper"])
def test_featureless_crop_falls_back(method: str) -> None:
    img = np.full((200, 300, 3), 128, np.uint8)
    start = BBox(100.0, 50.0, 180.0, 140.0)
    res = refine_bbox(img, start, config=RefineConfig(method=method))  # type: ignore[arg-type]
    assert res.fell_back
    assert res.box == start
    assert res.loss_after == res.loss_before


def test_noise_only_never_collapses_or_explodes(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
    start = BBox(100.0, 80.0, 180.0, 150.0)
    box = refine_bbox(img, start).box
    assert box.width >= 0.5 * start.width and box.height >= 0.5 * start.height
    assert box.width <= 1.5 * start.width and box.height <= 1.5 * start.height


@settings(max_examples=25, deadline=None)
@given(
    x=st.floats(-40, 300),
    y=st.floats(-40, 220),
    w=st.floats(3, 200),
    h=st.floats(3, 200),
    seed=st.integers(0, 3),
)
def test_any_overlapping_box_stays_near_its_start(
    x: float, y: float, w: float, h: float, seed: int
) -> None:
    img, _ = draw_plate(noise=4.0, seed=seed)
    H, W = img.shape[:2]
    if min(x + w, W) - max(x, 0) < 1 or min(y + h, H) - max(y, 0) < 1:
        with pytest.raises(InvalidInputError):
            refine_bbox(img, BBox(x, y, x + w, y + h))
        return
    res = refine_bbox(img, BBox(x, y, x + w, y + h))
    start, box = res.input_box, res.box
    assert 0 <= box.x1 < box.x2 <= W + 1 and 0 <= box.y1 < box.y2 <= H + 1
    tol = 0.25 * np.array([start.width, start.height, start.width, start.height]) + 1.0
    assert np.all(np.abs(box.xyxy() - start.xyxy()) <= tol)
    assert res.fell_back == (box == start)
