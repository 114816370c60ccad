"""Tiny synthetic YOLO datasets for the training tests (filled rectangles on noise)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def make_image(rng: np.random.Generator, w: int, h: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """RGB image with ``n`` bright rectangles; returns it and (n, 4) xyxy edge boxes."""
    img = rng.integers(0, 60, (h, w, 3), dtype=np.uint8)
    boxes = []
    for _ in range(n):
        bw, bh = rng.integers(w // 8, w // 3), rng.integers(h // 8, h // 3)
        x1, y1 = rng.integers(0, w - bw), rng.integers(0, h - bh)
        img[y1 : y1 + bh, x1 : x1 + bw] = (230, 230, 200)
        boxes.append([x1, y1, x1 + bw, y1 + bh])
    return img, np.asarray(boxes, dtype=np.float64).reshape(-1, 4)


def write_dataset(
    root: Path, n_train: int = 6, n_val: int = 2, *, seed: int = 0, size: int = 96
) -> Path:
    rng = np.random.default_rng(seed)
    for split, n in (("train", n_train), ("val", n_val)):
        (root / "images" / split).mkdir(parents=True, exist_ok=True)
        (root / "labels" / split).mkdir(parents=True, exist_ok=True)
        for i in range(n):
            img, boxes = make_image(rng, size, size * 3 // 4, int(rng.integers(1, 3)))
            cv2.imwrite(str(root / "images" / split / f"{i}.png"), img[:, :, ::-1])
            h, w = img.shape[:2]
            lines = [
                f"0 {(b[0] + b[2]) / 2 / w} {(b[1] + b[3]) / 2 / h} {(b[2] - b[0]) / w} {(b[3] - b[1]) / h}"
                for b in boxes
            ]
            (root / "labels" / split / f"{i}.txt").write_text("\n".join(lines) + "\n")
    y = root / "data.yaml"
    y.write_text("path: .\ntrain: images/train\nval: images/val\nnames:\n  0: switch\n")
    return y
