"""Zoom-in augmentation: objects become larger than in any training image, boxes follow the pixels."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from spotlight.detect.train import load_yolo_dataset
from spotlight.detect.train._augment import AugmentParams, random_affine, zoom_gain
from spotlight.detect.train._data import BatchSource

from ._helpers import write_dataset


def _mask_box(img: np.ndarray, thr: int = 128) -> np.ndarray:
    ys, xs = np.nonzero(img[..., 0] > thr)
    return np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], dtype=np.float64)


@pytest.mark.parametrize(
    "aug", [AugmentParams(), AugmentParams(zoom=4.0, zoom_prob=0.0)], ids=["zoom1", "prob0"]
)
def test_zoom_off_draws_nothing(aug: AugmentParams) -> None:
    rng = np.random.default_rng(0)
    assert zoom_gain(rng, aug) == 1.0
    assert rng.random() == np.random.default_rng(0).random()  # stream untouched


def test_zoom_gain_spans_its_range() -> None:
    rng = np.random.default_rng(1)
    g = np.array([zoom_gain(rng, AugmentParams(zoom=4.0, zoom_prob=1.0)) for _ in range(400)])
    assert g.min() >= 1.0
    assert g.max() <= 4.0
    assert g.max() > 3.5  # log-uniform: the large end is reached
    assert 1.8 < np.exp(np.log(g).mean()) < 2.2  # geometric mean of log-U[1, 4] is 2


def test_affine_gain_scales_the_box_with_the_pixels() -> None:
    img = np.zeros((200, 200, 3), np.uint8)
    img[90:110, 80:120] = 255
    box = np.array([[80.0, 90.0, 120.0, 110.0]])
    aug = AugmentParams(translate=0.0, scale=0.0)
    out, ob, oc = random_affine(
        img, box, np.array([0]), np.random.default_rng(0), aug, center=(100.0, 100.0), gain=3.0,
        pad_value=0,
    )  # fmt: skip
    assert oc.tolist() == [0]
    np.testing.assert_allclose(ob[0], [40.0, 70.0, 160.0, 130.0], atol=1e-6)
    np.testing.assert_allclose(ob[0], _mask_box(out), atol=1.5)


@pytest.mark.parametrize("load_size", [None, 192], ids=["letterbox", "crop"])
def test_zoomed_items_hold_larger_objects(tmp_path: Path, load_size: int | None) -> None:
    ds = load_yolo_dataset(write_dataset(tmp_path, n_train=6, size=192), "train")
    src = BatchSource(ds.samples, 96 if load_size else 192, cache=True, load_size=load_size)

    def median_side(aug: AugmentParams) -> float:
        rng = np.random.default_rng(0)
        sides = []
        for k in range(60):
            _, b, _ = src.train_item(k % len(src), rng, aug, use_mosaic=False)
            sides += np.maximum(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]).tolist()
        return float(np.median(sides))

    base = AugmentParams(scale=0.0, translate=0.0, hsv_h=0, hsv_s=0, hsv_v=0, fliplr=0)
    zoomed = AugmentParams(
        scale=0.0, translate=0.0, hsv_h=0, hsv_s=0, hsv_v=0, fliplr=0, zoom=4.0, zoom_prob=1.0
    )
    assert median_side(zoomed) > 1.4 * median_side(base)
