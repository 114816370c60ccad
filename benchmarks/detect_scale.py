"""Detection at every scale: real photos from 320 to 1280 px input, tiled far views at 1920×1080.

Two sections:

* ``real``: COCO mAP50 / mAP50-95 (``spotlight.detect.metrics`` through ``evaluate``) of the
  detector on the model card's seeded held-out split of ``../shared/datasets/switch_detection``
  (``split_dataset(ds, (0.8, 0.2), seed=0)``: 12 photos, 21 boxes, both classes collapsed into
  one), at input sizes 320, 640, 960 and 1280 px (``detect(imgsz=S)``, conf 0.001, NMS 0.7).
* ``far``: simulated far views rendered by ``spotlight.sim`` at 1920×1080 (random walls with
  2–4 switches and 0–3 look-alikes, a quarter on cube shelves; camera 2.5–6 m away at up to
  ±45°, 55–75° horizontal field of view). A truth switch counts when its clipped box has a
  shorter side of at least 12 px; it is found when a detection at conf 0.25 overlaps it with
  IoU ≥ 0.5. Variants: the plain letterboxed pass at 640, 1280 and 1920 px, and tiled inference
  (``detect(tile=640, imgsz=640)``). Also false detections per frame (matching no switch) and
  milliseconds per frame (this machine, 1 thread, shared).

Seeds: the far views of ``--far-seed`` (default 1000, never used while building the tiling,
which was tried on seeds 0–9); the real split is the model card's.

Run: ``python benchmarks/detect_scale.py [--weights W.safetensors] [--baseline OLD.safetensors]
[--far-views 60] [--far-seed 1000] [--sections real,far]``.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import print_table, write_result

os.environ.setdefault("OMP_NUM_THREADS", "1")

REAL = (
    Path(os.environ.get("SPOTLIGHT_SHARED", Path(__file__).resolve().parents[2] / "shared"))
    / "datasets"
    / "switch_detection"
)
HELD_OUT = [
    "204.jpg", "218.jpg", "25.jpg", "316.jpg", "318.jpg", "34.jpg",
    "412.jpg", "420.jpg", "5.jpg", "56.jpg", "71.jpg", "82.jpg",
]  # fmt: skip
REAL_SIZES = (320, 640, 960, 1280)
MIN_SIDE = 12.0
FAR_VARIANTS: dict[str, dict[str, Any]] = {
    "plain 640": {"imgsz": 640},
    "plain 1280": {"imgsz": 1280},
    "plain 1920": {"imgsz": 1920},
    "tiled 640": {"imgsz": 640, "tile": 640},
}


def real_section(det: Any) -> dict[str, Any]:
    """mAP of ``det`` on the 12 held-out real photos at each input size."""
    from spotlight.detect import evaluate
    from spotlight.detect.train import load_yolo_dataset, split_dataset

    ds = load_yolo_dataset(REAL / "data.yaml", "train", single_cls=True)
    _, test = split_dataset(ds, (0.8, 0.2), seed=0)
    names = sorted(s.image.name for s in test.samples)
    if names != sorted(HELD_OUT):
        raise SystemExit(f"held-out split differs from the model card's: {names}")
    out = {}
    for size in REAL_SIZES:
        m = evaluate(det, test, imgsz=size, progress=False)
        out[str(size)] = {"map50": m.map50, "map50_95": m.map50_95, "recall": m.recall}
    return out


def _far_view(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """One 1920×1080 far view and its (N, 4) truth switch boxes (clipped, shorter side ≥ 12 px)."""
    from spotlight.geometry import CameraIntrinsics
    from spotlight.sim import SensorModel, random_wall_world, render
    from spotlight.sim._views import random_camera_pose

    rng = np.random.default_rng([25, seed])
    W, H = 1920, 1080
    world = random_wall_world(rng, n_switches=(2, 4), shelf_fraction=0.25)
    hfov = float(rng.uniform(55.0, 75.0))
    f = 0.5 * W / math.tan(math.radians(hfov) / 2)
    K = CameraIntrinsics(f, f, (W - 1) / 2, (H - 1) / 2, W, H)
    target = world.switches[int(rng.integers(len(world.switches)))].center
    T = random_camera_pose(
        target, (1.0, 0.0, 0.0), rng, distance=(2.5, 6.0), max_angle_deg=45.0, min_height=0.25
    )
    sensor = SensorModel(exposure=float(np.exp(rng.normal(0.0, 0.3))), rgb_noise=2.0)
    out = render(world, T, K, rng=rng, sensor=sensor, min_pixels=20, with_depth=False)
    boxes = []
    for t in out.truth:
        if t.kind != "switch":
            continue
        b = t.bbox.clip(W, H)
        if min(b.width, b.height) >= MIN_SIDE:
            boxes.append([b.x1, b.y1, b.x2, b.y2])
    return out.frame.rgb, np.asarray(boxes, dtype=np.float64).reshape(-1, 4)


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w = np.clip(np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0]), 0, None)  # fmt: skip
    h = np.clip(np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1]), 0, None)  # fmt: skip
    inter = w * h
    area = lambda x: (x[:, 2] - x[:, 0]) * (x[:, 3] - x[:, 1])  # noqa: E731
    return inter / np.maximum(area(a)[:, None] + area(b)[None, :] - inter, 1e-9)


def _match(truth: np.ndarray, dets: list[Any]) -> tuple[int, int]:
    """(truth boxes found, detections matching no truth box) at IoU ≥ 0.5, greedy by score."""
    if not dets:
        return 0, 0
    d = np.array([[x.bbox.x1, x.bbox.y1, x.bbox.x2, x.bbox.y2] for x in dets])
    if truth.shape[0] == 0:
        return 0, len(dets)
    iou = _iou(d, truth)
    used = np.zeros(truth.shape[0], dtype=bool)
    false = 0
    for i in range(len(dets)):  # dets come by descending score
        j = int(np.argmax(np.where(used, -1.0, iou[i])))
        if not used[j] and iou[i, j] >= 0.5:
            used[j] = True
        elif iou[i].max() < 0.1:
            false += 1
    return int(used.sum()), false


def far_section(det: Any, views: int, seed: int, variants: list[str]) -> dict[str, Any]:
    """Recall of the 12 px+ switches in 1920×1080 far views, per inference variant."""
    frames = [_far_view(seed + k) for k in range(views)]
    n_truth = sum(t.shape[0] for _, t in frames)
    sides = np.concatenate([np.minimum(t[:, 2] - t[:, 0], t[:, 3] - t[:, 1]) for _, t in frames])
    out: dict[str, Any] = {
        "views": views,
        "seed": seed,
        "switches": n_truth,
        "shorter_side_px_median": float(np.median(sides)),
        "shorter_side_px_p10": float(np.percentile(sides, 10)),
    }
    for name in variants:
        kw = FAR_VARIANTS[name]
        found = false = 0
        small_found = small_n = 0
        t0 = time.perf_counter()
        for rgb, truth in frames:
            dets = det.detect(rgb, conf=0.25, iou=0.7, max_det=100, **kw)
            f, fp = _match(truth, dets)
            found += f
            false += fp
            small = np.minimum(truth[:, 2] - truth[:, 0], truth[:, 3] - truth[:, 1]) < 24
            small_n += int(small.sum())
            if small.any():
                small_found += _match(truth[small], dets)[0]
        ms = 1000 * (time.perf_counter() - t0) / views
        out[name] = {
            "recall": found / max(n_truth, 1),
            "recall_12_24px": small_found / max(small_n, 1),
            "switches_12_24px": small_n,
            "false_per_frame": false / views,
            "ms_per_frame": ms,
        }
    return out


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, run the sections, print tables, write ``results/detect_scale.json``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", type=Path, default=None, help="default: the packaged model")
    ap.add_argument("--baseline", type=Path, default=None, help="also score these weights")
    ap.add_argument("--far-views", type=int, default=60)
    ap.add_argument("--far-seed", type=int, default=1000)
    ap.add_argument("--sections", default="real,far")
    ap.add_argument(
        "--variants",
        default=",".join(FAR_VARIANTS),
        help=f"far-view variants of {list(FAR_VARIANTS)}",
    )
    ap.add_argument("--baseline-far", action="store_true", help="far views for the baseline too")
    ap.add_argument("--out", default="detect_scale")
    a = ap.parse_args(argv)
    import torch

    from spotlight.detect import YoloDetector

    torch.set_num_threads(1)
    models = {"model": a.weights}
    if a.baseline is not None:
        models["baseline"] = a.baseline
    sections = set(a.sections.split(","))
    figures: dict[str, Any] = {"weights": str(a.weights or "packaged"), "baseline": str(a.baseline)}
    for key, path in models.items():
        det = YoloDetector.default() if path is None else YoloDetector.from_checkpoint(path)
        fig: dict[str, Any] = {}
        if "real" in sections:
            fig["real"] = real_section(det)
            rows = [
                {"imgsz": s, **{k: round(v, 3) for k, v in r.items()}}
                for s, r in fig["real"].items()
            ]
            print_table(rows, title=f"{key}: real held-out photos (12 images, 21 boxes)")
        if "far" in sections and (key == "model" or a.baseline_far):
            variants = a.variants.split(",")
            fig["far"] = far = far_section(det, a.far_views, a.far_seed, variants)
            rows = [{"variant": n, **{k: round(v, 3) for k, v in far[n].items()}} for n in variants]
            print_table(
                rows,
                title=f"{key}: far views 1920x1080, {far['switches']} switches >= 12 px "
                f"(median shorter side {far['shorter_side_px_median']:.0f} px), seed {a.far_seed}",
            )
        figures[key] = fig
    print(write_result(a.out, figures))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
