"""The Pipeline: the one composition of detection, box refinement, pose, affordance and action.

It owns no algorithm: every step calls a pure function of another module and keeps the
intermediates in a frozen result, so a failed attempt can be inspected and drawn
(``spotlight.viz``). Three flows share it: :meth:`Pipeline.operate` (find, understand and
operate a switch), :meth:`Pipeline.actuate` (execute a known primitive on a switch whose pose a
map stores, re-found close up: what wiring discovery does) and :meth:`Pipeline.open` (a swing
door or a drawer).
"""

from __future__ import annotations

from spotlight.pipeline._config import ActuateConfig, OpenConfig, PipelineConfig
from spotlight.pipeline._pipeline import Pipeline
from spotlight.pipeline._results import ActuateResult, InteractionResult, Stage

__all__ = [
    "ActuateConfig",
    "ActuateResult",
    "InteractionResult",
    "OpenConfig",
    "Pipeline",
    "PipelineConfig",
    "Stage",
]
