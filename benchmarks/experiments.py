"""The paper's experiments (Table II) in simulation, plus the paper's components side by side.

    python benchmarks/experiments.py [--trials 10] [--workers 2] [--quick]
    python benchmarks/experiments.py --box-noise 0.05 0.1 0.15   # box optimisation's sensitivity
    python benchmarks/experiments.py --boxes                      # close-up box errors only

Runs CF, CA, FA, CF-NBB, CF-2R, CF-1R with the default (improved) components and CF once more
with the paper's components (``method="paper"`` box refinement, ``mean`` averaging, the 5 cm
view gate without the drift fallback), all in one run. Also measures the compute time of
``operate`` per switch without the simulator's own time (rendering and physics), from a CF run
with the time spent inside robot calls subtracted.
Writes ``benchmarks/results/experiments.json`` (with the simulated robot's error model, its
constructor defaults) and the stacked bar chart ``benchmarks/results/pipeline_evaluation.png``
(``experiments_<N>trials.json`` and ``pipeline_evaluation_<N>trials.png`` for another
``--trials N``).
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

from _common import RESULTS, print_table, write_result

from spotlight.eval import EXPERIMENTS, run_experiment
from spotlight.eval._experiments import PAPER_SUCCESS_RATES
from spotlight.eval._noise import BoxNoise
from spotlight.eval._report import format_table, save_figure
from spotlight.pipeline import PipelineConfig
from spotlight.robot import HAND_CAMERA


def _paper_config() -> PipelineConfig:
    base = PipelineConfig()
    return base.model_copy(
        update={
            "averaging": "mean",
            "reanchor_radius": None,
            "refine": base.refine.model_copy(update={"method": "paper"}),
        }
    )


class _Timed:
    """Forwards every call to an object (robot, VLM) and adds up the time spent inside it."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.seconds = 0.0

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self.inner, name)
        if not callable(attr):
            return attr

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return attr(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0

        return timed


def operate_compute_times(n_switches: int = 9, seed: int = 0, threads: int = 1) -> list[float]:
    """Seconds of pipeline compute per ``operate`` (robot/simulator time subtracted), CF placement.

    Runs with ``threads`` torch threads, as the experiments do (``run_experiment``'s default 1:
    two OpenMP threads on a loaded 2-core machine made detection many times slower).
    """
    import torch

    from spotlight.detect import YoloDetector
    from spotlight.eval import robot_placement
    from spotlight.pipeline import Pipeline
    from spotlight.sim import SimulatedRobot, SimulatedVLM, make_world

    world = make_world("test_rig", seed=seed)
    vlm = _Timed(SimulatedVLM(world, seed=seed))
    pipe = Pipeline(PipelineConfig(), YoloDetector.default(), vlm)
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    times = []
    for i, element in enumerate([e for e in world.elements if e.kind == "switch"][:n_switches]):
        robot = _Timed(SimulatedRobot(world, seed=seed + i))
        base, T = robot_placement(world, 1.5, 0.0)
        robot.move_base(base)
        robot.move_camera(T)
        robot.seconds = vlm.seconds = 0.0
        t0 = time.perf_counter()
        pipe.operate(robot, element.pose)
        times.append(time.perf_counter() - t0 - robot.seconds - vlm.seconds)
    torch.set_num_threads(previous)
    return times


def closeup_box_errors(seed: int = 0) -> dict[str, Any]:
    """Detector boxes against refined boxes on the close-ups of CF (ideal robot, so boxes alone differ).

    For each switch of the rig, the pipeline's close-up views (4) are rendered, the switch's
    detection (at the close-up ``imgsz``) is refined with the default refinement, and both are
    compared with the true box: centre offset in pixels and IoU.
    """
    import math

    import numpy as np
    import torch

    from spotlight import bbox_refine
    from spotlight._steps import horizontal_fov
    from spotlight.detect import YoloDetector
    from spotlight.pipeline import Pipeline
    from spotlight.pipeline._results import Candidate
    from spotlight.robot.motion import drive_near
    from spotlight.sim import SimulatedRobot, SimulatedRobotConfig, SimulatedVLM, make_world

    torch.set_num_threads(1)
    world = make_world("test_rig", seed=seed)
    pipe = Pipeline(PipelineConfig(), YoloDetector.default(), SimulatedVLM(world, seed=seed))
    ideal = SimulatedRobotConfig(
        localization_noise=0.0,
        heading_noise_deg=0.0,
        arm_position_noise=0.0,
        arm_rotation_noise_deg=0.0,
        gripper_noise=0.0,
    )

    rows: list[dict[str, Any]] = []
    for i, el in enumerate(e for e in world.elements if e.kind == "switch"):
        robot = SimulatedRobot(world, ideal, seed=i)
        drive_near(robot, el.pose, distance=pipe.config.stand_off)
        cand = Candidate(None, None, el.pose, max(el.plate_size), horizontal_fov(robot.intrinsics))  # type: ignore[arg-type]
        for T in pipe._viewpoints(cand):
            robot.move_camera(T)
            frame = robot.capture(HAND_CAMERA)
            assert robot.last_render is not None
            truth = next(t for t in robot.last_render.truth if t.element_id == el.element_id)
            dets = pipe.detector.detect(frame.rgb, **pipe.config.detect.model_dump())
            if not dets:
                rows.append({"model": el.model, "detected": False})
                continue
            cx, cy = truth.bbox.center
            det = min(dets, key=lambda d: math.hypot(d.bbox.center[0] - cx, d.bbox.center[1] - cy))
            ref = bbox_refine.refine_bbox(frame.rgb, det.bbox, config=pipe.config.refine).box
            rows.append(
                {
                    "model": el.model,
                    "detected": True,
                    "raw_center_px": math.hypot(det.bbox.center[0] - cx, det.bbox.center[1] - cy),
                    "refined_center_px": math.hypot(ref.center[0] - cx, ref.center[1] - cy),
                    "raw_iou": det.bbox.iou(truth.bbox),
                    "refined_iou": ref.iou(truth.bbox),
                }
            )
    ok = [r for r in rows if r["detected"]]
    summary: dict[str, Any] = {"views": len(rows), "detected": len(ok)}
    for k in ("raw_center_px", "refined_center_px", "raw_iou", "refined_iou"):
        v = np.array([r[k] for r in ok])
        summary[k] = {
            "median": float(np.median(v)),
            "mean": float(np.mean(v)),
            "max": float(v.max()),
        }
    summary["refined_worse_by_5px"] = sum(
        r["refined_center_px"] > r["raw_center_px"] + 5.0 for r in ok
    )
    summary["rows"] = rows
    return summary


class _OneBox:
    """A detector stub that always finds the same 100 × 100 px box."""

    def detect(self, rgb: Any, **kwargs: Any) -> list[Any]:
        from spotlight.types import BBox, Detection

        return [Detection(BBox(100.0, 100.0, 200.0, 200.0), 1.0)]


def mean_noisy_iou(sigma: float, n: int = 4000) -> float:
    """Mean IoU of a :class:`~spotlight.BoxNoise` box with the box it came from."""
    import numpy as np

    from spotlight.types import BBox

    noisy = BoxNoise(_OneBox(), sigma, np.random.default_rng(0))
    ref, rgb = BBox(100.0, 100.0, 200.0, 200.0), np.zeros((300, 300, 3), np.uint8)
    return float(np.mean([noisy.detect(rgb)[0].bbox.iou(ref) for _ in range(n)]))


def box_noise_sweep(
    sigmas: list[float], *, trials: int, seed: int, workers: int, threads: int
) -> list[dict[str, Any]]:
    """CF and CF-NBB with the detector's boxes perturbed by each ``sigma`` (a looser detector)."""
    rows = []
    for sigma in sigmas:
        row: dict[str, Any] = {"box_noise": sigma, "mean_iou_vs_detector": mean_noisy_iou(sigma)}
        for name in ("CF", "CF-NBB"):
            r = run_experiment(
                name,
                trials=trials,
                seed=seed,
                workers=workers,
                threads=threads,
                box_noise=sigma,
                progress=False,
            )
            row[name] = r.success_rate
            row[f"{name} ci95"] = f"[{r.ci95[0]:.2f}, {r.ci95[1]:.2f}]"
            row[f"{name} failures"] = " ".join(f"{k[:3]} {v}" for k, v in r.failures.items() if v)
        rows.append(row)
    return rows


def robot_error_model() -> dict[str, float]:
    """The SimulatedRobot's error defaults the experiments ran with (its config's)."""
    from spotlight.sim import SimulatedRobotConfig

    names = (
        "localization_noise",
        "heading_noise_deg",
        "drift_length",
        "arm_position_noise",
        "arm_rotation_noise_deg",
        "gripper_noise",
    )
    defaults = SimulatedRobotConfig()
    return {n: getattr(defaults, n) for n in names}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--trials", type=int, default=10)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch threads per process")
    p.add_argument("--quick", action="store_true", help="2 trials per switch (a smoke run)")
    p.add_argument(
        "--boxes",
        action="store_true",
        help="only compare detector and refined boxes on CF's close-ups (experiments_boxes.json)",
    )
    p.add_argument(
        "--box-noise",
        type=float,
        nargs="+",
        default=None,
        metavar="SIGMA",
        help="only run CF and CF-NBB with each box edge error (fraction of the box size) added "
        "to the detector's boxes (experiments_box_noise.json)",
    )
    args = p.parse_args(argv)
    trials = 2 if args.quick else args.trials
    if args.box_noise:
        t0 = time.perf_counter()
        rows = box_noise_sweep(
            args.box_noise,
            trials=trials,
            seed=args.seed,
            workers=args.workers,
            threads=args.threads,
        )
        print_table(rows, title="box optimisation against a looser detector")
        write_result(
            "experiments_box_noise",
            {"trials_per_switch": trials, "rows": rows, "seconds": time.perf_counter() - t0},
        )
        return 0
    if args.boxes:
        boxes = closeup_box_errors(seed=args.seed)
        print_table(
            [
                {"box": k, **{s: round(boxes[k][s], 3) for s in ("median", "mean", "max")}}
                for k in ("raw_center_px", "refined_center_px", "raw_iou", "refined_iou")
            ],
            title=f"close-up boxes ({boxes['detected']}/{boxes['views']} views detected)",
        )
        write_result("experiments_boxes", boxes)
        return 0

    t0 = time.perf_counter()
    results = [
        run_experiment(
            n,
            trials=trials,
            seed=args.seed,
            workers=args.workers,
            threads=args.threads,
            progress=False,
        )
        for n in EXPERIMENTS
    ]
    eval_s = time.perf_counter() - t0
    paper = run_experiment(
        "CF",
        trials=trials,
        seed=args.seed,
        workers=args.workers,
        threads=args.threads,
        config=_paper_config(),
        progress=False,
    )
    print(format_table(results))
    rows = [
        {
            "experiment": r.name,
            "SR": r.success_rate,
            "ci95_low": r.ci95[0],
            "ci95_high": r.ci95[1],
            "paper_SR": PAPER_SUCCESS_RATES[r.name],
            "delta_vs_paper": r.success_rate - PAPER_SUCCESS_RATES[r.name],
        }
        for r in results
    ]
    rows.append(
        {
            "experiment": "CF (paper components)",
            "SR": paper.success_rate,
            "ci95_low": paper.ci95[0],
            "ci95_high": paper.ci95[1],
            "paper_SR": 0.84,
            "delta_vs_paper": paper.success_rate - 0.84,
        }
    )
    print_table(rows, title="success rates")
    compute = operate_compute_times(seed=args.seed, threads=args.threads)
    median_compute = statistics.median(compute)
    print(
        f"\noperate compute per switch (simulator time subtracted): median {median_compute:.2f} s over {len(compute)}"
    )
    print(f"six experiments: {eval_s:.0f} s with {args.workers} workers")
    RESULTS.mkdir(parents=True, exist_ok=True)
    # the paper's 10 trials keep the plain names
    suffix = "" if trials == 10 else f"_{trials}trials"
    save_figure(results, RESULTS / f"pipeline_evaluation{suffix}.png")
    sr = {r.name: r.success_rate for r in results}
    write_result(
        f"experiments{suffix}",
        {
            "trials_per_switch": trials,
            "workers": args.workers,
            "torch_threads_per_process": args.threads,
            "robot_error_model": robot_error_model(),
            "experiments": [r.summary() | {"attempts": None} for r in results],
            "paper_components_CF": paper.summary() | {"attempts": None},
            "ordering": {
                "CF>=CA>=FA": sr["CF"] >= sr["CA"] >= sr["FA"],
                "CF>CF-NBB": sr["CF"] > sr["CF-NBB"],
                "CF>CF-2R>CF-1R": sr["CF"] > sr["CF-2R"] > sr["CF-1R"],
                "default>paper_components": sr["CF"] > paper.success_rate,
            },
            "operate_compute_s": {"median": median_compute, "all": compute},
            "six_experiments_s": eval_s,
        },
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
