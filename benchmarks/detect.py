"""Detector speed: plain torch (eager, fused, fused+channels_last), the default fast path, onnxruntime.

Measured here, in one run: ``forward_raw`` (the bare network) and ``detect`` (letterbox + to-tensor +
forward + NMS + box mapping + ``Detection`` objects) for YOLOv8n and YOLOv8s at 640 and YOLOv8l at
1280, plus the pure-torch NMS alone at conf 0.001 on ~8k and ~33k candidates.

Variants: ``eager`` / ``fused`` / ``fused+cl`` are the plain network (``fast=False``) unfused,
BatchNorm-folded, and folded + channels-last; ``default`` is what ``YoloDetector.from_checkpoint(path)``
gives (fused, channels-last, the fast path of ``spotlight.detect._fast``); ``onnxruntime`` is
``OnnxDetector`` on a static-shape ``export_onnx``. All (variant, forward|detect) cells of a model are
timed **interleaved**: each round calls every cell once, so a load burst hits all of them alike and
the ratios between cells are fair even on a busy machine.

**ultralytics is never installed in this project's environment** (not in the library, its tests or
``.venv``). Without ``--ultralytics-python`` the comparison figures are the documented anchor measurements of ultralytics
8.4.190 on this machine type (``../shared/reference/yolo-cpu-anchor.md``: torch 2.13.0+cpu,
2 threads, median of 20 after 3 warm-ups); they are copied into ``ANCHOR`` below and each row's
ratio is ours / anchor. The anchor numbers were taken on a quiet machine, so a ratio to them is only
meaningful when this run was quiet too: before every round the script waits (up to ``--max-wait-s``)
until other processes use < ``--quiet-cores`` CPU, and a round during which they used more than
0.25 core is discarded and repeated (the count is reported). The final GOALS table prints the
issue's ratios: ``detect`` (default path) / ``predict()`` (goal <= 0.85) and onnxruntime forward /
best torch forward (goal < 1), from medians and from minima.

Models: the fixture checkpoint ``yolov8n_nc1.pt`` (YOLOv8n, nc=1). The anchor's YOLOv8s nc=3
checkpoint is not shipped, and there is no YOLOv8l checkpoint at all, so those are the same
architectures with seeded random weights (speed does not depend on the weight values; at conf 0.25
neither has candidates, as in the anchor). Inputs are synthetic S×S pictures (gradient, noise,
rectangles), so the letterbox does no resizing or padding, as in the anchor.

Side by side: with ``--ultralytics-python PY`` (a throwaway venv from ``scripts/make_ultralytics_env.sh``)
ultralytics 8.4.190 itself is timed in the same run, interleaved round by round with our cells (a
subprocess that waits on its stdin between calls), and the goals use its ``predict()`` median
instead of the anchor.

Run: ``python benchmarks/detect.py [--repeats 20] [--quick] [--models n640,s640,l1280]
[--variants eager,fused,fused+cl,default,onnxruntime] [--detect-variants default] [--calls 3]
[--ultralytics-python PY] [--no-nms]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import HELPER_PIDS, LoadMeter, machine_info, print_table, write_result
from _common import wait_quiet as _wait_quiet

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


# -- load guard (benchmarks/_common.py) ------------------------------------------------------
def wait_quiet(max_wait_s: float, quiet: float) -> float:
    """Wait until other processes use < ``quiet`` cores; returns the last sample (cores)."""
    return _wait_quiet(max_wait_s, quiet)["others_cores"]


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


# -- the side-by-side ultralytics baseline (a subprocess in a throwaway venv) -------------------
class Reported(float):
    """A duration (ms) measured by a helper process; ``measure_interleaved`` uses it as the sample."""


class UltralyticsWorker:
    """``_ultralytics_worker.py`` under another venv's interpreter, driven one call at a time.

    The worker blocks on its stdin between calls, so it never runs while this process times its
    own cells; its CPU time counts as ours for the load guard (``HELPER_PIDS``).
    """

    def __init__(self, python: str, key: str, img: np.ndarray, tmp: Path) -> None:
        scale, size = key[0], int(key[1:])
        image = tmp / f"{key}_image.npy"
        np.save(image, img)
        cmd = [python, str(Path(__file__).with_name("_ultralytics_worker.py")),
               "--image", str(image), "--imgsz", str(size), "--threads", str(THREADS),
               "--tmp", str(tmp)]  # fmt: skip
        if scale == "n" and (FIXTURES / "yolov8n_nc1.pt").is_file():
            cmd += ["--checkpoint", str(FIXTURES / "yolov8n_nc1.pt")]
        else:  # the same architecture and class count as _detectors' seeded model
            cmd += ["--scale", scale, "--nc", "3" if scale == "s" else "1"]
        env = {**os.environ, "YOLO_OFFLINE": "1", "YOLO_VERBOSE": "False"}
        self.proc = subprocess.Popen(
            cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env
        )
        HELPER_PIDS.add(self.proc.pid)
        self.info = self._read()
        if not self.info.get("ready"):
            raise RuntimeError(f"ultralytics worker did not start: {self.info}")

    def _read(self) -> dict[str, Any]:
        assert self.proc.stdout is not None
        while True:
            line = self.proc.stdout.readline()
            if not line:
                raise RuntimeError(f"ultralytics worker exited (code {self.proc.poll()})")
            if line.startswith("{"):
                out: dict[str, Any] = json.loads(line)
                return out

    def call(self, command: str) -> Reported:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        reply = self._read()
        if reply.get("threads") != THREADS:
            raise RuntimeError(f"ultralytics worker ran on {reply.get('threads')} threads")
        return Reported(reply["ms"])

    def close(self) -> None:
        if self.proc.poll() is None and self.proc.stdin is not None:
            self.proc.stdin.write("quit\n")
            self.proc.stdin.flush()
            self.proc.wait(timeout=30)
        HELPER_PIDS.discard(self.proc.pid)


# -- inputs -------------------------------------------------------------------------------------
def synthetic_image(size: int, seed: int = 0) -> np.ndarray:
    """(size, size, 3) uint8 RGB: gradient, noise and 14 filled rectangles."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32) / size
    img = np.stack([xx * 200, yy * 200, (1 - xx) * 120 + 40], axis=2)
    img += rng.normal(0, 12, img.shape)
    for _ in range(14):
        x1, y1 = rng.integers(0, int(size * 0.8), 2)
        w, h = rng.integers(size // 20, size // 4, 2)
        img[y1 : y1 + h, x1 : x1 + w] = rng.integers(0, 256, 3)
    out: np.ndarray = np.clip(img, 0, 255).astype(np.uint8)
    return out


def _detectors(key: str, tmp: Path, wanted: set[str]) -> tuple[dict[str, Any], int]:
    from spotlight.detect import OnnxDetector, YoloDetector

    scale, size = key[0], int(key[1:])
    if scale == "n" and (FIXTURES / "yolov8n_nc1.pt").is_file():
        path = FIXTURES / "yolov8n_nc1.pt"
    else:
        nc = 3 if scale == "s" else 1
        base = YoloDetector.from_config(scale=scale, nc=nc, seed=0)
        path = base.save(tmp / f"{key}.safetensors")

    def load(fuse: bool, cl: bool, fast: bool = False) -> YoloDetector:
        return YoloDetector.from_checkpoint(path, fuse=fuse, channels_last=cl, fast=fast)

    makers: dict[str, Callable[[], Any]] = {
        "eager": lambda: load(False, False),
        "fused": lambda: load(True, False),
        "fused+cl": lambda: load(True, True),
        "default": lambda: load(True, True, fast=True),  # YoloDetector's default path
    }
    dets: dict[str, Any] = {k: make() for k, make in makers.items() if k in wanted}
    if "onnxruntime" in wanted:
        onnx_path = load(True, False).export_onnx(tmp / f"{key}.onnx", imgsz=size, dynamic=False)
        dets["onnxruntime"] = OnnxDetector(onnx_path, threads=THREADS)
    return dets, size


def measure_interleaved(
    fns: dict[str, Callable[[], Any]],
    *,
    repeats: int,
    warmup: int,
    max_wait_s: float,
    quiet: float,
    max_others: float = 0.25,
    calls: int = 3,
) -> dict[str, dict[str, float]]:
    """Time every ``fns`` entry round-robin (one call each per round), for A/B ratios in one process.

    Before each round the machine must be quiet (other processes < ``quiet`` cores, waiting up to
    ``max_wait_s``); a round during which others used more than ``max_others`` cores is discarded
    and repeated (at most ``2 * repeats`` extra rounds), so a load burst hits all variants alike
    or none of them. In a round each cell is called ``calls`` times in a row and the first call is
    not timed: it absorbs what the previous cell left behind (worker threads of OpenMP, onnxruntime
    or a helper process still spinning, caches holding another model), so the timed calls are
    steady-state back-to-back calls, as the anchor measured them. The order rotates by one cell per
    round, so no cell always follows the same one.
    """
    import torch

    for fn in fns.values():
        for _ in range(warmup):
            torch.set_num_threads(THREADS)
            fn()
    if calls < 2:
        raise ValueError("calls must be >= 2 (the first call of a cell is not timed)")
    samples: dict[str, list[float]] = {k: [] for k in fns}
    others: list[float] = []
    discarded = 0
    while len(others) < repeats and discarded <= 2 * repeats:
        before = wait_quiet(max_wait_s, quiet)
        times: dict[str, list[float]] = {}
        with LoadMeter() as m:
            names = list(fns)
            shift = len(others) % len(names)
            for k in names[shift:] + names[:shift]:
                times[k] = []
                for call in range(calls):
                    torch.set_num_threads(THREADS)
                    t0 = time.perf_counter()
                    res = fns[k]()
                    elapsed = (time.perf_counter() - t0) * 1e3
                    if call:
                        times[k].append(float(res) if isinstance(res, Reported) else elapsed)
        if torch.get_num_threads() != THREADS:
            raise RuntimeError("torch thread count changed during timing")
        if m.others > max_others and discarded < 2 * repeats:
            discarded += 1
            continue
        for k, t in times.items():
            samples[k] += t
        others.append(max(before, m.others))
    out = {}
    for k, v in samples.items():
        a = np.array(v)
        out[k] = {
            "median_ms": float(np.median(a)),
            "min_ms": float(a.min()),
            "max_ms": float(a.max()),
            "n": len(v),
            "rounds_discarded": discarded,
            "others_cores_mean": round(float(np.mean(others)), 2),
            "others_cores_during": round(float(np.max(others)), 2),
        }
    return out


def bench_model(key: str, args: argparse.Namespace, tmp: Path) -> list[dict[str, Any]]:
    import torch

    from spotlight.detect._preprocess import letterbox, to_input_tensor

    wanted = set(args.variants.split(","))
    dets, size = _detectors(key, tmp, wanted)
    img = synthetic_image(size)
    lb, _ = letterbox(img, size)
    x = to_input_tensor([lb]).contiguous()  # NCHW, as the anchor's bare-forward input
    fns: dict[str, Callable[[], Any]] = {}
    for variant, det in dets.items():

        def forward(d: Any = det) -> Any:
            return d.forward_raw(x)

        def detect(d: Any = det) -> Any:
            return d.detect(img, conf=0.25, imgsz=size)

        fns[f"{variant}/forward"] = forward
        if args.detect_variants is None or variant in args.detect_variants.split(","):
            fns[f"{variant}/detect"] = detect
    worker = None
    if args.ultralytics_python:
        worker = UltralyticsWorker(args.ultralytics_python, key, img, tmp)
        fns["ultralytics/detect"] = lambda: worker.call("predict")  # predict() at conf 0.25
    try:
        with torch.inference_mode():
            res = measure_interleaved(
                fns,
                repeats=args.repeats,
                warmup=args.warmup,
                max_wait_s=args.max_wait_s,
                quiet=args.quiet_cores,
                max_others=args.max_others,
                calls=args.calls,
            )
    finally:
        if worker is not None:
            worker.close()
    rows = []
    for name, r in res.items():
        variant, what = name.split("/")
        anchor = ANCHOR.get(f"{key}/{what}/{variant}")
        if variant == "ultralytics" or (what == "detect" and variant == "default"):
            anchor = ANCHOR.get(f"{key}/{what}/fused+cl")  # the anchor of predict()
        rows.append({
            "model": f"YOLOv8{key[0]} {size}", "what": what, "variant": variant,
            **{k: round(v, 2) if isinstance(v, float) else v for k, v in r.items()},
            "ultralytics_ms": anchor,
            "ratio_vs_ultralytics": round(r["median_ms"] / anchor, 3) if anchor else None,
        })  # fmt: skip
    print_table(rows, title=f"YOLOv8{key[0]} {size}: interleaved rounds, {THREADS} threads, ms")
    sys.stdout.flush()
    return rows


_RAWS: list[tuple[str, Any]] = []  # (name, raw output) shared by the NMS and 1-thread sections


def bench_nms(args: argparse.Namespace) -> list[dict[str, Any]]:
    import torch

    from spotlight.detect import YoloDetector
    from spotlight.detect._nms import non_max_suppression
    from spotlight.detect._preprocess import letterbox, to_input_tensor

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

        def run_nms(raw: torch.Tensor = raw) -> Any:
            return non_max_suppression(raw, 0.001, 0.7, max_det=300)

        r = measure(run_nms, **kw)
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

    from spotlight.detect import OnnxDetector, YoloDetector
    from spotlight.detect._nms import non_max_suppression
    from spotlight.detect._preprocess import letterbox, to_input_tensor

    if not (FIXTURES / "yolov8n_nc1.pt").is_file():
        return []
    det = YoloDetector.from_checkpoint(FIXTURES / "yolov8n_nc1.pt")
    plain = YoloDetector.from_checkpoint(FIXTURES / "yolov8n_nc1.pt", fast=False)
    img = synthetic_image(640)
    x = to_input_tensor([letterbox(img, 640)[0]]).contiguous()
    tmp = tempfile.mkdtemp()
    ort_det = OnnxDetector(
        plain.export_onnx(Path(tmp) / "n640.onnx", imgsz=640, dynamic=False), threads=1
    )
    cases: list[tuple[str, str, Callable[[], Any]]] = [
        ("YOLOv8n 640 detect conf 0.25 (default)", "1t/n640/detect", lambda: det.detect(img)),
        ("YOLOv8n 640 detect conf 0.25 (plain fused+cl)", "1t/n640/detect", lambda: plain.detect(img)),
        ("YOLOv8n 640 detect conf 0.25 (onnxruntime)", "1t/n640/detect", lambda: ort_det.detect(img)),
        ("YOLOv8n 640 forward (default)", "", lambda: det.forward_raw(x)),
        ("YOLOv8n 640 forward (plain fused+cl)", "", lambda: plain.forward_raw(x)),
        ("YOLOv8n 640 forward (onnxruntime)", "", lambda: ort_det.forward_raw(x)),
    ]  # fmt: skip
    for name, raw in _RAWS:
        n_cand = int((raw[0, 4:].amax(0) > 0.001).sum())
        key = "1t/nms/8083" if raw.shape[2] == 8400 else "1t/nms/32963"

        def run_nms(raw: Any = raw) -> Any:
            return non_max_suppression(raw, 0.001, 0.7)

        cases.append((f"NMS {n_cand} candidates ({name})", key, run_nms))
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
            anchor = ANCHOR.get(key)
            rows.append({
                "case": name, "wall_median_ms": round(float(np.median(wall)), 2),
                "cpu_median_ms": round(float(np.median(cpu)), 2),
                "cpu_min_ms": round(float(np.min(cpu)), 2),
                "ultralytics_1thread_ms": anchor,
                "cpu_ratio_vs_ultralytics": (
                    round(float(np.median(cpu)) / anchor, 3) if anchor else None
                ),
            })  # fmt: skip
    finally:
        torch.set_num_threads(old)
    return rows


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The goals of issue 4, per model: ratios of medians (and of minima) from the same run."""
    out = []
    for model in dict.fromkeys(r["model"] for r in rows):
        cell = {(r["variant"], r["what"]): r for r in rows if r["model"] == model}
        key = {"YOLOv8n 640": "n640", "YOLOv8s 640": "s640"}.get(model)
        same_run = cell.get(("ultralytics", "detect"))
        predict = ANCHOR.get(f"{key}/detect/fused+cl") if key else None
        if same_run:
            predict = same_run["median_ms"]
        torch_fw = [  # this library's paths only
            cell[(v, "forward")] for v in ("eager", "fused", "fused+cl", "default")
            if (v, "forward") in cell
        ]  # fmt: skip
        best = min(torch_fw, key=lambda r: r["median_ms"]) if torch_fw else None
        default_det = cell.get(("default", "detect"))
        onnx_fw, onnx_det = (
            cell.get(("onnxruntime", "forward")),
            cell.get(("onnxruntime", "detect")),
        )
        row: dict[str, Any] = {"model": model}
        if default_det is not None:
            row["detect_default_ms"] = default_det["median_ms"]
            row["detect_default_min_ms"] = default_det["min_ms"]
            if ("fused+cl", "forward") in cell:
                row["detect_default / plain fused+cl forward"] = round(
                    default_det["median_ms"] / cell[("fused+cl", "forward")]["median_ms"], 3
                )
            if predict:
                row["ultralytics_predict_ms"] = predict
                row["predict from"] = "this run" if same_run else "anchor"
                ratio = default_det["median_ms"] / predict
                row["detect / predict (goal <= 0.85)"] = round(ratio, 3)
                predict_min = same_run["min_ms"] if same_run else predict
                row["min-based"] = round(default_det["min_ms"] / predict_min, 3)
                row["met"] = ratio <= 0.85
        if onnx_fw is not None and best is not None:
            row["best_torch_forward"] = f"{best['variant']} {best['median_ms']:.1f}"
            row["onnxruntime_forward_ms"] = onnx_fw["median_ms"]
            ratio = onnx_fw["median_ms"] / best["median_ms"]
            row["onnx / best torch forward (goal < 1)"] = round(ratio, 3)
            row["onnx min / best torch min"] = round(
                onnx_fw["min_ms"] / min(r["min_ms"] for r in torch_fw), 3
            )
            if onnx_det is not None and default_det is not None:
                row["onnx detect / default detect"] = round(
                    onnx_det["median_ms"] / default_det["median_ms"], 3
                )
            row["onnx met"] = ratio < 1.0
        row["others_cores_max"] = max(r["others_cores_during"] for r in cell.values())
        out.append(row)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=5, help="untimed calls per variant (>= 4 "
                        "lets the default path trace, freeze and optimise its graph)")  # fmt: skip
    parser.add_argument("--models", default="n640,s640,l1280")
    parser.add_argument("--max-wait-s", type=float, default=60.0)
    parser.add_argument("--quiet-cores", type=float, default=0.2)
    parser.add_argument(
        "--max-others", type=float, default=0.25,
        help="discard (and repeat) a round in which other processes used more cores than this",
    )  # fmt: skip
    parser.add_argument(
        "--calls", type=int, default=3,
        help="calls of a cell in a row per round; the first is not timed (it absorbs the previous "
        "cell's leftovers: spinning threads, caches)",
    )  # fmt: skip
    parser.add_argument("--quick", action="store_true", help="5 repeats, n640 only, no 1280 NMS")
    parser.add_argument("--tag", default="", help="write results/detect_<tag>.json instead")
    parser.add_argument("--no-nms", action="store_true", help="skip the NMS and 1-thread sections")
    parser.add_argument("--variants", default="eager,fused,fused+cl,default,onnxruntime")
    parser.add_argument(
        "--detect-variants", default=None,
        help="variants that also get a detect cell (default: all); e.g. 'default' for l1280",
    )  # fmt: skip
    parser.add_argument(
        "--ultralytics-python", default="",
        help="python of a throwaway venv with ultralytics (scripts/make_ultralytics_env.sh): time "
        "its predict() side by side, interleaved, instead of using the anchor figures",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.ultralytics_python and not os.access(args.ultralytics_python, os.X_OK):
        parser.error(
            f"--ultralytics-python: {args.ultralytics_python} is not an executable "
            "(make the env with: bash scripts/make_ultralytics_env.sh /tmp/ulenv)"
        )
    if args.quick:
        args.repeats, args.warmup, args.models, args.max_wait_s = 5, 4, "n640", 5.0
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
    summary = summarize(rows)
    others = [r["others_cores_during"] for r in rows + nms_rows]
    print_table(
        summary,
        title=f"GOALS (ratios of medians from this run; loadavg at start "
        f"{', '.join(f'{v:.2f}' for v in load_start)}; other processes up to "
        f"{max(others) if others else 0:.2f} cores during timing)",
    )
    path = write_result(
        f"detect_{args.tag}" if args.tag else "detect",
        {
            "threads": THREADS,
            "repeats": args.repeats,
            "warmup": args.warmup,
            "loadavg_at_start": load_start,
            "others_cores_during_max": max(others) if others else None,
            "quiet": bool(others) and max(others) <= 0.25,
            "comparison": (
                f"ultralytics timed side by side in this run ({args.ultralytics_python}), "
                "interleaved round by round; 'ultralytics_ms' columns are the anchor"
                if args.ultralytics_python
                else "ultralytics NOT installed; ultralytics figures are the documented anchor "
                "(../shared/reference/yolo-cpu-anchor.md, ultralytics 8.4.190, torch 2.13.0+cpu, "
                "2 threads)"
            ),
            "variants": {
                "eager": "unfused, contiguous, plain network (fast=False)",
                "fused": "BatchNorm folded, contiguous, plain network (fast=False)",
                "fused+cl": "fused, channels_last, plain network (fast=False)",
                "default": "YoloDetector.from_checkpoint(path) defaults: fused, channels_last, fast "
                "path (oneDNN conv+SiLU, split C2f, per-shape trace+freeze)",
                "onnxruntime": "OnnxDetector on export_onnx(dynamic=False), intra_op 2, inter_op 1",
                "ultralytics": "subprocess in a throwaway venv: predict() at conf 0.25 (detect), "
                "timed by the subprocess",
            },
            "rows": rows,
            "summary": summary,
            "nms": nms_rows,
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
