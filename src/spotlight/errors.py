"""Every error that spotlight raises on purpose.

The tree::

    SpotlightError
    ├── InvalidInputError (also ValueError)   bad argument; names it
    ├── MissingDependencyError (also ImportError)
    ├── CheckpointError                        carries ``failure`` (a CheckpointFailure)
    │   └── UnsafeCheckpointError              a pickle global that is not allowed
    ├── RefinementError
    ├── PoseError                              carries ``failure`` (a PoseFailure)
    ├── AffordanceError                        an affordance with no motion mapping
    ├── VLMError                               transport / HTTP status
    │   ├── VLMTimeoutError
    │   └── VLMResponseError                   the answer could not be used; carries ``raw``
    └── RobotError                             carries ``failure`` (a RobotFailure)

Tests and callers branch on those fields (and on ``InvalidInputError.argument``), never on the
message text, which is for people.
"""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Any

__all__ = [
    "AffordanceError",
    "CheckpointError",
    "CheckpointFailure",
    "InvalidInputError",
    "MissingDependencyError",
    "PoseError",
    "PoseFailure",
    "RefinementError",
    "RobotError",
    "RobotFailure",
    "SpotlightError",
    "TrainingError",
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
    """An optional dependency is not installed; the message says which extra brings it.

    Attributes:
        module: The dotted name of the module that could not be imported, when known.
        extra: The spotlight extra that brings it (``"core"`` for a core dependency), when known.
    """

    def __init__(
        self, message: str, *, module: str | None = None, extra: str | None = None
    ) -> None:
        super().__init__(message)
        self.module = module
        self.extra = extra


class CheckpointFailure(str, enum.Enum):
    """Why a :class:`CheckpointError` was raised (its ``failure`` field)."""

    NOT_FOUND = "not_found"  # no file at the path, or the packaged weights are not installed
    FORMAT = "format"  # not a torch zip / safetensors / ONNX file, or not a checkpoint dict
    CORRUPT = "corrupt"  # a readable container with a broken pickle, tensor or record
    UNSAFE_GLOBAL = "unsafe_global"  # a pickle global off the allow-list (UnsafeCheckpointError)
    WRONG_TASK = "wrong_task"  # a segmentation, pose … model, not a detection model
    UNSUPPORTED = "unsupported"  # an architecture or variant this library does not build
    METADATA = "metadata"  # missing or invalid names, yaml, nc or spotlight metadata
    MISMATCH = "mismatch"  # weights, stride, names or outputs disagree with the architecture
    # over a detect.LoadLimits field (the message names it), refused before the allocation:
    ARCHIVE_LIMIT = "archive_limit"  # zip members: bytes, count, compression ratio, overlap
    PICKLE_LIMIT = "pickle_limit"  # pickle bytes, opcodes, nesting, container lengths
    TENSOR_LIMIT = "tensor_limit"  # tensor dims; views larger than the storage the file holds
    MODEL_LIMIT = "model_limit"  # parameters, layers, repeats, multiples, channels, classes
    METADATA_LIMIT = "metadata_limit"  # safetensors header, JSON size/depth, string lengths


class CheckpointError(SpotlightError):
    """A checkpoint file is missing, corrupt or holds something other than expected.

    Attributes:
        failure: Why, as a :class:`CheckpointFailure` (assert on it, not on the message).
    """

    def __init__(self, message: str, *, failure: CheckpointFailure) -> None:
        super().__init__(message)
        self.failure = failure


class UnsafeCheckpointError(CheckpointError):
    """A pickled checkpoint references a global that is not on the allow-list.

    Its ``failure`` is always :attr:`CheckpointFailure.UNSAFE_GLOBAL`.

    Attributes:
        global_name: The fully qualified ``module.name`` that was refused.
    """

    def __init__(self, message: str, *, global_name: str | None = None) -> None:
        super().__init__(message, failure=CheckpointFailure.UNSAFE_GLOBAL)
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


class RobotFailure(str, enum.Enum):
    """Why a :class:`RobotError` was raised (its ``failure`` field)."""

    SDK = "sdk"  # an SDK call failed (connection, lease, service); the SDK error is the cause
    NO_RESPONSE = "no_response"  # a requested image source sent nothing back
    SOURCE_STATUS = "source_status"  # an image source answered with an error status
    BAD_IMAGE = "bad_image"  # an undecodable payload, an unsupported format, wrong sizes
    UNREGISTERED_DEPTH = "unregistered_depth"  # depth not registered to the colour image
    BAD_SOURCE = "bad_source"  # no pinhole model, focal length or depth scale not positive
    MISSING_FRAME = "missing_frame"  # a transforms snapshot does not connect two frames
    FRAME_CYCLE = "frame_cycle"  # a transforms snapshot's parent edges form a loop
    REFUSED = "refused"  # the robot refused a command (invalid, unsupported, unknown frame …)
    LEASE = "lease"  # the lease is held by another client, revoked or never acquired
    ESTOPPED = "estopped"  # the robot is e-stopped, powered off, faulted or frozen
    NOT_CONFIGURED = "not_configured"  # the adapter's config lacks what the call needs


class RobotError(SpotlightError):
    """The robot (or its connection, lease or SDK) failed.

    Attributes:
        failure: Why, as a :class:`RobotFailure` (assert on it, not on the message); ``None``
            when raised by a robot adapter that does not say.
    """

    def __init__(self, message: str, *, failure: RobotFailure | None = None) -> None:
        super().__init__(message)
        self.failure = failure


class TrainingError(SpotlightError):
    """Training could not go on (e.g. the loss became NaN); the message names the step.

    Attributes:
        epoch: The 1-based epoch it stopped in, when known.
        step: The 1-based batch in that epoch, when the failure was at one step.
        last_checkpoint: The last good checkpoint on disk, or ``None`` if none was written yet.
    """

    def __init__(
        self,
        message: str,
        *,
        epoch: int | None = None,
        step: int | None = None,
        last_checkpoint: Path | None = None,
    ) -> None:
        super().__init__(message)
        self.epoch = epoch
        self.step = step
        self.last_checkpoint = last_checkpoint
