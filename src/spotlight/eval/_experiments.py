"""The paper's experiments (Table II) in the simulated test rig.

The robot stands at polar coordinates ``p(r, α)`` around the rig (origin at the rig's centre,
``α = 0`` straight in front), gazes at the rig, and attempts one switch: locate, refine, afford,
operate. Every switch is attempted ``trials`` times. Each attempt draws its randomness from
``(seed, switch, trial)`` alone, so results do not depend on the number of workers.
"""

from __future__ import annotations

import logging
import math
import os
from collections import Counter
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from spotlight._checks import check_positive, check_positive_int
from spotlight._progress import progress_iter
from spotlight.errors import InvalidInputError
from spotlight.eval._noise import BoxNoise
from spotlight.eval._stats import normal_interval, wilson_interval
from spotlight.geometry import orthonormal_basis
from spotlight.pipeline import InteractionResult, Pipeline, PipelineConfig, Stage
from spotlight.robot import SE2Pose
from spotlight.robot.motion import gaze_pose
from spotlight.types import ElementPose

__all__ = [
    "EXPERIMENTS",
    "PAPER_SUCCESS_RATES",
    "AttemptRecord",
    "ExperimentResult",
    "ExperimentSpec",
    "robot_placement",
    "run_attempt",
    "run_experiment",
]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class ExperimentSpec:
    """One row of Table II: where the robot stands and what the pipeline may use.

    Table II varies only the start ``p(r, α)``, the number of refinement views and the box
    optimisation; every experiment keeps the paper's 5 tries.
    """

    name: str
    radius: float  # m from the rig centre
    max_angle_deg: float  # α uniform in ±max_angle_deg (0: fixed, straight in front)
    viewpoints: int = 4
    max_tries: int = 5
    refine_boxes: bool = True
    description: str = ""

    def config(self, base: PipelineConfig) -> PipelineConfig:
        """``base`` with this experiment's viewpoints, tries and box optimisation."""
        return base.model_copy(
            update={
                "viewpoints": self.viewpoints,
                "max_tries": self.max_tries,
                "refine_boxes": self.refine_boxes,
            }
        )


EXPERIMENTS: dict[str, ExperimentSpec] = {
    s.name: s
    for s in (
        ExperimentSpec(
            "CF", 1.5, 0.0, description="close, fixed position, 4 refinements, box optimisation"
        ),
        ExperimentSpec("CA", 1.5, 22.5, description="close, angle in ±22.5°"),
        ExperimentSpec("FA", 2.0, 22.5, description="far (2 m), angle in ±22.5°"),
        ExperimentSpec(
            "CF-NBB", 1.5, 0.0, refine_boxes=False, description="CF without box optimisation"
        ),
        ExperimentSpec("CF-2R", 1.5, 0.0, viewpoints=2, description="CF with 2 refinement views"),
        ExperimentSpec("CF-1R", 1.5, 0.0, viewpoints=1, description="CF with 1 refinement view"),
    )
}

PAPER_SUCCESS_RATES = {
    "CF": 0.84,
    "CA": 0.79,
    "FA": 0.68,
    "CF-NBB": 0.77,
    "CF-2R": 0.67,
    "CF-1R": 0.52,
}

# An attempt whose pose is off by more than this (or whose normal is) counts as a refinement failure.
CENTER_TOLERANCE = 0.01  # m
NORMAL_TOLERANCE = math.radians(10.0)
CAMERA_HEIGHT = 1.1  # m, hand camera during the coarse look
CAMERA_FORWARD = 0.45  # m, hand camera ahead of the base centre


@dataclass(frozen=True, slots=True)
class AttemptRecord:
    """One attempt: which switch, where the robot stood, and what happened."""

    experiment: str
    element_id: str
    model: str
    trial: int
    radius: float
    angle_deg: float
    success: bool
    failure: str | None  # detection | refinement | affordance | interaction
    pipeline_stage: str | None  # where the pipeline itself stopped
    reason: str
    center_error: float | None  # m, refined pose vs truth
    normal_error_deg: float | None
    affordance_correct: bool | None
    timings_s: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class ExperimentResult:
    """All attempts of one experiment and their summary."""

    name: str
    attempts: list[AttemptRecord]

    @property
    def n(self) -> int:
        """Number of attempts."""
        return len(self.attempts)

    @property
    def successes(self) -> int:
        """Number of successful attempts."""
        return sum(a.success for a in self.attempts)

    @property
    def success_rate(self) -> float:
        """``N_success / N_attempt``."""
        return self.successes / self.n if self.n else 0.0

    @property
    def ci95(self) -> tuple[float, float]:
        """The paper's normal-approximation 95 % interval."""
        return normal_interval(self.successes, self.n)

    @property
    def wilson95(self) -> tuple[float, float]:
        """Wilson's 95 % interval."""
        return wilson_interval(self.successes, self.n)

    @property
    def failures(self) -> dict[str, int]:
        """Failed attempts per stage (the paper's taxonomy plus ``interaction``)."""
        counts = Counter(a.failure for a in self.attempts if a.failure is not None)
        return {s.value: counts.get(s.value, 0) for s in Stage}

    def per_switch(self) -> dict[str, float]:
        """Success rate per switch model."""
        by: dict[str, list[bool]] = {}
        for a in self.attempts:
            by.setdefault(a.model, []).append(a.success)
        return {k: sum(v) / len(v) for k, v in sorted(by.items())}

    def summary(self) -> dict[str, Any]:
        """A JSON-ready summary with the per-attempt records."""
        return {
            "name": self.name,
            "n": self.n,
            "success_rate": self.success_rate,
            "ci95_normal": self.ci95,
            "ci95_wilson": self.wilson95,
            "failures": self.failures,
            "per_switch": self.per_switch(),
            "paper_success_rate": PAPER_SUCCESS_RATES.get(self.name),
            "attempts": [asdict(a) for a in self.attempts],
        }


