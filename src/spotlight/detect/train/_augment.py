"""Seeded numpy/OpenCV augmentations that move boxes with the pixels.

Every function takes an (H, W, 3) uint8 RGB image and (N, 4) float64 ``x1, y1, x2, y2`` pixel
boxes (plus (N,) int class ids where boxes can be dropped) and returns new arrays; inputs are
never modified. Coordinates follow the ultralytics/YOLO label convention in which the image spans
``[0, W] × [0, H]`` (a box edge at ``x`` maps to ``x·s + t`` under scale ``s`` and shift ``t``),
so the targets the trainer builds agree with the detector's letterbox/unletterbox maths.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from spotlight._typing import FloatArray, ImageU8

__all__ = [
    "AugmentParams",
    "Letterboxed",
    "box_candidates",
    "hflip",
    "letterbox",
    "mosaic4",
    "random_affine",
    "random_hsv",
    "resize_long_side",
    "zoom_gain",
]

PAD_VALUE = 114


@dataclass(frozen=True, slots=True, kw_only=True)
class AugmentParams:
    """Augmentation gains (YOLOv8 names and defaults); all zero disables augmentation.

    Attributes:
        hsv_h: Hue gain (fraction of the hue circle).
        hsv_s: Saturation gain.
        hsv_v: Value gain.
        degrees: Rotation range, ± degrees.
        translate: Translation range, ± fraction of the output size.
        scale: Scale gain range ``1 ± scale``.
        shear: Shear range, ± degrees.
        fliplr: Probability of a left-right flip.
        mosaic: Probability of a 4-image mosaic.
        zoom: Largest extra scale gain of a zoom-in (close-up): with probability
            ``zoom_prob`` a non-mosaic item is scaled by a further log-uniform factor in
            ``[1, zoom]`` around a random object (1: off).
        zoom_prob: Probability of a zoom-in (when ``zoom > 1``).
    """

    hsv_h: float = 0.015
    hsv_s: float = 0.7
    hsv_v: float = 0.4
    degrees: float = 0.0
    translate: float = 0.1
    scale: float = 0.5
    shear: float = 0.0
    fliplr: float = 0.5
    mosaic: float = 1.0
    zoom: float = 1.0
    zoom_prob: float = 0.0


class Letterboxed(NamedTuple):
    """Result of :func:`letterbox`."""

    image: ImageU8  # (S, S, 3) uint8 RGB
    boxes: FloatArray  # (N, 4) boxes in the letterboxed image
    ratio: float  # scale applied to the original image
    pad: tuple[float, float]  # (left, top) padding in pixels


def resize_long_side(image: ImageU8, size: int) -> tuple[ImageU8, float]:
    """Resize so the longer side is ``size`` (aspect kept); returns the image and the ratio."""
    import cv2

    h, w = image.shape[:2]
    r = size / max(h, w)
    if r == 1:
        return image.copy(), 1.0
    nw, nh = max(1, round(w * r)), max(1, round(h * r))
    interp = cv2.INTER_LINEAR if r > 1 else cv2.INTER_AREA
    out = np.asarray(cv2.resize(image, (nw, nh), interpolation=interp), dtype=np.uint8)
    return out, r


def letterbox(
    image: ImageU8,
    boxes: FloatArray,
    size: int,
    *,
    scaleup: bool = True,
    pad_value: int = PAD_VALUE,
) -> Letterboxed:
    """Resize with unchanged aspect ratio into an ``size × size`` square, centred, padded.

    Same arithmetic as ultralytics' ``LetterBox`` (``round(dw - 0.1)`` for the left pad).

    Args:
        image: (H, W, 3) uint8.
        boxes: (N, 4) xyxy pixels of ``image``.
        size: Output side in pixels.
        scaleup: Allow enlarging images smaller than ``size``.
        pad_value: Grey level of the padding.
    """
    import cv2

    h, w = image.shape[:2]
    r = min(size / h, size / w)
    if not scaleup:
        r = min(r, 1.0)
    nw, nh = round(w * r), round(h * r)
    dw, dh = (size - nw) / 2, (size - nh) / 2
    img = (
        image if (nw, nh) == (w, h) else cv2.resize(image, (nw, nh), interpolation=cv2.INTER_LINEAR)
    )
    top, bottom = round(dh - 0.1), round(dh + 0.1)
    left, right = round(dw - 0.1), round(dw + 0.1)
    img = cv2.copyMakeBorder(
        img, top, bottom, left, right, cv2.BORDER_CONSTANT, value=(pad_value,) * 3
    )
    out = boxes.astype(np.float64, copy=True).reshape(-1, 4)
    out[:, [0, 2]] = out[:, [0, 2]] * (nw / w) + left
    out[:, [1, 3]] = out[:, [1, 3]] * (nh / h) + top
    return Letterboxed(np.asarray(img, dtype=np.uint8), out, r, (float(left), float(top)))


def random_hsv(
    image: ImageU8,
    rng: np.random.Generator,
    *,
    hgain: float = 0.015,
    sgain: float = 0.7,
    vgain: float = 0.4,
) -> ImageU8:
    """Random hue/saturation/value gains (ultralytics' LUT recipe); boxes are unchanged."""
    import cv2

    if not (hgain or sgain or vgain):
        return image.copy()
    g = rng.uniform(-1, 1, 3) * np.array([hgain, sgain, vgain]) + 1
    hue, sat, val = cv2.split(cv2.cvtColor(image, cv2.COLOR_RGB2HSV))
    x = np.arange(256, dtype=np.float64)
    lut_h = ((x * g[0]) % 180).astype(np.uint8)
    lut_s = np.clip(x * g[1], 0, 255).astype(np.uint8)
    lut_v = np.clip(x * g[2], 0, 255).astype(np.uint8)
    hsv = cv2.merge((cv2.LUT(hue, lut_h), cv2.LUT(sat, lut_s), cv2.LUT(val, lut_v)))
    out = np.asarray(cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB), dtype=np.uint8)
    return out


