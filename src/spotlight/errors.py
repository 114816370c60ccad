"""Every error that spotlight raises on purpose.

The tree::

    SpotlightError
    ├── InvalidInputError (also ValueError)   bad argument; names it
    ├── MissingDependencyError (also ImportError)
    ├── CheckpointError
    │   └── UnsafeCheckpointError              a pickle global that is not allowed
    ├── RefinementError
    ├── PoseError
    ├── AffordanceError                        an affordance with no motion mapping
    ├── VLMError                               transport / HTTP status
    │   ├── VLMTimeoutError
    │   └── VLMResponseError                   the answer could not be used; carries ``raw``
    └── RobotError
"""

from __future__ import annotations

import enum
from typing import Any

__all__ = [
    "AffordanceError",
    "CheckpointError",
    "InvalidInputError",
    "MissingDependencyError",
    "PoseError",
    "PoseFailure",
    "RefinementError",
    "RobotError",
    "SpotlightError",
    "UnsafeCheckpointError",
    "VLMError",
    "VLMResponseError",
    "VLMTimeoutError",
]


class SpotlightError(Exception):
    """Base class of every error raised on purpose by spotlight."""


class InvalidInputError(SpotlightError, ValueError):
    """A bad argument: the message names the argument and what was wrong.

    Attributes:
        argument: Name of the offending argument or field, when known.
        expected: What was expected, when stated.
        got: What was received (a short description), when stated.
    """

    def __init__(
        self,
        message: str,
        *,
        argument: str | None = None,
        expected: str | None = None,
        got: Any = None,
    ) -> None:
        super().__init__(message)
        self.argument = argument
        self.expected = expected
        self.got = got


class MissingDependencyError(SpotlightError, ImportError):
    """An optional dependency is not installed; the message says which extra brings it."""


class CheckpointError(SpotlightError):
    """A checkpoint file is missing, corrupt or holds something other than expected."""


class UnsafeCheckpointError(CheckpointError):
    """A pickled checkpoint references a global that is not on the allow-list.

    Attributes:
        global_name: The fully qualified ``module.name`` that was refused.
    """

    def __init__(self, message: str, *, global_name: str | None = None) -> None:
        super().__init__(message)
        self.global_name = global_name


class RefinementError(SpotlightError):
    """Bounding-box refinement could not run."""


class PoseFailure(str, enum.Enum):
    """Why a :class:`PoseError` was raised (its ``failure`` field)."""

    NO_DEPTH = "no_depth"  # no valid depth measurement at all
    TOO_FEW_POINTS = "too_few_points"  # some points, fewer than the fit needs
    DEGENERATE = "degenerate"  # collinear points, no plane fits, the normals cancel
    MISSES_PLANE = "misses_plane"  # a ray or a box does not meet the fitted plane
    NO_POSES = "no_poses"  # nothing to average


class PoseError(SpotlightError):
    """A 3D pose could not be estimated (no depth, too few or degenerate points).

    Attributes:
        failure: Why, as a :class:`PoseFailure` (assert on it, not on the message).
    """

    def __init__(self, message: str, *, failure: PoseFailure) -> None:
        super().__init__(message)
        self.failure = failure


class AffordanceError(SpotlightError):
    """An affordance has no motion-primitive mapping."""


class VLMError(SpotlightError):
    """A vision-language-model request failed.

    Attributes:
        status_code: HTTP status, when the server answered.
        body: An excerpt of the response body, when there was one.
    """

    def __init__(
        self, message: str, *, status_code: int | None = None, body: str | None = None
    ) -> None:
        super().__init__(message)
        self.status_code = status_code
        self.body = body


class VLMTimeoutError(VLMError):
    """A VLM request did not finish within its timeout."""


class VLMResponseError(VLMError):
    """A VLM answered but the answer could not be used.

    Attributes:
        raw: The raw answer text (or body) that failed to parse or validate.
    """

    def __init__(
        self, message: str, *, raw: str | None = None, status_code: int | None = None
    ) -> None:
        super().__init__(message, status_code=status_code, body=raw)
        self.raw = raw


class RobotError(SpotlightError):
    """The robot (or its connection, lease or SDK) failed."""
