"""The edge-line step of the default method, on drawn plates and spotlight.testing images."""

from __future__ import annotations

import numpy as np
import pytest

from spotlight.bbox_refine import RefineConfig, refine_bbox
from spotlight.bbox_refine._lines import find_lines
from spotlight.testing import switch_image
from spotlight.types import BBox

from .conftest import PlateFactory

EDGES = RefineConfig(method="edges")
EDGES_ONLY = RefineConfig(method="edges", second="none")


def _perturb(box: BBox, rng: np.random.Generator) -> BBox:
    size = np.array([box.width, box.height, box.width, box.height])
    return BBox(*(box.xyxy() + rng.normal(0.0, 0.08, 4) * size))


def test_find_lines_recovers_a_slanted_edge() -> None:
    G = np.zeros((40, 30))
    for r in range(40):
        G[r, 10 + round(0.1 * r)] = 20.0  # t = 10 + 0.1 * r (plus the column offset)
    G[::3, 25] = 20.0  # a weaker, sparser line
    lines = find_lines(G, t0=100.0, s0=5.0, thr=1.0, max_slope=0.15, min_support=0.5)
    assert len(lines) == 1
    ln = lines[0]
    assert ln.slope == pytest.approx(0.1, abs=0.01)
    assert ln.at(5.0) == pytest.approx(110.0, abs=0.6)
    assert ln.support > 0.9


def test_edges_step_snaps_a_drawn_plate(plate: PlateFactory) -> None:
    img, truth = plate(noise=3.0)
    start = BBox(*(truth.xyxy() + np.array([7.0, -6.0, 7.0, -6.0])))
    res = refine_bbox(img, start, config=EDGES_ONLY)
    assert res.method == "edges" and not res.fell_back, res.reason
    np.testing.assert_allclose(res.box.xyxy(), truth.xyxy(), atol=1.5)


def test_rotated_plate_gets_the_box_of_its_corners(plate: PlateFactory) -> None:
    img, truth = plate(angle_deg=5.0, inner=False)
    start = BBox(*(truth.xyxy() + np.array([6.0, 5.0, -6.0, -5.0])))
    box = refine_bbox(img, start, config=EDGES_ONLY).box
    assert box.iou(truth) > max(start.iou(truth) + 0.1, 0.93)


def test_featureless_crop_keeps_the_input_box() -> None:
    img = np.full((120, 160, 3), 128, np.uint8)
    start = BBox(40.0, 30.0, 100.0, 90.0)
    res = refine_bbox(img, start, config=EDGES_ONLY)
    assert res.fell_back and res.reason and res.box == res.input_box


def test_the_default_is_the_distance_method(plate: PlateFactory) -> None:
    img, truth = plate()
    res = refine_bbox(img, BBox(*(truth.xyxy() + 4.0)))
    assert res.method == "distance" and res.box.iou(truth) > 0.95


def test_improves_boxes_on_the_independent_generator() -> None:
    # spotlight.testing draws its own walls and plates (not the simulator's renderer)
    before, after = [], []
    for seed in range(500, 512):
        rgb, truth, _ = switch_image(seed=seed, size=(240, 320))
        start = _perturb(truth, np.random.default_rng(seed))
        before.append(truth.iou(start))
        after.append(truth.iou(refine_bbox(rgb, start, config=EDGES).box))
    assert np.mean(after) > np.mean(before) + 0.05
    assert sum(a < b - 0.05 for a, b in zip(after, before, strict=True)) <= 1
