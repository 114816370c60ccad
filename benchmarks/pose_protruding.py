"""Pose on plates and knobs standing proud of the wall, from an independent RGB-D generator.

Data: ``benchmarks/_plates.py`` (not the simulator's renderer): a plate 5–15 cm standing 0–20 mm
proud (60 %), with a knob 10–30 mm (25 %) or a rocker 2–8 mm (15 %), seen from 0.3–1.5 m at up
to 60° off the normal, with range- and angle-dependent depth noise, dropouts, stereo shadows and
flying pixels; every box side moved by U(-15 %, +15 %) of the box size. Elements are drawn from
``--seeds`` (report set, default 100000–100599; the method was tuned on seeds 0–599).

Sections:

* ``single``: per view, normal error (degrees) and centre error (mm, against the front-face
  centre) for the new fit and for the old one (``max_layers=0, center_mode="surface"``); the
  issue's case (a 10 mm plate, every side 8 % loose); per element kind.
* ``views``: 4 views per element (each its own random camera and box): 1/2/4-view averages,
  ``mean`` and ``robust``.
* ``predictors``: Spearman correlation of each single-view quality field with the normal error.
* ``sim``: the same on ``spotlight.sim`` test-rig frames (9 switch models, 0.3–1.5 m, ±60° yaw,
  ±30° pitch, boxes ±15 %).
* ``timing``: ``estimate_pose`` on a 100 × 100 px box, wall and process CPU time.

Run: ``python benchmarks/pose_protruding.py [--seeds 100000:100600] [--sections ...]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import _plates as plates  # noqa: E402
from _common import print_table, write_result  # noqa: E402

from spotlight.errors import PoseError  # noqa: E402
from spotlight.pose import PoseConfig, PoseEstimate, average_poses, estimate_pose  # noqa: E402
from spotlight.types import BBox, ElementPose  # noqa: E402

NEW = PoseConfig()
OLD = PoseConfig(max_layers=0, center_mode="surface")
ALL = ("single", "views", "predictors", "sim", "timing")


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def _errors(pose: ElementPose, truth: ElementPose) -> tuple[float, float]:
    return _angle(pose.normal, truth.normal), 1e3 * float(
        np.linalg.norm(pose.center - truth.center)
    )


def _stats(normal: list[float], centre: list[float], failed: int) -> dict[str, Any]:
    n = np.asarray(normal) if normal else np.array([np.nan])
    c = np.asarray(centre) if centre else np.array([np.nan])
    return {
        "n": len(normal) + failed,
        "failed": failed,
        "normal_med_deg": float(np.median(n)),
        "normal_p90_deg": float(np.percentile(n, 90)),
        "normal_p99_deg": float(np.percentile(n, 99)),
        "over_3deg_pct": float(100 * np.mean(n > 3)),
        "centre_med_mm": float(np.median(c)),
        "centre_p90_mm": float(np.percentile(c, 90)),
    }


def _element_views(seed: int, n_views: int, box_fn: Any = None, **plate_kw: Any) -> Any:
    """(plate, [(frame, box)]) for one element: its own camera and box per view."""
    rng = np.random.default_rng(seed)
    plate = plates.sample_plate(rng, **plate_kw)
    K = plates.intrinsics()
    views = []
    for _ in range(n_views):
        T = plates.sample_camera(plate, rng)
        frame, box = plates.render(plate, T, K, rng)
        views.append((frame, box_fn(box, rng) if box_fn else plates.perturb_box(box, rng)))
    return plate, views


def bench_single(seeds: range) -> dict[str, Any]:
    out: dict[str, Any] = {}
    scenarios: dict[str, dict[str, Any]] = {
        "all elements, boxes ±15 %": {},
        "issue: 10 mm plate, boxes 8 % loose": {
            "kind": "plate",
            "box_fn": lambda b, r: plates.loosen(b, 0.08),
            "protrusion": 0.01,
        },
    }
    rows = []
    for name, sc in scenarios.items():
        sc = dict(sc)
        box_fn = sc.pop("box_fn", None)
        prot = sc.pop("protrusion", None)
        res: dict[str, tuple[list[float], list[float], list[int]]] = {
            "new": ([], [], [0]),
            "old": ([], [], [0]),
        }
        for s in seeds:
            rng = np.random.default_rng(s)
            plate = plates.sample_plate(rng, **sc)
            if prot is not None:
                from dataclasses import replace

                plate = replace(plate, protrusion=prot)
            T = plates.sample_camera(plate, rng)
            frame, box = plates.render(plate, T, plates.intrinsics(), rng)
            b = box_fn(box, rng) if box_fn else plates.perturb_box(box, rng)
            for label, cfg in (("new", NEW), ("old", OLD)):
                try:
                    e = estimate_pose(frame, b, config=cfg)
                except PoseError:
                    res[label][2][0] += 1
                    continue
                ne, ce = _errors(e.pose, plate.truth)
                res[label][0].append(ne)
                res[label][1].append(ce)
        for label in ("old", "new"):
            n, c, f = res[label]
            rows.append({"scenario": name, "fit": label, **_stats(n, c, f[0])})
    print_table(rows, title="single views (independent generator, report seeds)")
    out["rows"] = rows
    return out


def bench_views(seeds: range) -> dict[str, Any]:
    rows = []
    recs: dict[tuple[str, int, str], tuple[list[float], list[float]]] = {}
    for s in seeds:
        plate, views = _element_views(s, 4)
        for label, cfg in (("new", NEW), ("old", OLD)):
            ests: list[PoseEstimate] = []
            for frame, box in views:
                try:
                    ests.append(estimate_pose(frame, box, config=cfg))
                except PoseError:
                    continue
            for k in (1, 2, 4):
                got = ests[:k]
                if not got:
                    continue
                for method in ("mean", "robust"):
                    fused = average_poses(got, method=method)  # type: ignore[arg-type]
                    ne, ce = _errors(fused, plate.truth)
                    r = recs.setdefault((label, k, method), ([], []))
                    r[0].append(ne)
                    r[1].append(ce)
    for (label, k, method), (n, c) in sorted(recs.items()):
        rows.append({"fit": label, "views": k, "method": method, **_stats(n, c, 0)})
    single = {
        r["fit"]: r["normal_med_deg"] for r in rows if r["views"] == 1 and r["method"] == "mean"
    }
    for r in rows:
        r["normal_med_vs_single"] = r["normal_med_deg"] / single[r["fit"]]
    print_table(rows, title="multi-view averages (4 random views per element)")
    return {"rows": rows}


def bench_predictors(seeds: range) -> dict[str, Any]:
    from scipy.stats import spearmanr

    fields = (
        "normal_sigma_deg",
        "view_angle_deg",
        "center_depth",
        "rms",
        "inlier_ratio",
        "n_inliers",
        "valid_fraction",
    )
    vals: dict[str, list[float]] = {f: [] for f in fields}
    err: list[float] = []
    for s in seeds:
        plate, views = _element_views(s, 1)
        frame, box = views[0]
        try:
            e = estimate_pose(frame, box)
        except PoseError:
            continue
        err.append(_angle(e.pose.normal, plate.truth.normal))
        for f in fields:
            vals[f].append(float(getattr(e.quality, f)))
    rows = []
    bad = np.asarray(err) > np.percentile(err, 90)
    for f in fields:
        v = np.asarray(vals[f])
        rho = float(spearmanr(v, err).statistic)
        rows.append(
            {
                "field": f,
                "spearman_vs_normal_err": rho,
                "median_worst10pct": float(np.median(v[bad])),
                "median_rest": float(np.median(v[~bad])),
            }
        )
    print_table(rows, title="what predicts a bad single view (normal error)")
    return {"rows": rows, "n": len(err)}


def bench_sim(n_cases: int, seed: int) -> dict[str, Any]:
    from spotlight import sim

    K = sim.default_intrinsics(640, 480)
    rng = np.random.default_rng(seed)
    res: dict[str, tuple[list[float], list[float], list[int]]] = {
        "new": ([], [], [0]),
        "old": ([], [], [0]),
    }
    per_model: dict[tuple[str, str], tuple[list[float], list[float]]] = {}
    done = 0
    trial = 0
    while done < n_cases:
        world = sim.make_world("test_rig", seed=seed + trial)
        trial += 1
        for el in world.elements:
            if el.kind != "switch" or done >= n_cases:
                continue
            T = sim.look_at_element(
                world,
                el.element_id,
                distance=float(rng.uniform(0.3, 1.5)),
                yaw_deg=float(rng.uniform(-60, 60)),
                pitch_deg=float(rng.uniform(-30, 30)),
            )
            out = sim.render(world, T, K, rng=rng)
            truth = [t for t in out.truth if t.element_id == el.element_id]
            if not truth:
                continue
            b = truth[0].bbox
            try:
                box = plates.perturb_box(BBox(b.x1, b.y1, b.x2, b.y2), rng)
            except Exception:  # noqa: BLE001 - a degenerate truth box: skip the case
                continue
            done += 1
            for label, cfg in (("new", NEW), ("old", OLD)):
                try:
                    e = estimate_pose(out.frame, box, config=cfg)
                except PoseError:
                    res[label][2][0] += 1
                    continue
                ne, ce = _errors(e.pose, el.pose)
                res[label][0].append(ne)
                res[label][1].append(ce)
                pm = per_model.setdefault((str(el.model), label), ([], []))
                pm[0].append(ne)
                pm[1].append(ce)
    rows = [{"fit": k, **_stats(*v[:2], v[2][0])} for k, v in res.items()]
    print_table(rows, title=f"spotlight.sim test-rig frames ({n_cases} views, boxes ±15 %)")
    pm_rows = [
        {"model": m, "fit": f, **_stats(n, c, 0)} for (m, f), (n, c) in sorted(per_model.items())
    ]
    print_table(pm_rows, title="spotlight.sim per switch model")
    return {"rows": rows, "per_model": pm_rows}


def bench_timing(repeats: int) -> dict[str, Any]:
    from dataclasses import replace

    rng = np.random.default_rng(3)
    plate = replace(
        plates.sample_plate(rng, kind="plate"), width=0.085, height=0.085, protrusion=0.01
    )
    T = plates.sample_camera(plate, rng, distance=(0.47, 0.47), max_angle_deg=1.0)
    frame, box = plates.render(plate, T, plates.intrinsics(), rng)
    cx, cy = box.center
    b = BBox(cx - 50, cy - 50, cx + 50, cy + 50)
    rows = []
    for label, cfg in (("new", NEW), ("old", OLD)):
        for _ in range(5):
            estimate_pose(frame, b, config=cfg)
        wall, cpu = [], []
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            estimate_pose(frame, b, config=cfg)
            wall.append(1e3 * (time.perf_counter() - t0))
            cpu.append(1e3 * (time.process_time() - c0))
        rows.append(
            {
                "fit": label,
                "wall_med_ms": float(np.median(wall)),
                "wall_p10_ms": float(np.percentile(wall, 10)),
                "cpu_med_ms": float(np.median(cpu)),
                "cpu_p10_ms": float(np.percentile(cpu, 10)),
            }
        )
    print_table(rows, title="estimate_pose, 100 x 100 px box")
    return {"rows": rows}


def _range(text: str) -> range:
    a, b = text.split(":")
    return range(int(a), int(b))


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=_range, default=_range("100000:100600"))
    ap.add_argument("--sim-cases", type=int, default=180)
    ap.add_argument("--sections", default=",".join(ALL))
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--name", default="pose_protruding", help="results/<name>.json")
    args = ap.parse_args(argv)
    sections = set(args.sections.split(","))
    figures: dict[str, Any] = {
        "seeds": f"{args.seeds.start}:{args.seeds.stop}",
        "loadavg_1m_at_start": os.getloadavg()[0],
    }
    print(f"seeds {figures['seeds']}; load {figures['loadavg_1m_at_start']:.1f}")
    if "single" in sections:
        figures["single"] = bench_single(args.seeds)
    if "views" in sections:
        figures["views"] = bench_views(args.seeds)
    if "predictors" in sections:
        figures["predictors"] = bench_predictors(args.seeds)
    if "sim" in sections:
        figures["sim"] = bench_sim(args.sim_cases, seed=args.seeds.start)
    if "timing" in sections:
        figures["timing"] = bench_timing(args.repeats)
    figures["loadavg_1m_at_end"] = os.getloadavg()[0]
    print(f"wrote {write_result(args.name, figures)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