def hflip(image: ImageU8, boxes: FloatArray) -> tuple[ImageU8, FloatArray]:
    """Mirror left-right: column ``i`` goes to ``W-1-i``, a box edge ``x`` to ``W - x``."""
    w = image.shape[1]
    out = boxes.astype(np.float64, copy=True).reshape(-1, 4)
    out[:, 0], out[:, 2] = w - boxes[:, 2], w - boxes[:, 0]
    return np.ascontiguousarray(image[:, ::-1]), out


def box_candidates(
    before: FloatArray,
    after: FloatArray,
    *,
    wh_thr: float = 2.0,
    ar_thr: float = 100.0,
    area_thr: float = 0.1,
) -> np.ndarray:
    """(N,) bool: boxes still worth training on after a transform (size, kept area, aspect)."""
    w1, h1 = before[:, 2] - before[:, 0], before[:, 3] - before[:, 1]
    w2, h2 = after[:, 2] - after[:, 0], after[:, 3] - after[:, 1]
    ar = np.maximum(w2 / (h2 + 1e-16), h2 / (w2 + 1e-16))
    keep: np.ndarray = (
        (w2 > wh_thr) & (h2 > wh_thr) & (w2 * h2 / (w1 * h1 + 1e-16) > area_thr) & (ar < ar_thr)
    )
    return keep


def zoom_gain(rng: np.random.Generator, aug: AugmentParams) -> float:
    """A zoom-in factor: log-uniform in ``[1, aug.zoom]`` with probability ``aug.zoom_prob``, else 1.

    Draws nothing from ``rng`` when zoom is off (``zoom == 1`` or ``zoom_prob == 0``), so runs
    without zoom see the same random stream as before the option existed.
    """
    if aug.zoom <= 1.0 or aug.zoom_prob <= 0.0:
        return 1.0
    if rng.random() >= aug.zoom_prob:
        return 1.0
    return float(math.exp(rng.uniform(0.0, math.log(aug.zoom))))


def random_affine(
    image: ImageU8,
    boxes: FloatArray,
    classes: np.ndarray,
    rng: np.random.Generator,
    aug: AugmentParams = AugmentParams(),
    *,
    out_size: tuple[int, int] | None = None,
    border: tuple[int, int] = (0, 0),
    center: tuple[float, float] | None = None,
    gain: float = 1.0,
    pad_value: int = PAD_VALUE,
) -> tuple[ImageU8, FloatArray, np.ndarray]:
    """Random rotation/scale/shear/translation (ultralytics' ``random_perspective`` without perspective).

    Box corners are mapped through the same matrix, the boxes become their axis-aligned hulls
    clipped to the output, and boxes that became too small are dropped (with their classes).

    Args:
        image: (H, W, 3) uint8 (for mosaic: the 2S×2S canvas).
        boxes: (N, 4) xyxy pixels.
        classes: (N,) class ids.
        rng: Randomness.
        aug: The ranges: ``degrees`` (rotation, ±degrees), ``translate`` (± fraction of the
            output size), ``scale`` (gain ``1 ± scale``) and ``shear`` (±degrees); the other
            fields are not used here.
        out_size: (width, height) of the output; default ``(W + 2·border_x, H + 2·border_y)``.
        border: (x, y) margin added (negative crops, as mosaic uses ``-S/2``).
        center: The (x, y) image point that lands at the output's centre before translation
            (default: the image centre). With an ``out_size`` smaller than the image this
            picks the crop.
        gain: Extra scale factor on top of the random ``1 ± scale`` (a zoom-in, see
            :func:`zoom_gain`).
        pad_value: Grey level where the image does not reach.

    Returns:
        ``(image, boxes, classes)`` after the transform.
    """
    import cv2

    h0, w0 = image.shape[:2]
    if out_size is None:
        width, height = w0 + 2 * border[0], h0 + 2 * border[1]
    else:
        width, height = out_size
    C = np.eye(3)
    cx, cy = (w0 / 2, h0 / 2) if center is None else center
    C[0, 2], C[1, 2] = -cx, -cy
    R = np.eye(3)
    degrees, translate, scale, shear = aug.degrees, aug.translate, aug.scale, aug.shear
    a = rng.uniform(-degrees, degrees)
    s = rng.uniform(1 - scale, 1 + scale) * gain
    R[:2] = cv2.getRotationMatrix2D(angle=a, center=(0, 0), scale=s)
    S = np.eye(3)
    S[0, 1] = math.tan(rng.uniform(-shear, shear) * math.pi / 180)
    S[1, 0] = math.tan(rng.uniform(-shear, shear) * math.pi / 180)
    T = np.eye(3)
    T[0, 2] = rng.uniform(0.5 - translate, 0.5 + translate) * width
    T[1, 2] = rng.uniform(0.5 - translate, 0.5 + translate) * height
    M = T @ S @ R @ C
    out = np.asarray(
        cv2.warpAffine(image, M[:2], dsize=(width, height), borderValue=(pad_value,) * 3),
        dtype=np.uint8,
    )
    n = boxes.shape[0]
    if n == 0:
        return out, np.zeros((0, 4)), np.zeros(0, dtype=np.int64)
    xy = np.ones((n * 4, 3))
    xy[:, :2] = boxes[:, [0, 1, 2, 3, 0, 3, 2, 1]].reshape(n * 4, 2)
    xy = (xy @ M.T)[:, :2].reshape(n, 8)
    x, y = xy[:, [0, 2, 4, 6]], xy[:, [1, 3, 5, 7]]
    new = np.stack([x.min(1), y.min(1), x.max(1), y.max(1)], axis=1)
    new[:, [0, 2]] = new[:, [0, 2]].clip(0, width)
    new[:, [1, 3]] = new[:, [1, 3]].clip(0, height)
    keep = box_candidates(boxes * s, new, area_thr=0.1)
    return out, new[keep], classes[keep]


