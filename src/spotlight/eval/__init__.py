"""The paper's experiments in simulation (Table II) and the end-to-end demo.

Examples:
    >>> from spotlight.eval import run_experiment
    >>> result = run_experiment("CF", trials=1, switches=[0], progress=False)  # doctest: +SKIP
    >>> result.success_rate, result.ci95  # doctest: +SKIP
"""

from __future__ import annotations

from spotlight.eval._demo import run_demo
from spotlight.eval._experiments import (
    EXPERIMENTS,
    PAPER_SUCCESS_RATES,
    AttemptRecord,
    ExperimentResult,
    ExperimentSpec,
    robot_placement,
    run_attempt,
    run_experiment,
)
from spotlight.eval._noise import BoxNoise
from spotlight.eval._report import format_table, save_figure
from spotlight.eval._stats import normal_interval, wilson_interval

__all__ = [
    "EXPERIMENTS",
    "PAPER_SUCCESS_RATES",
    "AttemptRecord",
    "BoxNoise",
    "ExperimentResult",
    "ExperimentSpec",
    "format_table",
    "normal_interval",
    "robot_placement",
    "run_attempt",
    "run_demo",
    "run_experiment",
    "save_figure",
    "wilson_interval",
]
