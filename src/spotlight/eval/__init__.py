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
    ExperimentResult,
    robot_placement,
    run_experiment,
)

__all__ = [
    "EXPERIMENTS",
    "ExperimentResult",
    "robot_placement",
    "run_demo",
    "run_experiment",
]
