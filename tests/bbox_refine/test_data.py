"""Refinement on a simulated frame and on the real photos (small regression guards)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from spotlight.bbox_refine import refine_bbox
from spotlight.types import BBox


def _perturb(box: BBox, rng: np.random.Generator, sigma: float = 0.08) -> BBox:
    size = np.array([box.width, box.height, box.width, box.height])
    return BBox(*(box.xyxy() + rng.normal(0.0, sigma, 4) * size))


@pytest.mark.parametrize(
    ("element", "yaw"),
    [("s1_push_single", 0.0), ("s2_push_double_side", 30.0), ("s7_push_black", -20.0)],
    ids=["single-frontal", "double-30deg", "black--20deg"],
)
def test_simulated_switch(element: str, yaw: float) -> None:
    from spotlight import sim

    world = sim.make_world("test_rig", seed=0)
    K = sim.default_intrinsics(640, 480)
    T = sim.look_at_element(world, element, distance=0.5, yaw_deg=yaw)
    out = sim.render(world, T, K, rng=np.random.default_rng(0))
    truth = next(t for t in out.truth if t.element_id == element).bbox
    rgb = out.frame.rgb
    rng = np.random.default_rng(1)
    before, after = [], []
    for _ in range(6):
        res = refine_bbox(rgb, _perturb(truth, rng))
        before.append(truth.iou(res.input_box))
        after.append(truth.iou(res.box))
        assert truth.iou(res.box) > truth.iou(res.input_box) - 0.05
    assert np.mean(after) > np.mean(before) + 0.03


def test_real_photos_not_made_worse_on_average(switch_dataset: Path) -> None:
    import cv2

    rng = np.random.default_rng(0)
    before, after = [], []
    for img_path in sorted((switch_dataset / "images").glob("*.jpg"))[:12]:
        rgb = cv2.cvtColor(cv2.imread(str(img_path)), cv2.COLOR_BGR2RGB)
        h, w = rgb.shape[:2]
        for line in (switch_dataset / "labels" / f"{img_path.stem}.txt").read_text().split("\n"):
            if not line.strip():
                continue
            truth = BBox.from_yolo([float(v) for v in line.split()[1:]], w, h).clip(w, h)
            res = refine_bbox(rgb, _perturb(truth, rng))
            before.append(truth.iou(res.input_box))
            after.append(truth.iou(res.box))
    assert len(before) >= 12
    assert np.mean(after) >= np.mean(before) - 0.005
