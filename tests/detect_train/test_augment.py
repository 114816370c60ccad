"""Boxes must follow the pixels: draw a rectangle, transform, compare the box with the drawn mask."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from spotlight.detect.train._augment import (
    AugmentParams,
    hflip,
    letterbox,
    mosaic4,
    random_affine,
    random_hsv,
)

from ._helpers import write_dataset


def _canvas(w: int, h: int, box: tuple[int, int, int, int]) -> tuple[np.ndarray, np.ndarray]:
    img = np.zeros((h, w, 3), np.uint8)
    x1, y1, x2, y2 = box
    img[y1:y2, x1:x2] = 255  # pixels x1..x2-1 → edge box [x1, x2]
    return img, np.array([box], dtype=np.float64)


def _mask_box(img: np.ndarray, thr: int = 128) -> np.ndarray:
    ys, xs = np.nonzero(img[..., 0] > thr)
    return np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], dtype=np.float64)


@pytest.mark.parametrize(
    ("w", "h", "size"),
    [(640, 480, 320), (333, 500, 256), (100, 60, 320), (320, 320, 320)],
    ids=["landscape-down", "portrait-down", "up", "identity"],
)
def test_letterbox_box_pixel_agreement(w: int, h: int, size: int) -> None:
    img, b = _canvas(w, h, (w // 5, h // 4, w // 2, (3 * h) // 4))
    lb = letterbox(img, b, size)
    assert lb.image.shape == (size, size, 3)
    np.testing.assert_allclose(lb.boxes[0], _mask_box(lb.image), atol=1.5)
    # padding is grey, the picture sits in the middle
    assert lb.image[0, 0, 0] in (0, 114)


def test_hflip_agreement() -> None:
    img, b = _canvas(200, 100, (10, 20, 60, 90))
    out, ob = hflip(img, b)
    np.testing.assert_allclose(ob[0], _mask_box(out), atol=1e-9)
    # inputs untouched
    assert img[20, 10, 0] == 255


@pytest.mark.parametrize("seed", range(6))
def test_random_affine_agreement(seed: int) -> None:
    rng = np.random.default_rng(seed)
    img, b = _canvas(256, 256, (80, 90, 170, 160))
    out, ob, oc = random_affine(
        img, b, np.array([0]), rng, AugmentParams(translate=0.1, scale=0.4), pad_value=0
    )
    if ob.shape[0] == 0:  # box pushed out of view: the mask must be (almost) gone too
        assert (out[..., 0] > 128).sum() < 50
        return
    assert oc.tolist() == [0]
    np.testing.assert_allclose(ob[0], _mask_box(out), atol=2.0)


def test_random_affine_rotation_box_encloses_pixels() -> None:
    rng = np.random.default_rng(3)
    img, b = _canvas(256, 256, (100, 100, 156, 140))
    out, ob, _ = random_affine(
        img, b, np.array([0]), rng, AugmentParams(degrees=30, translate=0, scale=0), pad_value=0
    )
    m = _mask_box(out)
    assert ob.shape == (1, 4)
    assert ob[0, 0] <= m[0] + 1
    assert ob[0, 1] <= m[1] + 1
    assert ob[0, 2] >= m[2] - 1
    assert ob[0, 3] >= m[3] - 1


def test_mosaic_agreement() -> None:
    rng = np.random.default_rng(0)
    imgs, boxes, classes = [], [], []
    for k in range(4):
        img = np.zeros((160, 160, 3), np.uint8)
        x1, y1 = 30 + 10 * k, 40 + 5 * k
        img[y1 : y1 + 50, x1 : x1 + 40, k % 3] = 255
        imgs.append(img)
        boxes.append(np.array([[x1, y1, x1 + 40, y1 + 50]], float))
        classes.append(np.array([k]))
    canvas, ob, oc = mosaic4(imgs, boxes, classes, 160, rng, pad_value=0)
    assert canvas.shape == (320, 320, 3)
    for b, c in zip(ob, oc, strict=True):
        x1, y1, x2, y2 = b.round().astype(int)
        patch = canvas[y1:y2, x1:x2, c % 3]
        assert patch.size > 0
        assert (patch > 128).mean() > 0.95  # the box is filled by its own tile's rectangle


def test_hsv_is_seeded_and_keeps_shape() -> None:
    img = np.random.default_rng(0).integers(0, 255, (32, 48, 3), dtype=np.uint8)
    a = random_hsv(img, np.random.default_rng(1))
    b = random_hsv(img, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    assert a.shape == img.shape
    assert a.dtype == np.uint8
    assert not np.array_equal(a, img)


def test_random_affine_center_picks_the_crop() -> None:
    img, b = _canvas(640, 480, (500, 400, 540, 440))
    out, ob, _ = random_affine(
        img,
        b,
        np.array([0]),
        np.random.default_rng(0),
        AugmentParams(translate=0, scale=0),
        out_size=(128, 128),
        center=(520.0, 420.0),
        pad_value=0,
    )
    assert out.shape == (128, 128, 3)
    np.testing.assert_allclose(ob[0], [44, 44, 84, 84], atol=1e-6)  # box centre at the middle
    np.testing.assert_allclose(ob[0], _mask_box(out), atol=1.0)


@pytest.mark.parametrize("seed", range(4))
def test_native_resolution_crops_keep_boxes_on_pixels(tmp_path: Path, seed: int) -> None:
    from spotlight.detect.train import load_yolo_dataset
    from spotlight.detect.train._data import BatchSource

    ds = load_yolo_dataset(write_dataset(tmp_path, 3, 1, seed=seed, size=400), "train")
    src = BatchSource(ds.samples, 128, load_size=400)
    aug = AugmentParams(hsv_h=0, hsv_s=0, hsv_v=0, fliplr=0, mosaic=0, scale=0.3)
    rng = np.random.default_rng(seed)
    seen = 0
    for i in range(len(src)):
        img, boxes, _ = src.train_item(i, rng, aug, use_mosaic=False)
        assert img.shape == (128, 128, 3)
        mask = img[..., 0] > 200
        for x1, y1, x2, y2 in boxes:  # every kept box covers drawn (bright) pixels only
            inner = mask[int(y1) + 2 : int(y2) - 2, int(x1) + 2 : int(x2) - 2]
            if inner.size:
                seen += 1
                assert inner.mean() > 0.95
    assert src.load(0)[0].shape[1] == 400  # loaded at native size, not shrunk to 128
    assert seen
