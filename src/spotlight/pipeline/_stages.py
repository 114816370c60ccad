"""Stage plumbing shared by the flows: timing, turning expected errors into a named failure, stowing."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager

from spotlight.errors import AffordanceError, InvalidInputError, PoseError, RobotError, VLMError
from spotlight.pipeline._results import Stage
from spotlight.robot import OutcomeStatus, Robot

__all__ = ["StageFailedError", "safe_stow", "stage"]

logger = logging.getLogger(__name__)

_STAGE_ERRORS = (RobotError, PoseError, VLMError, AffordanceError, InvalidInputError)


class StageFailedError(Exception):
    """A flow stopped at ``stage`` for ``reason`` (caught by the flow, never seen by users)."""

    def __init__(self, stage: Stage, reason: str) -> None:
        super().__init__(reason)
        self.stage, self.reason = stage, reason


@contextmanager
def stage(name: Stage, timings: dict[str, float]) -> Iterator[None]:
    """Time a stage and turn the errors it may raise into a :class:`StageFailedError`."""
    t0 = time.perf_counter()
    try:
        yield
    except _STAGE_ERRORS as exc:
        raise StageFailedError(name, f"{type(exc).__name__}: {exc}") from exc
    finally:
        timings[name.value] = time.perf_counter() - t0


def safe_stow(robot: Robot) -> None:
    """Stow the arm; a failure is logged, not raised (the flow's own failure matters more)."""
    try:
        outcome = robot.stow()
    except RobotError as exc:
        logger.warning("stow failed: %s", exc)
        return
    if outcome.status is not OutcomeStatus.SUCCESS:
        logger.warning("stow failed: %s", outcome.reason)
