"""Simulator: render speed, dataset-writing speed, and the simulated VLM's accuracy.

Sections (one run, so ratios compare on the same machine and load):

* ``render``: median / p90 time of ``sim.render`` at 640×480 and 1280×720 for the test rig
  and the apartment from random viewpoints; the adaptive ray casting alone (``cast_ms``,
  ``rays_per_pixel``) against one open3d ray per pixel (``cast_every_pixel_ms``) in the same
  loop (the rest is shading, sensor noise and ground truth in numpy/OpenCV).
* ``dataset``: ``write_yolo_dataset`` wall time for N 640×640 images (default 1000).
* ``vlm``: affordance accuracy of ``SimulatedVLM`` on test-rig crops from random views
  (0.3-1.0 m, ±35°) with exact boxes and with boxes whose sides move by ±20 % of the size;
  lamp-change accuracy on before/after pairs of the apartment's lamps.

Before each timed section the script waits (up to ``--max-wait-s``) until other processes
use fewer than ``--quiet-cores`` CPU cores, and records the load before and during timing
(``others_cores_*``: cores used by other processes; ``loadavg_1m``).

Run: ``python benchmarks/sim.py [--quick] [--images 1000] [--skip-vlm]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import LoadMeter, print_table, wait_quiet, write_result

from spotlight import sim
from spotlight.geometry import look_at
from spotlight.sim._catalog import model_affordance
from spotlight.sim._views import random_camera_pose
from spotlight.types import BBox


def _poses(world: sim.World, n: int, rng: np.random.Generator) -> list[Any]:
    out = []
    elements = world.switches
    for _ in range(n):
        e = elements[int(rng.integers(len(elements)))]
        out.append(
            random_camera_pose(e.center, e.normal, rng, distance=(0.4, 2.5), max_angle_deg=45)
        )
    return out


def bench_render(repeats: int, *, max_wait_s: float, quiet: float) -> list[dict[str, Any]]:
    """Render timings per world and size, after waiting for a quiet machine.

    Besides ``render`` itself, each pose also times the adaptive ray casting alone
    (``cast_image``) and casting one ray per pixel (``stride=1``, what the renderer did
    before), in the same loop, so ``cast_speedup`` is a same-load ratio.
    """
    from spotlight.sim._raycast import cast_image
    from spotlight.sim._scene import build_scene

    rows = []
    for name in ("test_rig", "apartment"):
        world = sim.make_world(name)
        rng = np.random.default_rng(0)
        for w, h in ((640, 480), (1280, 720)):
            K = sim.default_intrinsics(w, h)
            poses = _poses(world, repeats, rng)
            for T in poses[:3]:
                sim.render(world, T, K, rng=rng)
            scene = build_scene(world)
            times, casts, fulls, rays = [], [], [], []
            guard = wait_quiet(max_wait_s, quiet)
            with LoadMeter() as meter:
                for T in poses:
                    t0 = time.perf_counter()
                    sim.render(world, T, K, rng=rng)
                    times.append(time.perf_counter() - t0)
                    t0 = time.perf_counter()
                    res = cast_image(scene, T.matrix, K)
                    casts.append(time.perf_counter() - t0)
                    rays.append(res.rays / (w * h))
                    t0 = time.perf_counter()
                    cast_image(scene, T.matrix, K, stride=1)
                    fulls.append(time.perf_counter() - t0)
            med = float(np.median(times)) * 1e3
            rows.append(
                {
                    "world": name,
                    "size": f"{w}x{h}",
                    "median_ms": round(med, 1),
                    "p90_ms": round(float(np.percentile(times, 90)) * 1e3, 1),
                    "target_ms": 50 if w == 640 else 150,
                    "cast_ms": round(float(np.median(casts)) * 1e3, 1),
                    "cast_every_pixel_ms": round(float(np.median(fulls)) * 1e3, 1),
                    "cast_speedup": round(float(np.median(fulls) / np.median(casts)), 2),
                    "rays_per_pixel": round(float(np.mean(rays)), 3),
                    "triangles": len(scene.tri_face),
                    "others_cores_before": guard["others_cores"],
                    "others_cores_during": round(meter.others, 2),
                    "loadavg_1m": guard["loadavg_1m"],
                }
            )
    return rows


def bench_dataset(n_images: int, *, max_wait_s: float, quiet: float) -> dict[str, Any]:
    guard = wait_quiet(max_wait_s, quiet)
    with tempfile.TemporaryDirectory() as tmp, LoadMeter() as meter:
        t0 = time.perf_counter()
        data = sim.write_yolo_dataset(Path(tmp) / "ds", n_images, seed=0, imgsz=640, progress=False)
        dt = time.perf_counter() - t0
        labels = list((data.parent / "labels").rglob("*.txt"))
        boxes = sum(len(p.read_text().splitlines()) for p in labels)
    return {
        "images": n_images,
        "seconds": round(dt, 1),
        "ms_per_image": round(dt / n_images * 1e3, 1),
        "seconds_per_1000": round(dt / n_images * 1000, 1),
        "target_seconds_per_1000": 180,
        "boxes": boxes,
        "others_cores_before": guard["others_cores"],
        "others_cores_during": round(meter.others, 2),
        "loadavg_1m": guard["loadavg_1m"],
    }


def _crop(rgb: np.ndarray, box: BBox, margin: float = 0.25) -> np.ndarray:
    b = box.expand(1 + 2 * margin).clip(rgb.shape[1], rgb.shape[0])
    return rgb[int(b.y1) : int(np.ceil(b.y2)), int(b.x1) : int(np.ceil(b.x2))]


def bench_vlm(trials: int) -> list[dict[str, Any]]:
    world = sim.make_world("test_rig")
    K = sim.default_intrinsics()
    rng = np.random.default_rng(1)
    vlm = sim.SimulatedVLM(seed=0)
    vlm.classify_crop(np.zeros((32, 32, 3), np.uint8))  # build templates
    hits = {"exact": 0, "jitter_20pct": 0}
    n = 0
    per_model: dict[str, list[int]] = {}
    t_cls = []
    for _ in range(trials):
        for s in world.switches:
            T = sim.look_at_element(
                world,
                s.element_id,
                distance=float(rng.uniform(0.3, 1.0)),
                yaw_deg=float(rng.uniform(-35, 35)),
                pitch_deg=float(rng.uniform(-15, 15)),
            )
            out = sim.render(world, T, K, rng=rng)
            tr = next((t for t in out.truth if t.element_id == s.element_id), None)
            if tr is None:
                continue
            truth = model_affordance(s.model)
            n += 1
            t0 = time.perf_counter()
            ok = vlm.classify_crop(_crop(out.frame.rgb, tr.bbox)) == truth
            t_cls.append(time.perf_counter() - t0)
            hits["exact"] += ok
            per_model.setdefault(s.model, []).append(int(ok))
            b = tr.bbox
            j = rng.uniform(-0.2, 0.2, 4) * np.array([b.width, b.height, b.width, b.height])
            jb = BBox(
                b.x1 + j[0],
                b.y1 + j[1],
                max(b.x2 + j[2], b.x1 + j[0] + 2),
                max(b.y2 + j[3], b.y1 + j[1] + 2),
            )
            hits["jitter_20pct"] += vlm.classify_crop(_crop(out.frame.rgb, jb)) == truth
    rows = [
        {"task": f"affordance ({k} boxes)", "n": n, "accuracy": round(v / max(n, 1), 3)}
        for k, v in hits.items()
    ]
    rows += [
        {"task": f"affordance {m}", "n": len(v), "accuracy": round(float(np.mean(v)), 3)}
        for m, v in sorted(per_model.items())
    ]
    # lamps
    apt = sim.make_world("apartment")
    K2 = sim.default_intrinsics(320, 240)
    ok = tot = 0
    for lp in apt.lamps:
        p = np.asarray(lp.position)
        eye = p + np.array([rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), -0.8])
        eye[0] = np.clip(eye[0], 0.3, 7.7)
        eye[1] = np.clip(eye[1], 0.3, 4.7)
        T = look_at(eye, p)
        a = sim.render(apt, T, K2, rng=rng).frame.rgb
        b = sim.render(apt, T, K2, rng=rng).frame.rgb
        lp.state = True
        apt._cache.clear()
        c = sim.render(apt, T, K2, rng=rng).frame.rgb
        lp.state = False
        apt._cache.clear()
        for pair, want in (((a, c), "off_to_on"), ((c, b), "on_to_off"), ((a, b), "no_change")):
            tot += 1
            ok += vlm.compare_lamp(*pair) == want
    rows.append(
        {"task": "lamp change (7 lamps × 3 pairs)", "n": tot, "accuracy": round(ok / tot, 3)}
    )
    rows.append(
        {
            "task": "classify_crop median ms",
            "n": len(t_cls),
            "accuracy": round(float(np.median(t_cls)) * 1e3, 2),
        }
    )
    return rows


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer frames and a 100-image dataset")
    ap.add_argument(
        "--images", type=int, default=None, help="dataset size (default 1000, quick 100)"
    )
    ap.add_argument(
        "--max-wait-s",
        type=float,
        default=120.0,
        help="before each timing, wait up to this long for a quiet machine",
    )
    ap.add_argument(
        "--quiet-cores",
        type=float,
        default=0.5,
        help="quiet = other processes use fewer CPU cores than this",
    )
    ap.add_argument("--skip-vlm", action="store_true", help="timings only")
    args = ap.parse_args(argv)
    repeats = 8 if args.quick else 30
    n_images = args.images or (100 if args.quick else 1000)
    guard = {"max_wait_s": args.max_wait_s, "quiet": args.quiet_cores}
    load_before = os.getloadavg()[0]
    render_rows = bench_render(repeats, **guard)
    print_table(
        render_rows, title=f"render (load average {load_before:.1f} on {os.cpu_count()} CPUs)"
    )
    ds = bench_dataset(n_images, **guard)
    print_table([ds], title="write_yolo_dataset 640x640")
    if args.skip_vlm:
        figures = {
            "loadavg_before": load_before,
            "loadavg_after": os.getloadavg()[0],
            "render": render_rows,
            "dataset": ds,
        }
        print(f"\nwrote {write_result('sim_speed', figures)}")
        return figures
    vlm_rows = bench_vlm(2 if args.quick else 6)
    print_table(vlm_rows, title="SimulatedVLM")
    figures = {
        "loadavg_before": load_before,
        "loadavg_after": os.getloadavg()[0],
        "render": render_rows,
        "dataset": ds,
        "vlm": vlm_rows,
    }
    path = write_result("sim", figures)
    print(f"\nwrote {path}")
    return figures


if __name__ == "__main__":
    main()