def mosaic4(
    images: Sequence[ImageU8],
    boxes: Sequence[FloatArray],
    classes: Sequence[np.ndarray],
    size: int,
    rng: np.random.Generator,
    *,
    pad_value: int = PAD_VALUE,
) -> tuple[ImageU8, FloatArray, np.ndarray]:
    """Tile four images around a random centre on a ``2·size`` square canvas (ultralytics' mosaic).

    The images should already be resized so their long side is ``size``. Pass the result to
    :func:`random_affine` with ``border=(-size // 2, -size // 2)`` to get a ``size`` square.

    Returns:
        ``(canvas, boxes, classes)``: (2S, 2S, 3) uint8, boxes clipped to the canvas (empty ones
        dropped).
    """
    s = size
    yc, xc = (int(rng.uniform(s // 2, 3 * s // 2)) for _ in range(2))
    canvas = np.full((2 * s, 2 * s, 3), pad_value, dtype=np.uint8)
    all_boxes, all_cls = [], []
    for i, (img, b, c) in enumerate(zip(images, boxes, classes, strict=True)):
        h, w = img.shape[:2]
        if i == 0:  # top left
            x1a, y1a, x2a, y2a = max(xc - w, 0), max(yc - h, 0), xc, yc
            x1b, y1b, x2b, y2b = w - (x2a - x1a), h - (y2a - y1a), w, h
        elif i == 1:  # top right
            x1a, y1a, x2a, y2a = xc, max(yc - h, 0), min(xc + w, 2 * s), yc
            x1b, y1b, x2b, y2b = 0, h - (y2a - y1a), min(w, x2a - x1a), h
        elif i == 2:  # bottom left
            x1a, y1a, x2a, y2a = max(xc - w, 0), yc, xc, min(2 * s, yc + h)
            x1b, y1b, x2b, y2b = w - (x2a - x1a), 0, w, min(y2a - y1a, h)
        else:  # bottom right
            x1a, y1a, x2a, y2a = xc, yc, min(xc + w, 2 * s), min(2 * s, yc + h)
            x1b, y1b, x2b, y2b = 0, 0, min(w, x2a - x1a), min(y2a - y1a, h)
        canvas[y1a:y2a, x1a:x2a] = img[y1b:y2b, x1b:x2b]
        padw, padh = x1a - x1b, y1a - y1b
        bb = b.astype(np.float64, copy=True).reshape(-1, 4)
        bb[:, [0, 2]] += padw
        bb[:, [1, 3]] += padh
        # clip to the visible part of this tile
        bb[:, [0, 2]] = bb[:, [0, 2]].clip(x1a, x2a)
        bb[:, [1, 3]] = bb[:, [1, 3]].clip(y1a, y2a)
        all_boxes.append(bb)
        all_cls.append(np.asarray(c, dtype=np.int64).reshape(-1))
    out_b = np.concatenate(all_boxes) if all_boxes else np.zeros((0, 4))
    out_c = np.concatenate(all_cls) if all_cls else np.zeros(0, np.int64)
    keep = (out_b[:, 2] - out_b[:, 0] > 1) & (out_b[:, 3] - out_b[:, 1] > 1)
    return canvas, out_b[keep], out_c[keep]
