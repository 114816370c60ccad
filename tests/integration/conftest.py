"""Fixtures for cross-module runs."""

from __future__ import annotations

from typing import Any, ClassVar

import pytest

from spotlight.types import Detection


class TruthDetector:
    """``detect(rgb)`` returns the switches visible in ``robot``'s last render (score 0.99).

    It isolates the pipeline from the detector's quality (which ``benchmarks/experiments.py``
    measures with the real default model).
    """

    names: ClassVar[list[str]] = ["switch"]

    def __init__(self, robot: Any) -> None:
        self.robot = robot

    def detect(self, rgb: Any, **_: Any) -> list[Detection]:
        render = self.robot.last_render
        if render is None:
            return []
        return [
            Detection(t.bbox, 0.99, 0, "switch")
            for t in render.truth
            if t.kind == "switch" and not t.truncated
        ]


@pytest.fixture
def truth_detector() -> type[TruthDetector]:
    return TruthDetector
