"""Batches for training and validation: cached decoded images, augmentation, collation."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor

from spotlight._typing import FloatArray, ImageU8
from spotlight.detect.train._augment import (
    AugmentParams,
    hflip,
    letterbox,
    mosaic4,
    random_affine,
    random_hsv,
    resize_long_side,
    zoom_gain,
)
from spotlight.detect.train._dataset import Sample
from spotlight.errors import InvalidInputError

__all__ = ["AugmentParams", "BatchSource", "collate", "read_rgb"]


def read_rgb(path: object) -> ImageU8:
    """Read an image file as (H, W, 3) uint8 RGB.

    Raises:
        InvalidInputError: If the file cannot be decoded.
    """
    import cv2

    data = np.fromfile(str(path), dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if img is None:
        raise InvalidInputError(f"image: cannot read {path}", argument="image")
    out = np.asarray(cv2.cvtColor(img, cv2.COLOR_BGR2RGB), dtype=np.uint8)
    return out


class BatchSource:
    """Images of a dataset resized to ``load_size`` on the long side (cached on first use).

    With ``load_size`` larger than ``imgsz`` (native-resolution training), a training item is an
    ``imgsz`` crop of the loaded image, centred on a random box (or a random point) and scaled
    by the affine gain, so small objects keep their pixels; validation letterboxes the whole
    loaded image.

    Args:
        samples: The dataset samples.
        imgsz: Network input side (multiple of 32).
        cache: Keep decoded, resized images in memory.
        load_size: Long side images are loaded at (default ``imgsz``: whole images).
    """

    def __init__(
        self,
        samples: Sequence[Sample],
        imgsz: int,
        *,
        cache: bool = True,
        load_size: int | None = None,
    ) -> None:
        self.samples = list(samples)
        self.imgsz = imgsz
        self.load_size = imgsz if load_size is None else load_size
        self.cache = cache
        self._cache: dict[int, tuple[ImageU8, FloatArray]] = {}

    def __len__(self) -> int:
        return len(self.samples)

    def load(self, i: int) -> tuple[ImageU8, FloatArray, np.ndarray]:
        """Image i resized (long side = imgsz), its boxes in the resized pixels, its classes."""
        s = self.samples[i]
        hit = self._cache.get(i)
        if hit is None:
            img, _ = resize_long_side(read_rgb(s.image), self.load_size)
            sy = img.shape[0] / s.height
            sx = img.shape[1] / s.width
            boxes = s.boxes * np.array([sx, sy, sx, sy])
            hit = (img, boxes)
            if self.cache:
                self._cache[i] = hit
        return hit[0], hit[1], s.classes

    def train_item(
        self, i: int, rng: np.random.Generator, aug: AugmentParams, *, use_mosaic: bool
    ) -> tuple[ImageU8, FloatArray, np.ndarray]:
        """One augmented ``imgsz`` square with its boxes and classes."""
        S = self.imgsz
        if use_mosaic and rng.random() < aug.mosaic:
            idx = [i, *rng.integers(0, len(self), 3).tolist()]
            parts = [self.load(j) for j in idx]
            canvas, b, c = mosaic4(
                [p[0] for p in parts], [p[1] for p in parts], [p[2] for p in parts], S, rng
            )
            img, b, c = random_affine(
                canvas,
                b,
                c,
                rng,
                aug,
                border=(-S // 2, -S // 2),
            )
        elif self.load_size > S:
            im0, b0, c0 = self.load(i)
            z = zoom_gain(rng, aug)
            img, b, c = random_affine(
                im0,
                b0,
                c0,
                rng,
                aug,
                out_size=(S, S),
                center=_crop_center(im0.shape[:2], b0, rng, on_box=z > 1),
                gain=z,
            )
        else:
            im0, b0, c0 = self.load(i)
            lb = letterbox(im0, b0, S, scaleup=False)
            z = zoom_gain(rng, aug)
            center = _crop_center(lb.image.shape[:2], lb.boxes, rng, on_box=True) if z > 1 else None
            img, b, c = random_affine(lb.image, lb.boxes, c0, rng, aug, center=center, gain=z)
        img = random_hsv(img, rng, hgain=aug.hsv_h, sgain=aug.hsv_s, vgain=aug.hsv_v)
        if rng.random() < aug.fliplr:
            img, b = hflip(img, b)
        return img, b, c

    def val_item(self, i: int) -> tuple[ImageU8, float, tuple[float, float]]:
        """Letterboxed ``imgsz`` square, with the total ratio and pad back to the original image."""
        im0, _, _ = self.load(i)
        s = self.samples[i]
        lb = letterbox(im0, np.zeros((0, 4)), self.imgsz, scaleup=False)
        ratio = lb.ratio * im0.shape[1] / s.width
        return lb.image, ratio, lb.pad


def _crop_center(
    shape: tuple[int, ...], boxes: FloatArray, rng: np.random.Generator, *, on_box: bool = False
) -> tuple[float, float]:
    """A crop centre: a random box's centre half the time (``on_box``: always), else uniform."""
    h, w = shape[0], shape[1]
    if boxes.shape[0] and (on_box or rng.random() < 0.5):
        x1, y1, x2, y2 = boxes[int(rng.integers(boxes.shape[0]))]
        return float(x1 + x2) / 2, float(y1 + y2) / 2
    return float(rng.uniform(0, w)), float(rng.uniform(0, h))


def collate(
    items: Sequence[tuple[ImageU8, FloatArray, np.ndarray]],
) -> tuple[Tensor, Tensor]:
    """Stack images to (B, 3, S, S) float in [0, 1] and targets to (T, 6) ``b, cls, x1, y1, x2, y2``."""
    imgs = np.stack([it[0] for it in items])
    x = torch.from_numpy(imgs).permute(0, 3, 1, 2).float().div_(255.0)
    rows = []
    for bi, (_, b, c) in enumerate(items):
        if b.shape[0]:
            rows.append(
                np.concatenate(
                    [np.full((b.shape[0], 1), bi), c.reshape(-1, 1).astype(np.float64), b], 1
                )
            )
    t = torch.from_numpy(np.concatenate(rows)).float() if rows else torch.zeros(0, 6)
    return x.contiguous(), t
