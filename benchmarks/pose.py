"""3D pose: plane fit speed (numpy vs open3d), estimate_pose speed, multi-view accuracy, lifting.

Sections (all in one run, so ratios compare on the same machine and load):

* ``ransac``: ``fit_plane_ransac`` (vectorised numpy, pre-emptive and full scoring) against
  open3d's ``segment_plane`` on 1k / 10k / 50k points (a plane with 1.5 mm noise and 30 %
  outliers, 1000 iterations, threshold 1 cm): median time, normal error, determinism (two runs
  with the same seed), and how each behaves on degenerate input (0 / 2 / identical / collinear
  points; open3d is run in a subprocess with a timeout so a crash or hang is recorded, not
  suffered).
* ``estimate``: ``estimate_pose`` on a 100×100 px box of a rendered switch.
* ``accuracy``: ``spotlight.sim`` test rig (9 switches), default sensor noise, 640×480. Per
  trial and switch: a coarse view from 0.8–1.2 m (yaw ±20°, pitch ±10°), then the 4 close-up
  views of ``refinement_viewpoints(coarse, 4, distance=0.3)``; each camera is executed with
  1 cm / 1° error and *reported* with localisation-like noise (2 mm, 0.2°) — the frame carries
  the reported pose, the renderer the true one. Boxes are the renderer's ground truth with each
  side moved by U(-3, 3) px. Views pass the authors' 5 cm gate. For 1 (right), 2 (right, left)
  and 4 views × mean/robust: median normal angle error and centre error against the ground
  truth (casing front centre, outward normal), per switch model. Configurations: the default,
  the authors' settings (RANSAC 3 cm / 10-point samples / 1000 it, centre from the centre
  pixel's depth), and single-change ablations.
* ``lifting``: 100,000 detections over 200 posed frames of an 8 m wall with 60 elements
  (1 px centre noise, scores U(0.5, 1)) and 1 % scattered false positives (scores U(0.05, 0.6)): ``lift_detections`` + ``cluster_detections`` time, against scipy ``fclusterdata``
  on a subset (it needs O(N²) memory, so 100k is out of its reach).

Run: ``python benchmarks/pose.py [--trials 4] [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import print_table, time_call, write_result

from spotlight import sim
from spotlight.errors import PoseError
from spotlight.geometry import (
    CameraIntrinsics,
    Transform,
    look_at,
    rotation_about_axis,
    transform_from_rt,
)
from spotlight.lifting._candidates import cluster_detections
from spotlight.lifting._cluster import cluster_single_linkage
from spotlight.lifting._lift import lift_detections
from spotlight.pose import (
    PoseConfig,
    PoseEstimate,
    average_poses,
    estimate_pose,
    fit_plane_ransac,
    refinement_viewpoints,
)
from spotlight.pose._views import gate_view
from spotlight.types import BBox, Detection, ElementPose, RGBDFrame

#: name -> PoseConfig overrides. "authors" is their light-switch call (§4 of the reference).
CONFIGS: dict[str, dict[str, Any]] = {
    "default": {},
    "single plane (before #25)": {"max_layers": 0, "center_mode": "surface"},
    "authors (3cm, n=10, centre pixel)": {
        "ransac_threshold": 0.03,
        "ransac_sample_size": 10,
        "ransac_iterations": 1000,
        "ransac_confidence": None,
        "center_window": 0,
        "center_mode": "depth",
        "plane_bbox_scale": 1.0,
        "max_points": 10**9,
    },
    "threshold 1 cm": {"ransac_threshold": 0.01},
    "threshold 2 mm": {"ransac_threshold": 0.002},
    "centre: window depth": {"center_mode": "depth"},
    "centre: fitted plane": {"center_mode": "plane"},
    "centre: surface": {"center_mode": "surface"},
    "plane on box x1.0": {"plane_bbox_scale": 1.0},
    "plane on box x1.5": {"plane_bbox_scale": 1.5},
    "plane on box x2.0": {"plane_bbox_scale": 2.0},
    "surface on box x1.0": {"surface_bbox_scale": 1.0},
    "surface on box x0.6": {"surface_bbox_scale": 0.6},
}
#: the config of the coarse estimate that plans the rendered close-ups (fixed: frames do not
#: depend on the configuration under test)
COLLECT_CONFIG: dict[str, Any] = {"max_layers": 0, "center_mode": "surface"}
#: scenarios: box side jitter (px) and the share of views whose box is badly off (sides moved by
#: up to ±35 % of the box size, like a failed refinement or a neighbour's box)
SCENARIOS: dict[str, dict[str, float]] = {
    "nominal": {"jitter": 3.0, "bad_box": 0.0},
    "bad boxes (20 % of views)": {"jitter": 3.0, "bad_box": 0.2},
}
VIEW_SETS = {1: [0], 2: [0, 1], 4: [0, 1, 2, 3]}


# --------------------------------------------------------------------------------------------
# helpers


def _noisy(T: Transform, rng: np.random.Generator, sigma_t: float, sigma_deg: float) -> Transform:
    axis = rng.normal(size=3)
    R = rotation_about_axis(axis, np.deg2rad(rng.normal(0.0, sigma_deg)))
    M = transform_from_rt(R @ T.rotation, T.translation + rng.normal(0.0, sigma_t, 3))
    return Transform(M, T.parent, T.child)


def _cpu_ms(fn: Any, repeats: int) -> float:
    """Median process CPU time of ``fn()`` in ms: less sensitive than wall time to other jobs
    on a shared machine (for multi-threaded code such as open3d it sums over threads)."""
    samples = []
    for _ in range(repeats):
        c0 = time.process_time()
        fn()
        samples.append((time.process_time() - c0) * 1e3)
    return float(np.median(samples))


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def _plane_points(
    rng: np.random.Generator, n: int, outliers: float = 0.3
) -> tuple[np.ndarray, np.ndarray]:
    normal = np.array([0.3, -0.2, 0.93])
    normal /= np.linalg.norm(normal)
    a = np.cross(normal, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    uv = rng.uniform(-0.1, 0.1, (n, 2))
    pts = 0.5 + uv[:, :1] * a + uv[:, 1:] * b + rng.normal(0, 0.0015, (n, 1)) * normal
    k = int(outliers * n)
    pts[:k] += rng.uniform(-0.05, 0.05, (k, 3))
    return pts, normal


# --------------------------------------------------------------------------------------------
# RANSAC: numpy vs open3d

_O3D_DEGENERATE = r"""
import json, sys, numpy as np, open3d as o3d
pts = np.array(json.loads(sys.argv[1]), dtype=np.float64).reshape(-1, 3)
pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
try:
    model, inl = pc.segment_plane(distance_threshold=0.01, ransac_n=3, num_iterations=1000)
    print(json.dumps({"ok": True, "model": list(map(float, model)), "inliers": len(inl)}))
