"""Scene graph and exploration benchmark.

1. JSON round trip of a 1,000-node graph (target ≤ 1 s).
2. ``register_switches`` on 2,000 posed frames: lifting + clustering + pose with ground-truth
   boxes, plus the detector's per-frame cost (the packaged default weights when installed,
   otherwise an untrained YOLOv8n of the same compute), extrapolated to 2,000 frames.
3. ``discover_wiring`` in the simulator's apartment: exact wiring with a perfect VLM; recall and
   precision over seeds with ``error_rate=0.1``; robot actions and VLM calls per edge per
   strategy.

The exploration runs with the simulated robot's default localisation noise (1 cm, 0.5° per
base motion, accumulating as odometry drift) and 320×240 hand-camera frames.

Run: ``python benchmarks/explore.py [--seeds 10] [--exact-seeds 3] [--frames 2000] [--quick]``.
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
from _common import machine_info, print_table, write_result


def bench_json(n: int = 1000, repeats: int = 3) -> dict[str, Any]:
    from spotlight.scene_graph import ControlEvidence, OrientedBox, SceneGraph, SceneNode
    from spotlight.types import ElementPose, MotionPrimitive

    rng = np.random.default_rng(0)
    g = SceneGraph()
    labels = ["lamp", "light switch", "chair", "table", "door"]
    for i in range(n):
        lab = labels[i % len(labels)]
        sw = lab == "light switch"
        g.add_node(
            SceneNode(
                f"n{i:04d}",
                lab,
                rng.normal(size=3),
                class_id=i % 200,
                box=OrientedBox.from_points(rng.normal(size=(12, 3))),
                pose=ElementPose(rng.normal(size=3), rng.normal(size=3)) if sw else None,
                primitives=(
                    MotionPrimitive("translation", [1, 0, 0], rng.normal(size=3), "top push"),
                )
                if sw
                else (),
                state="on" if lab == "lamp" else (0.1 if lab == "door" else None),
                confidence=0.9,
                provenance="bench",
                attributes={"n_points": 1000 + i},
            )
        )
    for i in range(1, n, 5):
        g.add_relation(
            f"n{i:04d}",
            f"n{i - 1:04d}",
            "controls",
            evidence=[ControlEvidence("op", "a", "b", "off_to_on")],
        )
    times_w, times_r = [], []
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "g.json"
        for _ in range(repeats):
            t0 = time.perf_counter()
            g.to_json(p)
            t1 = time.perf_counter()
            h = SceneGraph.from_json(p)
            t2 = time.perf_counter()
            times_w.append(t1 - t0)
            times_r.append(t2 - t1)
        size = p.stat().st_size
    assert len(h) == n
    best = min(w + r for w, r in zip(times_w, times_r, strict=True))
    return {
        "nodes": n,
        "relations": len(g.relations()),
        "write_s": min(times_w),
        "read_s": min(times_r),
        "round_trip_s": best,
        "file_bytes": size,
        "target_s": 1.0,
        "met": best <= 1.0,
    }


def bench_register(n_frames: int = 2000, unique: int = 60) -> dict[str, Any]:
    from spotlight import sim
    from spotlight.scene_graph import SceneGraph, register_switches
    from spotlight.types import Detection

    world = sim.make_world("apartment", seed=0)
    K = sim.default_intrinsics(640, 480)
    rng = np.random.default_rng(0)
    frames, dets = [], []
    ids = [s.element_id for s in world.switches]
    t0 = time.perf_counter()
    for k in range(unique):
        T = sim.look_at_element(
            world,
            ids[k % len(ids)],
            distance=float(rng.uniform(0.6, 1.6)),
            yaw_deg=float(rng.uniform(-30, 30)),
            pitch_deg=float(rng.uniform(-10, 10)),
        )
        out = sim.render(world, T, K, rng=rng)
        frames.append(out.frame)
        dets.append(
            [
                Detection(t.bbox, float(rng.uniform(0.75, 0.99)), 0, "light switch")
                for t in out.truth
                if t.kind == "switch"
            ]
        )
    render_s = time.perf_counter() - t0
    reps = int(np.ceil(n_frames / unique))
    all_frames = (frames * reps)[:n_frames]
    all_dets = (dets * reps)[:n_frames]
    g = SceneGraph()
    t0 = time.perf_counter()
    added = register_switches(g, all_frames, detections=all_dets, progress=False)
    lift_s = time.perf_counter() - t0
    truth = {s.element_id: s.pose.center for s in world.switches}
    err = [min(float(np.linalg.norm(c - n.position)) for c in truth.values()) for n in added]
    # the real thing: the default detector on every one of the frames, then lift + cluster + pose
    from spotlight.detect import YoloDetector

    det = YoloDetector.default()
    det.detect(frames[0].rgb)  # warm-up
    g_det = SceneGraph()
    load_before = os.getloadavg()[0]
    t0 = time.perf_counter()
    found = register_switches(g_det, all_frames, detector=det, progress=False)
    total = time.perf_counter() - t0
    err_det = [min(float(np.linalg.norm(c - n.position)) for c in truth.values()) for n in found]
    return {
        "frames": n_frames,
        "unique_frames": unique,
        "resolution": "640x480",
        "render_unique_s": render_s,
        "lift_cluster_pose_s_true_boxes": lift_s,
        "switches_registered_true_boxes": len(added),
        "max_position_error_m_true_boxes": max(err) if err else None,
        "detector": "default (packaged weights), detect() defaults (imgsz 640)",
        "switches_in_world": len(truth),
        "switches_registered": len(found),
        "max_position_error_m": max(err_det) if err_det else None,
        "torch_threads": _torch_threads(),
        "loadavg_before": load_before,
        "total_s": total,
        "s_per_frame": total / n_frames,
        "target_s": 60.0,
        "met": total <= 60.0,
    }


def bench_explore(
    seeds: list[int], error_rate: float, strategies: list[str], *, resolution: tuple[int, int]
) -> list[dict[str, Any]]:
    """``discover_wiring`` in the apartment with the robot's DEFAULT localisation noise.

    Besides precision/recall over all hidden edges, reports them over the edges of switches the
    robot could operate at least once ("reachable"), and how many lamp verdicts the photometric
    pre-check settled without a VLM call.
    """
    from spotlight import sim
    from spotlight.explore import WiringConfig, discover_wiring

    rows = []
    for strategy in strategies:
        tp = fp = fn = 0
        rtp = rfn = 0
        actions = calls = edges_true = 0
        exact = exact_reachable = 0
        unreachable: set[str] = set()
        photometric = vlm_verdicts = 0
        t0 = time.perf_counter()
        for seed in seeds:
            world = sim.make_world("apartment", seed=seed)
            graph = sim.initial_scene_graph(world, seed=seed)
            robot = sim.SimulatedRobot(world, _robot_config(resolution), seed=seed)
            vlm = sim.SimulatedVLM(world, error_rate=error_rate, seed=seed)
            cfg = WiringConfig(strategy=strategy, progress=False)  # type: ignore[arg-type]
            rep = discover_wiring(robot, graph, vlm, cfg)
            s = rep.scores(world.wiring)
            tp, fp, fn = tp + s["tp"], fp + s["fp"], fn + s["fn"]
            operated = {r.switch_id for r in rep.interactions if r.ok}
            unreachable |= {sw.element_id for sw in world.switches} - operated
            reach_truth = {e for e in world.wiring if e[0] in operated}
            rtp += len(rep.edges & reach_truth)
            rfn += len(reach_truth - rep.edges)
            exact += rep.edges == world.wiring
            exact_reachable += rep.edges == reach_truth
            actions += rep.robot_actions
            calls += rep.vlm_calls
            edges_true += len(world.wiring)
            photometric += sum(v.source == "photometric" for v in rep.verdicts)
            vlm_verdicts += sum(v.source == "vlm" for v in rep.verdicts)
        wall = time.perf_counter() - t0
        rows.append(
            {
                "strategy": strategy,
                "error_rate": error_rate,
                "seeds": len(seeds),
                "precision": tp / (tp + fp) if tp + fp else 1.0,
                "recall": tp / (tp + fn) if tp + fn else 1.0,
                "recall_reachable": rtp / (rtp + rfn) if rtp + rfn else 1.0,
                "false_edges": fp,
                "exact_worlds": exact,
                "exact_reachable_worlds": exact_reachable,
                "never_operated": ",".join(sorted(unreachable)) or "-",
                "robot_actions_per_edge": actions / edges_true,
                "vlm_calls_per_edge": calls / edges_true,
                "photometric_verdicts": photometric,
                "vlm_verdicts": vlm_verdicts,
                "wall_s": wall,
            }
        )
    return rows


def _torch_threads() -> int:
    import torch

    return int(torch.get_num_threads())


def _robot_config(resolution: tuple[int, int]) -> Any:
    """The default robot with a ``resolution`` (width, height) hand camera."""
    from spotlight import sim

    return sim.SimulatedRobotConfig(image_size=resolution)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument(
        "--exact-seeds", type=int, default=3, help="seeds of the error_rate=0 runs (default 3)"
    )
    ap.add_argument("--quick", action="store_true", help="2 seeds, 200 frames")
    args, _ = ap.parse_known_args(argv)
    n_seeds, n_frames = (2, 200) if args.quick else (args.seeds, args.frames)
    n_exact = min(n_seeds, args.exact_seeds)
    load = os.getloadavg()[0]
    figures: dict[str, Any] = {"loadavg_start": load}
    js = bench_json()
    figures["json_round_trip"] = js
    print_table([js], title="scene graph JSON round trip (1,000 nodes)")
    reg = bench_register(n_frames)
    figures["register_switches"] = reg
    print_table([reg], title=f"register_switches on {n_frames} frames")
    from spotlight import sim

    if hasattr(sim, "SimulatedRobot") and hasattr(sim, "SimulatedVLM"):
        res = (320, 240)
        exact = bench_explore(list(range(n_exact)), 0.0, ["single", "verify"], resolution=res)
        noisy = bench_explore(list(range(n_seeds)), 0.1, ["single", "verify"], resolution=res)
        figures["explore"] = exact + noisy
        figures["explore_resolution"] = list(res)
        figures["explore_robot"] = (
            "SimulatedRobot defaults (localization_noise 0.01 m, heading 0.5 deg)"
        )
        print_table(exact + noisy, title="discover_wiring in the apartment")
    else:
        figures["explore"] = "not run: spotlight.sim has no SimulatedRobot/SimulatedVLM yet"
        print(figures["explore"])
    figures["loadavg_end"] = os.getloadavg()[0]
    figures["machine"] = machine_info()
    path = write_result("explore", figures)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
