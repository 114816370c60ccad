"""Detector speed: torch eager vs fused vs fused+channels_last vs onnxruntime, and NMS.

Measured here, in one run: ``forward_raw`` (the bare network) and ``detect`` (letterbox + to-tensor +
forward + NMS + box mapping + ``Detection`` objects) for YOLOv8n and YOLOv8s at 640 and YOLOv8l at
1280, plus the pure-torch NMS alone at conf 0.001 on ~8k and ~33k candidates.

**ultralytics is not installed anywhere here** (not in the library, its tests or this
environment). The comparison figures are the documented anchor measurements of ultralytics
8.4.190 on this machine type (``../shared/reference/yolo-cpu-anchor.md``: torch 2.13.0+cpu,
2 threads, median of 20 after 3 warm-ups); they are copied into ``ANCHOR`` below and each row's
ratio is ours / anchor. The anchor numbers were taken on a quiet machine, so a ratio is only
meaningful when this run was quiet too: before every measurement the script waits (up to
``--max-wait-s``) until other processes use < ``--quiet-cores`` CPU, records how much CPU other
processes used during the timed runs, and repeats a measurement once when that exceeded 0.25 core.

Models: the fixture checkpoint ``yolov8n_nc1.pt`` (YOLOv8n, nc=1). The anchor's YOLOv8s nc=3
checkpoint is not shipped, and there is no YOLOv8l checkpoint at all, so those are the same
architectures with seeded random weights (speed does not depend on the weight values; at conf 0.25
neither has candidates, as in the anchor). Inputs are synthetic S×S pictures (gradient, noise,
rectangles), so the letterbox does no resizing or padding, as in the anchor.

Run: ``python benchmarks/detect.py [--repeats 20] [--quick] [--models n640,s640,l1280]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, print_table, write_result

REPO = Path(__file__).resolve().parents[1]
FIXTURES = (
    Path(os.environ.get("SPOTLIGHT_SHARED", REPO.parent / "shared")) / "fixtures" / "ultralytics"
)
THREADS = 2

#: ultralytics 8.4.190 anchor figures, ms, median (yolo-cpu-anchor.md, torch 2.13.0+cpu, 2 threads).
ANCHOR: dict[str, float] = {
    "n640/forward/eager": 58.0,
    "n640/forward/fused": 58.0,
    "n640/forward/fused+cl": 51.0,
    "n640/forward/onnxruntime": 47.0,
    "n640/detect/fused+cl": 62.0,  # predict() conf 0.25: fused, channels_last, TorchNMS
    "s640/forward/eager": 187.0,
    "s640/forward/fused": 172.0,
    "s640/forward/fused+cl": 168.0,
    "s640/forward/onnxruntime": 168.0,
    "s640/detect/fused+cl": 172.0,
    "nms/8083/torchnms": 161.0,
    "nms/8083/torchvision": 53.0,
    "nms/32963/torchnms": 1385.0,
    "nms/32963/torchvision": 562.0,
    # 1 thread (ultralytics' own default here): predict() conf 0.25, and TorchNMS
    "1t/n640/detect": 100.0,
    "1t/nms/8083": 178.0,
    "1t/nms/32963": 1589.0,
}


# -- load guard ---------------------------------------------------------------------------------
def _cpu_busy_s() -> float:
    with open("/proc/stat") as fh:
        parts = fh.readline().split()[1:]
    vals = [int(v) for v in parts]
    idle = vals[3] + (vals[4] if len(vals) > 4 else 0)
    return (sum(vals[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def _own_cpu_s() -> float:
    t = os.times()
    return t.user + t.system


class LoadMeter:
    """CPU cores used by *other* processes over an interval (system busy minus our own)."""

    def __enter__(self) -> LoadMeter:
        self.t0, self.b0, self.o0 = time.perf_counter(), _cpu_busy_s(), _own_cpu_s()
        return self

    def __exit__(self, *exc: object) -> None:
        dt = max(time.perf_counter() - self.t0, 1e-6)
        self.others = max(0.0, (_cpu_busy_s() - self.b0) - (_own_cpu_s() - self.o0)) / dt


def wait_quiet(max_wait_s: float, quiet: float) -> float:
    """Wait until other processes use < ``quiet`` cores (sampled over 0.5 s); returns the last sample."""
    deadline = time.perf_counter() + max_wait_s
    while True:
        with LoadMeter() as m:
            time.sleep(0.5)
        if m.others < quiet or time.perf_counter() > deadline:
            return m.others


def measure(
    fn: Callable[[], Any], *, repeats: int, warmup: int, max_wait_s: float, quiet: float
) -> dict[str, float]:
    import torch

    for attempt in range(2):
        torch.set_num_threads(THREADS)
        before = wait_quiet(max_wait_s, quiet)
        for _ in range(warmup):
            fn()
        samples = []
        with LoadMeter() as m:
            for _ in range(repeats):
                torch.set_num_threads(THREADS)
                t0 = time.perf_counter()
                fn()
                samples.append((time.perf_counter() - t0) * 1e3)
        if torch.get_num_threads() != THREADS:
            raise RuntimeError("torch thread count changed during timing")
        if m.others <= 0.25 or attempt == 1:
            break
    s = np.array(samples)
    return {
        "median_ms": float(np.median(s)),
        "min_ms": float(s.min()),
        "max_ms": float(s.max()),
        "n": len(samples),
        "others_cores_before": round(before, 2),
        "others_cores_during": round(m.others, 2),
    }


# -- inputs -------------------------------------------------------------------------------------
def synthetic_image(size: int, seed: int = 0) -> np.ndarray:
    """(size, size, 3) uint8 RGB: gradient, noise and 14 filled rectangles."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32) / size
    img = np.stack([xx * 200, yy * 200, (1 - xx) * 120 + 40], axis=2)
    img += rng.normal(0, 12, img.shape)
    for _ in range(14):
        x1, y1 = rng.integers(0, size * 0.8, 2)
        w, h = rng.integers(size // 20, size // 4, 2)
        img[y1 : y1 + h, x1 : x1 + w] = rng.integers(0, 256, 3)
    return np.clip(img, 0, 255).astype(np.uint8)


def _detectors(key: str, tmp: Path) -> tuple[dict[str, Any], int]:
    from spotlight.detect import OnnxDetector, YoloDetector

    scale, size = key[0], int(key[1:])
    if scale == "n" and (FIXTURES / "yolov8n_nc1.pt").is_file():

        def load(fuse: bool, cl: bool) -> YoloDetector:
            return YoloDetector.from_checkpoint(
                FIXTURES / "yolov8n_nc1.pt", fuse=fuse, channels_last=cl
            )
    else:
        nc = 3 if scale == "s" else 1
        base = YoloDetector.from_config(scale=scale, nc=nc, seed=0)
        path = base.save(tmp / f"{key}.safetensors")

        def load(fuse: bool, cl: bool) -> YoloDetector:
            return YoloDetector.from_checkpoint(path, fuse=fuse, channels_last=cl)

    dets: dict[str, Any] = {
        "eager": load(False, False),
        "fused": load(True, False),
        "fused+cl": load(True, True),
    }
    onnx_path = dets["fused"].export_onnx(tmp / f"{key}.onnx", imgsz=size, dynamic=False)
    dets["onnxruntime"] = OnnxDetector(onnx_path, threads=THREADS)
    return dets, size


def bench_model(key: str, args: argparse.Namespace, tmp: Path) -> list[dict[str, Any]]:
    import torch

    from spotlight.detect import letterbox, to_input_tensor

    dets, size = _detectors(key, tmp)
    img = synthetic_image(size)
    lb, _ = letterbox(img, size)
    x = to_input_tensor([lb]).contiguous()
    rows = []
    kw = {
        "repeats": args.repeats,
        "warmup": args.warmup,
        "max_wait_s": args.max_wait_s,
        "quiet": args.quiet_cores,
    }
    wanted = set(args.variants.split(","))
    for variant, det in dets.items():
        if variant not in wanted:
            continue
        for what in ("forward", "detect"):

            def fn(d: Any = det, what: str = what) -> Any:
                if what == "forward":
                    return d.forward_raw(x)
                return d.detect(img, conf=0.25, imgsz=size)

            with torch.inference_mode():
                r = measure(fn, **kw)
            anchor = ANCHOR.get(f"{key}/{what}/{variant}")
            rows.append({
                "model": f"YOLOv8{key[0]} {size}", "what": what, "variant": variant,
                **{k: round(v, 2) if isinstance(v, float) else v for k, v in r.items()},
                "ultralytics_ms": anchor,
                "ratio_vs_ultralytics": round(r["median_ms"] / anchor, 3) if anchor else None,
            })  # fmt: skip
            print_table([rows[-1]])
            sys.stdout.flush()
    return rows


_RAWS: list[tuple[str, Any]] = []  # (name, raw output) shared by the NMS and 1-thread sections


def bench_nms(args: argparse.Namespace) -> list[dict[str, Any]]:
    import torch

    from spotlight.detect import YoloDetector, letterbox, non_max_suppression, to_input_tensor

    raws: list[tuple[str, torch.Tensor]] = []
    if (FIXTURES / "raw_640.npy").is_file():
        raws.append(("fixture raw_640", torch.from_numpy(np.load(FIXTURES / "raw_640.npy"))))
    if (FIXTURES / "yolov8n_nc1.pt").is_file() and not args.quick:
        det = YoloDetector.from_checkpoint(FIXTURES / "yolov8n_nc1.pt")
        lb, _ = letterbox(synthetic_image(1280), 1280)
        raws.append(("YOLOv8n 1280 synthetic", det.forward_raw(to_input_tensor([lb]))))
    _RAWS[:] = raws
    rows = []
    kw = {
        "repeats": args.repeats,
        "warmup": args.warmup,
        "max_wait_s": args.max_wait_s,
        "quiet": args.quiet_cores,
    }
    for name, raw in raws:
        n_cand = int((raw[0, 4:].amax(0) > 0.001).sum())
        anchor_n = 8083 if raw.shape[2] == 8400 else 32963
        (res,) = non_max_suppression(raw, 0.001, 0.7, max_det=300)
        r = measure(lambda raw=raw: non_max_suppression(raw, 0.001, 0.7, max_det=300), **kw)
        tn, tv = ANCHOR[f"nms/{anchor_n}/torchnms"], ANCHOR[f"nms/{anchor_n}/torchvision"]
        rows.append({
            "input": name, "candidates": n_cand, "kept": len(res.det),
            **{k: round(v, 2) if isinstance(v, float) else v for k, v in r.items()},
            "ultralytics_torchnms_ms": tn, "torchvision_ms": tv,
            "ratio_vs_torchnms": round(r["median_ms"] / tn, 3),
            "ratio_vs_torchvision": round(r["median_ms"] / tv, 3),
        })  # fmt: skip
        print_table([rows[-1]])
        sys.stdout.flush()
    return rows


def bench_single_thread(args: argparse.Namespace) -> list[dict[str, Any]]:
    """1-thread wall and process-CPU time: CPU time barely depends on other processes' load.

    A 1-thread run is never descheduled in an OpenMP barrier, so its CPU time approximates the
    quiet-machine wall time even when the machine is busy (caches and SMT siblings still add some).
    """
    import torch

    from spotlight.detect import YoloDetector, non_max_suppression

    if not (FIXTURES / "yolov8n_nc1.pt").is_file():
        return []
    det = YoloDetector.from_checkpoint(FIXTURES / "yolov8n_nc1.pt")
    img = synthetic_image(640)
    cases: list[tuple[str, str, Callable[[], Any]]] = [
        ("YOLOv8n 640 detect conf 0.25 (fused+cl)", "1t/n640/detect", lambda: det.detect(img)),
    ]
    for name, raw in _RAWS:
        n_cand = int((raw[0, 4:].amax(0) > 0.001).sum())
        key = "1t/nms/8083" if raw.shape[2] == 8400 else "1t/nms/32963"
        cases.append(
            (
                f"NMS {n_cand} candidates ({name})",
                key,
                lambda raw=raw: non_max_suppression(raw, 0.001, 0.7),
            )
        )
    rows = []
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        for name, key, fn in cases:
            for _ in range(args.warmup):
                fn()
            wall, cpu = [], []
            with torch.inference_mode():
                for _ in range(args.repeats):
                    t0, c0 = time.perf_counter(), time.process_time()
                    fn()
                    cpu.append((time.process_time() - c0) * 1e3)
                    wall.append((time.perf_counter() - t0) * 1e3)
            anchor = ANCHOR[key]
            rows.append({
                "case": name, "wall_median_ms": round(float(np.median(wall)), 2),
                "cpu_median_ms": round(float(np.median(cpu)), 2),
                "ultralytics_1thread_ms": anchor,
                "cpu_ratio_vs_ultralytics": round(float(np.median(cpu)) / anchor, 3),
            })  # fmt: skip
    finally:
        torch.set_num_threads(old)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--models", default="n640,s640,l1280")
    parser.add_argument("--max-wait-s", type=float, default=60.0)
    parser.add_argument("--quiet-cores", type=float, default=0.2)
    parser.add_argument("--quick", action="store_true", help="5 repeats, n640 only, no 1280 NMS")
    parser.add_argument("--tag", default="", help="write results/detect_<tag>.json instead")
    parser.add_argument("--no-nms", action="store_true", help="skip the NMS and 1-thread sections")
    parser.add_argument("--variants", default="eager,fused,fused+cl,onnxruntime")
    args = parser.parse_args(argv)
    if args.quick:
        args.repeats, args.warmup, args.models, args.max_wait_s = 5, 1, "n640", 5.0
    import torch

    torch.set_num_threads(THREADS)
    load_start = os.getloadavg()
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as td:
        for key in args.models.split(","):
            rows += bench_model(key.strip(), args, Path(td))
    nms_rows = [] if args.no_nms else bench_nms(args)
    single = [] if args.no_nms else bench_single_thread(args)
    print_table(rows, title=f"forward_raw / detect (conf 0.25), {THREADS} threads, ms")
    print_table(nms_rows, title="NMS alone, conf 0.001, iou 0.7, max_det 300, ms")
    print_table(single, title="1 thread: wall and process-CPU time (load-robust), ms")
    best_torch = {
        r["model"]: min(
            q["median_ms"] for q in rows
            if q["model"] == r["model"] and q["what"] == "forward" and q["variant"] != "onnxruntime"
        )
        for r in rows
    }  # fmt: skip
    summary = {
        r["model"]: {
            "onnxruntime_forward_ms": r["median_ms"],
            "best_torch_forward_ms": best_torch[r["model"]],
            "onnx_vs_best_torch": round(r["median_ms"] / best_torch[r["model"]], 3),
        }
        for r in rows
        if r["what"] == "forward" and r["variant"] == "onnxruntime"
    }
    print_table(
        [{"model": k, **v} for k, v in summary.items()], title="onnxruntime vs best torch forward"
    )
    others = [r["others_cores_during"] for r in rows + nms_rows]
    path = write_result(
        f"detect_{args.tag}" if args.tag else "detect",
        {
            "threads": THREADS,
            "repeats": args.repeats,
            "warmup": args.warmup,
            "loadavg_at_start": load_start,
            "others_cores_during_max": max(others) if others else None,
            "quiet": bool(others) and max(others) <= 0.25,
            "comparison": "ultralytics NOT installed; ultralytics figures are the documented anchor "
            "(../shared/reference/yolo-cpu-anchor.md, ultralytics 8.4.190, torch 2.13.0+cpu, 2 threads)",
            "rows": rows,
            "nms": nms_rows,
            "onnx_vs_torch": summary,
            "single_thread": single,
            "machine": machine_info(),
        },
    )
    print(
        f"\nwrote {path}; other processes used up to {max(others) if others else 0:.2f} cores during timing"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
