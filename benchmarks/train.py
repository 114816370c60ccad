"""Training throughput: images/s of a full training step (augment + forward + loss + backward + step).

Rows: model (YOLOv8n and the default model's width-0.125 variant) × imgsz (320, 640) × torch
threads (1, 2), batch 8, on synthetic 640×480 images with rectangles (mosaic + affine + HSV +
flip, as in training). Every row is measured in the same run; the machine is shared and noisy,
so compare rows of one run (the ratio columns) rather than absolute numbers across runs. The 1-min
load average is recorded before each row.

Run: ``python benchmarks/train.py [--steps 4] [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, print_table, write_result

from spotlight.detect._model import build_model
from spotlight.detect.train._augment import (
    hflip,
    mosaic4,
    random_affine,
    random_hsv,
    resize_long_side,
)
from spotlight.detect.train._data import AugmentParams, collate
from spotlight.detect.train._loss import DetectionLoss


def _images(n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    out = []
    for _ in range(n):
        img = rng.integers(0, 80, (480, 640, 3), dtype=np.uint8)
        boxes = []
        for _ in range(3):
            x, y = rng.integers(0, 560), rng.integers(0, 400)
            img[y : y + 60, x : x + 50] = 220
            boxes.append([x, y, x + 50, y + 60])
        out.append((img, np.array(boxes, float), np.zeros(3, np.int64)))
    return out


def _batch(pool, imgsz: int, batch: int, rng: np.random.Generator):
    aug = AugmentParams()
    resized = []
    for img, b, c in pool:
        im, r = resize_long_side(img, imgsz)
        resized.append((im, b * r, c))
    items = []
    for _ in range(batch):
        idx = rng.integers(0, len(resized), 4)
        parts = [resized[i] for i in idx]
        canvas, bb, cc = mosaic4(
            [p[0] for p in parts], [p[1] for p in parts], [p[2] for p in parts], imgsz, rng
        )
        im, bb, cc = random_affine(canvas, bb, cc, rng, aug, border=(-imgsz // 2, -imgsz // 2))
        im = random_hsv(im, rng)
        if rng.random() < 0.5:
            im, bb = hflip(im, bb)
        items.append((im, bb, cc))
    return collate(items)


def measure(
    width: float | None, imgsz: int, threads: int, steps: int, batch: int
) -> dict[str, object]:
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    model = build_model("n", nc=1, width=width) if width else build_model("n", nc=1)
    model.train()
    crit = DetectionLoss(1, model.stride.tolist())
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    pool = _images(8, rng)
    load = os.getloadavg()[0]
    times = []
    for i in range(steps + 1):
        t0 = time.perf_counter()
        x, t = _batch(pool, imgsz, batch, rng)
        loss, _ = crit(model(x), t)
        opt.zero_grad()
        loss.backward()
        opt.step()
        if i:  # first step is warm-up
            times.append(time.perf_counter() - t0)
    med = float(np.median(times))
    return {
        "model": "yolov8n" if not width else f"n, width {width}",
        "params_M": round(model.num_parameters() / 1e6, 2),
        "imgsz": imgsz,
        "threads": threads,
        "batch": batch,
        "step_s_median": round(med, 3),
        "images_per_s": round(batch / med, 2),
        "loadavg_1m_before": round(load, 2),
    }


def main(argv: list[str] | None = None) -> dict[str, object]:
    ap = argparse.ArgumentParser(description="training throughput")
    ap.add_argument("--steps", type=int, default=4)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--quick", action="store_true", help="1 step, imgsz 320 only")
    a = ap.parse_args(argv)
    sizes = (320,) if a.quick else (320, 640)
    steps = 1 if a.quick else a.steps
    rows = []
    for width in (None, 0.125):
        for imgsz in sizes:
            for threads in (2, 1):
                rows.append(measure(width, imgsz, threads, steps, a.batch))
    base = {(r["model"], r["imgsz"]): r["images_per_s"] for r in rows if r["threads"] == 2}
    for r in rows:
        r["ratio_vs_2_threads"] = round(
            float(r["images_per_s"]) / float(base[(r["model"], r["imgsz"])]), 2
        )
    print_table(rows, title="training throughput (images/s, full step incl. augmentation)")
    figures = {"rows": rows, "note": "2 shared CPU cores; compare within one run"}
    write_result("train", figures)
    return figures


if __name__ == "__main__":
    machine_info()
    main()