except Exception as exc:
    print(json.dumps({"ok": False, "error": type(exc).__name__ + ": " + str(exc)[:120]}))
"""


def _o3d_degenerate(points: np.ndarray) -> str:
    try:
        out = subprocess.run(
            [sys.executable, "-c", _O3D_DEGENERATE, json.dumps(points.tolist())],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except subprocess.TimeoutExpired:
        return "hang (killed after 30 s)"
    if out.returncode != 0:
        return f"crash (exit {out.returncode})"
    try:
        res = json.loads(out.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        return f"no result: {out.stdout[-80:]!r}"
    if not res["ok"]:
        return f"raises {res['error']}"
    model = np.asarray(res["model"])
    finite = bool(np.all(np.isfinite(model)))
    return f"returns a plane ({res['inliers']} inliers, {'finite' if finite else 'NaN'} model)"


def bench_ransac(quick: bool) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    import open3d as o3d

    rows = []
    repeats = 5 if quick else 15
    for n in (1000, 10000, 50000):
        pts, normal = _plane_points(np.random.default_rng(n), n)
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))

        def run_o3d(pc: Any = pc, seed: int = 0) -> np.ndarray:
            o3d.utility.random.seed(seed)
            model, _ = pc.segment_plane(distance_threshold=0.01, ransac_n=3, num_iterations=1000)
            m = np.asarray(model)
            return m[:3] / np.linalg.norm(m[:3])

        variants = {
            "numpy (pre-emptive, default)": lambda pts=pts: (
                fit_plane_ransac(pts, rng=np.random.default_rng(0)).normal
            ),
            "numpy (full scoring)": lambda pts=pts: (
                fit_plane_ransac(pts, rng=np.random.default_rng(0), max_score_points=None).normal
            ),
            "numpy (confidence 0.999)": lambda pts=pts: (
                fit_plane_ransac(pts, rng=np.random.default_rng(0), confidence=0.999).normal
            ),
            "open3d segment_plane": run_o3d,
        }
        for name, fn in variants.items():
            t = time_call(fn, repeats=repeats, warmup=2)
            a, b = fn(), fn()
            rows.append(
                {
                    "points": n,
                    "method": name,
                    "median_ms": t["median_ms"],
                    "p10_ms": t["p10_ms"],
                    "cpu_median_ms": _cpu_ms(fn, repeats),
                    "normal_err_deg": min(_angle_deg(a, normal), _angle_deg(-a, normal)),
                    "same_result_twice": bool(np.array_equal(a, b)),
                }
            )
    cases = {
        "empty": np.zeros((0, 3)),
        "2 points": np.array([[0.0, 0, 0], [1, 0, 0]]),
        "3 identical": np.ones((3, 3)),
        "50 collinear": np.c_[np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)],
    }
    degenerate = []
    for name, p in cases.items():
        ours = fit_plane_ransac(p, rng=0)
        degenerate.append(
            {
                "input": name,
                "numpy": "success" if ours.success else f"success=False: {ours.reason}",
                "open3d": _o3d_degenerate(p),
            }
        )
    return rows, degenerate


# --------------------------------------------------------------------------------------------
# estimate_pose speed


def bench_estimate(quick: bool) -> dict[str, Any]:
    world = sim.make_world("test_rig", seed=0)
    K = sim.default_intrinsics(640, 480)
    T = sim.look_at_element(world, "s1_push_single", distance=0.47)
    out = sim.render(world, T, K, rng=np.random.default_rng(0))
    cx, cy = out.truth[0].bbox.center if out.truth else (320.0, 240.0)
    box = BBox(cx - 50, cy - 50, cx + 50, cy + 50)
    t = time_call(lambda: estimate_pose(out.frame, box), repeats=20 if quick else 60, warmup=5)
    est = estimate_pose(out.frame, box)
    return {
        "box_px": "100x100",
        "valid_points": est.quality.n_valid,
        "median_ms": t["median_ms"],
        "p10_ms": t["p10_ms"],
        "p90_ms": t["p90_ms"],
        "cpu_median_ms": _cpu_ms(lambda: estimate_pose(out.frame, box), 30 if quick else 60),
    }


# --------------------------------------------------------------------------------------------
# multi-view accuracy in the simulator


def _box_for(out: Any, element_id: str, rng: np.random.Generator, jitter: float) -> BBox | None:
    for tr in out.truth:
        if tr.element_id == element_id:
            b = tr.bbox
            d = rng.uniform(-jitter, jitter, 4)
            try:
                return BBox(b.x1 + d[0], b.y1 + d[1], b.x2 + d[2], b.y2 + d[3])
            except ValueError:
                return b
    return None


def _perturb(b: BBox, rng: np.random.Generator, jitter: float, bad: float) -> BBox:
    d = rng.uniform(-jitter, jitter, 4)
    if bad > 0 and rng.random() < bad:
        d += rng.uniform(-0.35, 0.35, 4) * np.array([b.width, b.height, b.width, b.height])
    x1, y1, x2, y2 = b.x1 + d[0], b.y1 + d[1], b.x2 + d[2], b.y2 + d[3]
    if x2 - x1 < 4 or y2 - y1 < 4:
        return b
    return BBox(x1, y1, x2, y2)


def _frame_with_reported_pose(out: Any, T_reported: Transform) -> RGBDFrame:
    f = out.frame
    return RGBDFrame(f.rgb, f.depth, f.intrinsics, T_reported)


def collect_views(trials: int, seed: int) -> list[dict[str, Any]]:
    """Render coarse + 4 close-up frames per (trial, switch); the boxes and reported poses."""
    K: CameraIntrinsics = sim.default_intrinsics(640, 480)
    # the coarse estimate that plans the close-ups uses a fixed config (the single-plane fit
    # every run before issue 25 used), so that every configuration sees the same frames
    base = PoseConfig(**COLLECT_CONFIG)
    cases = []
    for trial in range(trials):
        world = sim.make_world("test_rig", seed=seed + trial)
        rng = np.random.default_rng(1000 + seed + trial)
        for el in world.elements:
            if el.kind != "switch":
                continue
            T_true = sim.look_at_element(
                world,
                el.element_id,
                distance=float(rng.uniform(0.8, 1.2)),
                yaw_deg=float(rng.uniform(-20, 20)),
                pitch_deg=float(rng.uniform(-10, 10)),
            )
            out = sim.render(world, T_true, K, rng=rng)
            box = _box_for(out, el.element_id, rng, 0.0)
            if box is None:
                continue
            coarse_frame = _frame_with_reported_pose(out, _noisy(T_true, rng, 0.002, 0.2))
            try:
                coarse = estimate_pose(coarse_frame, _perturb(box, rng, 3.0, 0.0), config=base).pose
            except PoseError:
                continue
            views = []
            for T_cmd in refinement_viewpoints(coarse, 4, distance=0.3):
                T_exec = _noisy(T_cmd, rng, 0.01, 1.0)
                vo = sim.render(world, T_exec, K, rng=rng)
                vbox = _box_for(vo, el.element_id, rng, 0.0)
                if vbox is None:
                    views.append(None)
                    continue
                views.append((_frame_with_reported_pose(vo, _noisy(T_exec, rng, 0.002, 0.2)), vbox))
            cases.append(
                {
                    "model": str(getattr(el, "model", el.kind)),
                    "truth": el.pose,
                    "coarse_frame": coarse_frame,
                    "coarse_box": box,
                    "views": views,
                }
            )
    return cases


def evaluate(
    cases: list[dict[str, Any]],
    cfg: dict[str, Any],
    *,
    jitter: float,
    bad_box: float,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """Per case, N and method: normal and centre error (None when no view survived)."""
    records = []
    rng = np.random.default_rng(seed)  # the same box perturbations for every configuration
    config = PoseConfig(**cfg)
    for c in cases:
        truth: ElementPose = c["truth"]
        try:
            coarse = estimate_pose(
                c["coarse_frame"], _perturb(c["coarse_box"], rng, jitter, 0.0), config=config
            ).pose
        except PoseError:
            coarse = None
        ests: list[PoseEstimate | None] = []
        for v in c["views"]:
            if v is None:
                ests.append(None)
                continue
            vbox = _perturb(v[1], rng, jitter, bad_box)
            try:
                e = estimate_pose(v[0], vbox, config=config)
            except PoseError:
                ests.append(None)
                continue
            ref = coarse if coarse is not None else e.pose
            ests.append(e if gate_view(ref, [e.pose]).accepted else None)
        if coarse is not None:
            records.append(
                {
                    "model": c["model"],
                    "views": 0,
                    "method": "coarse",
                    "normal_deg": _angle_deg(coarse.normal, truth.normal),
                    "center_mm": 1e3 * coarse.distance_to(truth),
                }
            )
        for n, idx in VIEW_SETS.items():
            got = [ests[i] for i in idx if ests[i] is not None]
            for method in ("mean", "robust"):
                if not got:
                    records.append(
                        {
                            "model": c["model"],
                            "views": n,
                            "method": method,
                            "normal_deg": None,
                            "center_mm": None,
                        }
                    )
                    continue
                fused = average_poses(
                    [g for g in got if g is not None],
                    method=method,  # type: ignore[arg-type]
                    reference=coarse if method == "robust" else None,
                )
                records.append(
                    {
                        "model": c["model"],
                        "views": n,
                        "method": method,
                        "normal_deg": _angle_deg(fused.normal, truth.normal),
                        "center_mm": 1e3 * fused.distance_to(truth),
                    }
                )
    return records


def _summarise(records: list[dict[str, Any]], key: tuple[str, ...]) -> list[dict[str, Any]]:
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault(tuple(r[k] for k in key), []).append(r)
    rows = []
    for k, rs in groups.items():
        ok = [r for r in rs if r["normal_deg"] is not None]
        nd = np.array([r["normal_deg"] for r in ok]) if ok else np.array([np.nan])
        cm = np.array([r["center_mm"] for r in ok]) if ok else np.array([np.nan])
        row = dict(zip(key, k, strict=True))
        row.update(
            {
                "n": len(rs),
                "failed": len(rs) - len(ok),
                "normal_med_deg": float(np.median(nd)),
                "normal_p90_deg": float(np.percentile(nd, 90)),
                "normal_mean_deg": float(np.mean(nd)),
                "center_med_mm": float(np.median(cm)),
                "center_p90_mm": float(np.percentile(cm, 90)),
                "center_mean_mm": float(np.mean(cm)),
            }
        )
        rows.append(row)
    return rows


# --------------------------------------------------------------------------------------------
# lifting


FP_RATE = 0.01
ALL_SECTIONS = {"ransac", "estimate", "accuracy", "lifting"}


def bench_lifting(quick: bool) -> dict[str, Any]:
    rng = np.random.default_rng(7)
    K = CameraIntrinsics.from_fov(160, 120, hfov_deg=60)
    n_frames, per_frame = 200, 500
    if quick:
        n_frames = 50
    wall_x = 3.0
    # 60 elements on an 8 m × 2.4 m wall, at least 0.3 m apart
    pos: list[np.ndarray] = []
    while len(pos) < 60:
        p = np.array([wall_x, rng.uniform(-4, 4), rng.uniform(0.2, 2.4)])
        if all(np.linalg.norm(p - q) >= 0.3 for q in pos):
            pos.append(p)
    elems = np.array(pos)
    frames, dets = [], []
    v, u = np.mgrid[0:120, 0:160].astype(np.float64)
    rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], -1)
    for _ in range(n_frames):
        eye = np.array([rng.uniform(0.5, 1.0), rng.uniform(-3.5, 3.5), rng.uniform(0.9, 1.5)])
        T = look_at(eye, [wall_x, eye[1] + rng.uniform(-0.5, 0.5), rng.uniform(0.9, 1.5)])
        dw = rays @ T.rotation.T
        depth = ((wall_x - eye[0]) / dw[..., 0]).astype(np.float32)
        frame = RGBDFrame(np.zeros((120, 160, 3), np.uint8), depth, K, T)
        cam = T.inverse().apply(elems)
        uv = K.project(cam)
        vis = np.flatnonzero(
            (cam[:, 2] > 0) & (uv[:, 0] > 3) & (uv[:, 0] < 156) & (uv[:, 1] > 3) & (uv[:, 1] < 116)
        )
        per = []
        for k in range(per_frame):
            if k < int((1 - FP_RATE) * per_frame) and len(vis):
                c = uv[rng.choice(vis)] + rng.normal(0, 1.0, 2)
                score = float(rng.uniform(0.5, 1.0))
            else:  # a scattered false positive, usually with a low score
                c = rng.uniform([4, 4], [155, 115])
                score = float(rng.uniform(0.05, 0.6))
            per.append(Detection(BBox(c[0] - 3, c[1] - 3, c[0] + 3, c[1] + 3), score))
        frames.append(frame)
        dets.append(per)
    n = sum(len(p) for p in dets)
    rows = []
    variants: dict[str, dict[str, Any]] = {
        "single linkage 0.15 m (authors)": {"method": "single"},
        "single linkage, min_score 0.7 (authors' conf filter)": {
            "method": "single",
            "_min_score": 0.7,
        },
        "DBSCAN eps 0.15 m, min_samples 5": {"method": "dbscan", "min_samples": 5},
        "DBSCAN eps 0.15 m, min_samples 20": {"method": "dbscan", "min_samples": 20},
    }
    lifted = lift_detections(frames, dets)
    for name, kw in variants.items():
        kw = dict(kw)
        min_score = kw.pop("_min_score", 0.0)
        t0, c0 = time.perf_counter(), time.process_time()
        src = lift_detections(frames, dets, min_score=min_score)
        t1 = time.perf_counter()
        cands = cluster_detections(src, detections=dets, **kw)
        t2, c2 = time.perf_counter(), time.process_time()
        d = np.array([np.min(np.linalg.norm(elems - c.center, axis=1)) for c in cands])
        found = {
            int(np.argmin(np.linalg.norm(elems - c.center, axis=1)))
            for c in cands
            if np.min(np.linalg.norm(elems - c.center, axis=1)) < 0.03
        }
        rows.append(
            {
                "clustering": name,
                "detections": n,
                "lift_s": t1 - t0,
                "cluster_s": t2 - t1,
                "total_s": t2 - t0,
                "total_cpu_s": c2 - c0,
                "candidates": len(cands),
                "elements_found_3cm": f"{len(found)}/{len(elems)}",
                "spurious_candidates": int((d >= 0.03).sum()),
            }
        )
    sub = lifted.points_world[:5000]
    from scipy.cluster.hierarchy import fclusterdata

    t3 = time.perf_counter()
    fclusterdata(sub, t=0.15, criterion="distance")
    t4 = time.perf_counter()
    cluster_single_linkage(sub)
    t5 = time.perf_counter()
    return {
        "frames": n_frames,
        "rows": rows,
        "scipy_fclusterdata_5k_s": t4 - t3,
        "ours_single_linkage_5k_s": t5 - t4,
    }


# --------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4, help="test-rig worlds (9 switches each)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, 1 trial, smaller lifting")
    ap.add_argument("--sections", default=",".join(sorted(ALL_SECTIONS)))
    args = ap.parse_args(argv)
    sections = set(args.sections.split(","))
    load = os.getloadavg()[0]
    figures: dict[str, Any] = {"loadavg_1m_at_start": load}
    print(f"load average (1 min) at start: {load:.2f} on {os.cpu_count()} CPUs")

    if "ransac" in sections:
        rows, degenerate = bench_ransac(args.quick)
        print_table(rows, title="fit_plane_ransac vs open3d segment_plane (1000 it, 1 cm)")
        print_table(degenerate, title="degenerate input")
        figures["ransac"] = rows
        figures["ransac_degenerate"] = degenerate
    if "estimate" in sections:
        est = bench_estimate(args.quick)
        print_table([est], title="estimate_pose runtime")
        figures["estimate_pose"] = est
    if "accuracy" in sections:
        trials = 1 if args.quick else args.trials
        t0 = time.perf_counter()
        cases = collect_views(trials, args.seed)
        render_s = time.perf_counter() - t0
        print(f"\nrendered {len(cases)} cases ({trials} trial(s) × switches) in {render_s:.1f} s")
        acc: dict[str, Any] = {"cases": len(cases), "trials": trials, "render_s": render_s}
        for scen, sc in SCENARIOS.items():
            summary_rows = []
            acc[scen] = {}
            configs = (
                CONFIGS
                if scen == "nominal"
                else {
                    k: CONFIGS[k]
                    for k in (
                        "default",
                        "single plane (before #25)",
                        "authors (3cm, n=10, centre pixel)",
                    )
                }
            )
            for name, over in configs.items():
                cfg = {**PoseConfig().model_dump(), **over}
                recs = evaluate(cases, cfg, jitter=sc["jitter"], bad_box=sc["bad_box"])
                rows = _summarise(recs, ("views", "method"))
                rows.sort(key=lambda r: (r["views"], r["method"]))
                summary_rows += [{"config": name, **r} for r in rows]
                acc[scen][name] = {"overall": rows}
                if name == "default":
                    per_model = _summarise(recs, ("model", "views", "method"))
                    per_model.sort(key=lambda r: (r["model"], r["views"], r["method"]))
                    acc[scen][name]["per_model"] = per_model
                    print_table(
                        per_model,
                        title=f"[{scen}] default config, per switch model (views 0 = coarse)",
                    )
            print_table(
                summary_rows, title=f"[{scen}] all configurations (views 0 = coarse single view)"
            )
        figures["accuracy"] = acc
    if "lifting" in sections:
        lift = bench_lifting(args.quick)
        print_table(lift["rows"], title=f"lifting + clustering ({lift['frames']} frames)")
        print(
            f"single linkage on 5k points: scipy fclusterdata {lift['scipy_fclusterdata_5k_s']:.3f} s, "
            f"ours {lift['ours_single_linkage_5k_s']:.3f} s"
        )
        figures["lifting"] = lift
    figures["loadavg_1m_at_end"] = os.getloadavg()[0]
    if sections != ALL_SECTIONS:  # a partial run updates only its sections of the last result
        old = Path(__file__).resolve().parent / "results" / "pose.json"
        if old.exists():
            previous = json.loads(old.read_text()).get("figures", {})
            figures = {**previous, **figures}
    path = write_result("pose", figures)
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