def _rig_frame(world: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre of the rig's switches, their common outward normal and the rig's lateral axis."""
    switches = [e for e in world.elements if e.kind == "switch"]
    centre = np.mean([e.pose.center for e in switches], axis=0)
    normal = np.mean([e.pose.normal for e in switches], axis=0)
    lateral, _, normal = orthonormal_basis(normal)
    return centre, normal, lateral


def robot_placement(world: Any, radius: float, angle: float) -> tuple[SE2Pose, Any]:
    """Base pose at ``p(r, α)`` facing the rig, and the coarse-look camera pose ``T_world_camera``."""
    centre, normal, lateral = _rig_frame(world)
    direction = math.cos(angle) * normal + math.sin(angle) * lateral
    direction[2] = 0.0
    direction /= np.linalg.norm(direction)
    base_xy = centre[:2] + radius * direction[:2]
    base = SE2Pose(float(base_xy[0]), float(base_xy[1]), math.atan2(-direction[1], -direction[0]))
    return base, gaze_pose(base, centre, height=CAMERA_HEIGHT, forward=CAMERA_FORWARD)


def _believed_truth(robot: Any, element: Any) -> ElementPose:
    """The element's true pose in the frame the robot believes it is in (its localisation error removed)."""
    T_believed_true = robot.base_pose.to_transform() @ robot.true_base_pose.to_transform().inverse()
    return ElementPose(
        T_believed_true.apply(element.pose.center), T_believed_true.rotate(element.pose.normal)
    )


def _classify(
    truth: ElementPose, element: Any, result: InteractionResult
) -> tuple[str | None, float | None, float | None, bool | None]:
    """The paper's failure class of an attempt, from the ground truth (in the robot's believed frame)."""
    from spotlight.sim._catalog import model_affordance

    center_err = normal_err = None
    if result.refine is not None and result.refine.pose is not None:
        center_err = result.refine.pose.distance_to(truth)
        normal_err = math.degrees(result.refine.pose.angle_to(truth))
    aff_ok = None
    if result.afford is not None:
        expected = model_affordance(element.model)
        got = result.afford.affordance
        aff_ok = all(
            getattr(got, k) == getattr(expected, k)
            for k in ("switch_type", "button_count", "arrangement")
        )
    if result.failed_stage in (Stage.DETECTION, Stage.REFINEMENT):
        return result.failed_stage.value, center_err, normal_err, aff_ok
    if aff_ok is False or result.failed_stage is Stage.AFFORDANCE:
        return Stage.AFFORDANCE.value, center_err, normal_err, aff_ok
    if not result.success:
        pose_bad = (
            center_err is None
            or center_err > CENTER_TOLERANCE
            or (normal_err or 0.0) > math.degrees(NORMAL_TOLERANCE)
        )
        return (
            (Stage.REFINEMENT if pose_bad else Stage.INTERACTION).value,
            center_err,
            normal_err,
            aff_ok,
        )
    return None, center_err, normal_err, aff_ok


def run_attempt(
    pipeline: Pipeline,
    spec: ExperimentSpec,
    element_index: int,
    trial: int,
    *,
    seed: int = 0,
    box_noise: float = 0.0,
) -> AttemptRecord:
    """One attempt of ``spec`` on the ``element_index``-th switch of the test rig.

    ``box_noise`` > 0 perturbs the detector's boxes (:class:`BoxNoise`, its own random stream,
    so every other draw of the attempt stays the same).
    """
    from spotlight.sim import SimulatedRobot, make_world

    if box_noise:
        noisy = BoxNoise(
            pipeline.detector, box_noise, np.random.default_rng([seed, element_index, trial, 1])
        )
        pipeline = replace(pipeline, detector=noisy)

    world = make_world("test_rig", seed=seed)
    element = [e for e in world.elements if e.kind == "switch"][element_index]
    rng = np.random.default_rng([seed, element_index, trial])
    angle = (
        math.radians(rng.uniform(-spec.max_angle_deg, spec.max_angle_deg))
        if spec.max_angle_deg
        else 0.0
    )
    robot = SimulatedRobot(world, seed=int(rng.integers(2**31)))
    base, T_gaze = robot_placement(world, spec.radius, angle)
    robot.move_base(base)
    robot.move_camera(T_gaze)
    result = pipeline.operate(robot, element.pose)
    failure, c_err, n_err, aff_ok = _classify(_believed_truth(robot, element), element, result)
    return AttemptRecord(
        spec.name,
        element.element_id,
        element.model,
        trial,
        spec.radius,
        math.degrees(angle),
        result.success and failure is None,
        failure,
        None if result.failed_stage is None else result.failed_stage.value,
        result.reason,
        c_err,
        n_err,
        aff_ok,
        dict(result.timings_s),
    )


# -- process-pool plumbing: one pipeline per worker ----------------------------------------------
_WORKER: dict[str, Any] = {}


def _pipeline_for(config: PipelineConfig, seed: int) -> Pipeline:
    from spotlight.detect import YoloDetector
    from spotlight.sim import SimulatedVLM, make_world

    key = (config.model_dump_json(), seed)
    if _WORKER.get("key") != key:
        vlm = SimulatedVLM(make_world("test_rig", seed=seed), seed=seed)
        _WORKER.update(key=key, pipeline=Pipeline(config, YoloDetector.default(), vlm))
    pipe: Pipeline = _WORKER["pipeline"]
    return pipe


def _run_job(job: tuple[PipelineConfig, ExperimentSpec, int, int, int, float]) -> AttemptRecord:
    config, spec, index, trial, seed, box_noise = job
    return run_attempt(
        _pipeline_for(config, seed), spec, index, trial, seed=seed, box_noise=box_noise
    )


def _set_threads(n: int) -> int:
    """Set torch's intra-op thread count; return the previous one."""
    import torch

    previous = torch.get_num_threads()
    if previous != n:
        torch.set_num_threads(n)
    return previous


@contextmanager
def _torch_threads(n: int) -> Iterator[None]:
    previous = _set_threads(n)
    try:
        yield
    finally:
        _set_threads(previous)


def run_experiment(
    name: str,
    *,
    trials: int = 10,
    seed: int = 0,
    workers: int = 1,
    config: PipelineConfig | None = None,
    switches: Sequence[int] | None = None,
    threads: int = 1,
    box_noise: float = 0.0,
    progress: bool = True,
) -> ExperimentResult:
    """Run one of :data:`EXPERIMENTS` in the simulated test rig.

    Args:
        name: ``"CF"``, ``"CA"``, ``"FA"``, ``"CF-NBB"``, ``"CF-2R"`` or ``"CF-1R"``.
        trials: Attempts per switch (paper: 10, so 90 attempts).
        seed: World, placement and sensor seed; the same seed gives the same result for any
            ``workers``.
        workers: Processes to run attempts in.
        config: Base pipeline configuration (default: ``PipelineConfig()``, the improved
            components); the experiment overrides viewpoints, tries and box optimisation.
        switches: Indices of the rig's switches to attempt (default: all nine).
        threads: torch threads per process. 1 by default: on a busy 2-core machine two OpenMP
            threads per process made one detection 15× slower (2.1 s against 0.14 s, measured).
        box_noise: Edge error added to every detector box, as a fraction of its size
            (:class:`BoxNoise`; 0: the detector's own boxes). Simulates a looser detector.
        progress: Show a progress bar.

    Raises:
        InvalidInputError: Unknown experiment, ``trials``/``workers``/``threads`` that are not
            positive integers, or a negative ``box_noise``.
    """
    if name not in EXPERIMENTS:
        raise InvalidInputError(
            f"name: unknown experiment {name!r}; choose from {sorted(EXPERIMENTS)}", argument="name"
        )
    trials = check_positive_int("trials", trials)
    workers = check_positive_int("workers", workers)
    threads = check_positive_int("threads", threads)
    noise = check_positive("box_noise", box_noise, allow_zero=True)
    spec = EXPERIMENTS[name]
    cfg = spec.config(config or PipelineConfig())
    indices = list(range(9)) if switches is None else list(switches)
    jobs = [(cfg, spec, i, t, seed, noise) for t in range(trials) for i in indices]
    if workers == 1:
        with _torch_threads(threads):
            records = [
                _run_job(j) for j in progress_iter(jobs, desc=f"eval {name}", progress=progress)
            ]
    else:
        with ProcessPoolExecutor(
            max_workers=workers, initializer=_set_threads, initargs=(threads,)
        ) as pool:
            records = list(
                progress_iter(
                    pool.map(_run_job, jobs),
                    desc=f"eval {name}",
                    total=len(jobs),
                    progress=progress,
                )
            )
    result = ExperimentResult(name, records)
    logger.info("%s: SR %.2f (%d/%d)", name, result.success_rate, result.successes, result.n)
    return result


def default_workers() -> int:
    """Number of worker processes to use by default: the CPU count."""
    return max(1, os.cpu_count() or 1)
