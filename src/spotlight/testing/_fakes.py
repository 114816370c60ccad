"""Test doubles for code built on :class:`~spotlight.robot.Robot` and ``VLMClient``.

A robot that replays frames and outcomes, a VLM that replays answers; both record every call.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from spotlight._typing import ImageU8
from spotlight.errors import InvalidInputError, VLMError
from spotlight.geometry import Transform
from spotlight.robot import InteractionOutcome, OutcomeStatus, SE2Pose
from spotlight.types import ElementPose, MotionPrimitive, RGBDFrame

__all__ = ["FakeRobot", "RobotCall", "ScriptedVLM", "VLMCall"]

FrameSource = Callable[[str], RGBDFrame]
OutcomeSource = Callable[["RobotCall"], InteractionOutcome]


@dataclass(frozen=True, slots=True)
class RobotCall:
    """One call on a :class:`FakeRobot`: the verb and its arguments."""

    verb: str
    args: Mapping[str, Any]


@dataclass(frozen=True, slots=True)
class VLMCall:
    """One call on a :class:`ScriptedVLM`: the prompt, the images and the schema it asked for."""

    prompt: str
    images: tuple[ImageU8, ...]
    schema: Mapping[str, Any] | None


def _success(_: RobotCall) -> InteractionOutcome:
    return InteractionOutcome(OutcomeStatus.SUCCESS)


class FakeRobot:
    """A :class:`~spotlight.robot.Robot` without a world: frames and outcomes come from you.

    Args:
        frames: What :meth:`capture` returns: one frame for every capture, a sequence replayed in
            order (the last one repeats), or a function of the camera name.
        outcomes: What every motion returns: a function of the :class:`RobotCall` (default:
            success for everything), or a sequence replayed in order (the last one repeats).

    Every call is appended to :attr:`calls`; :meth:`calls_to` filters them by verb.

    Examples:
        >>> from spotlight.testing import rgbd_frame
        >>> robot = FakeRobot(frames=rgbd_frame(depth="ideal")[0])
        >>> robot.stow().ok, [c.verb for c in robot.calls]
        (True, ['stow'])
    """

    def __init__(
        self,
        frames: RGBDFrame | Sequence[RGBDFrame] | FrameSource | None = None,
        outcomes: OutcomeSource | Sequence[InteractionOutcome] | None = None,
    ) -> None:
        self._frames = _frame_source(frames)
        self._outcomes = _outcome_source(outcomes)
        self.calls: list[RobotCall] = []

    def calls_to(self, verb: str) -> list[RobotCall]:
        """The recorded calls of one verb (``"capture"``, ``"execute"``, …), in order."""
        return [c for c in self.calls if c.verb == verb]

    def capture(self, camera: str) -> RGBDFrame:
        """The next scripted frame for ``camera``."""
        self.calls.append(RobotCall("capture", {"camera": camera}))
        return self._frames(camera)

    def move_base(self, pose: SE2Pose, *, timeout_s: float = 30.0) -> InteractionOutcome:
        """Record the goal; return the scripted outcome."""
        return self._act("move_base", pose=pose, timeout_s=timeout_s)

    def move_camera(
        self, T_world_camera: Transform, *, timeout_s: float = 10.0
    ) -> InteractionOutcome:
        """Record the camera goal; return the scripted outcome."""
        return self._act("move_camera", T_world_camera=T_world_camera, timeout_s=timeout_s)

    def execute(
        self, primitive: MotionPrimitive, *, at: ElementPose, timeout_s: float = 15.0
    ) -> InteractionOutcome:
        """Record the primitive and the element pose; return the scripted outcome."""
        return self._act("execute", primitive=primitive, at=at, timeout_s=timeout_s)

    def stow(self) -> InteractionOutcome:
        """Record the stow; return the scripted outcome."""
        return self._act("stow")

    def follow_trajectory(
        self, waypoints: Sequence[Transform], *, timeout_s: float = 30.0
    ) -> InteractionOutcome:
        """Record the gripper waypoints (the ``SupportsTrajectory`` capability)."""
        return self._act("follow_trajectory", waypoints=tuple(waypoints), timeout_s=timeout_s)

    def _act(self, verb: str, **args: Any) -> InteractionOutcome:
        call = RobotCall(verb, args)
        self.calls.append(call)
        return self._outcomes(call)


def _replay(script: Iterable[Any], name: str, kind: type) -> Callable[[], Any]:
    """Each call returns the next of ``script``'s items (all ``kind``); the last one repeats."""
    items = list(script)
    if not items:
        raise InvalidInputError(f"{name}: expected at least one item", argument=name)
    if not all(isinstance(item, kind) for item in items):
        raise InvalidInputError(f"{name}: expected {kind.__name__} items", argument=name)
    state = {"i": 0}

    def next_item() -> Any:
        item = items[min(state["i"], len(items) - 1)]
        state["i"] += 1
        return item

    return next_item


def _frame_source(frames: RGBDFrame | Sequence[RGBDFrame] | FrameSource | None) -> FrameSource:
    if frames is None:

        def no_frames(camera: str) -> RGBDFrame:
            raise InvalidInputError(
                "frames: this FakeRobot was made without frames, so capture() has none to give",
                argument="frames",
            )

        return no_frames
    if isinstance(frames, RGBDFrame):
        return lambda camera: frames
    if callable(frames):
        return frames
    next_frame = _replay(frames, "frames", RGBDFrame)
    return lambda camera: next_frame()


def _outcome_source(
    outcomes: OutcomeSource | Sequence[InteractionOutcome] | None,
) -> OutcomeSource:
    if outcomes is None:
        return _success
    if callable(outcomes):
        return outcomes
    next_outcome = _replay(outcomes, "outcomes", InteractionOutcome)
    return lambda call: next_outcome()


Answer = str | BaseException | Callable[[str, Sequence[ImageU8]], str]


class ScriptedVLM:
    """A ``VLMClient`` that answers from a script and records every request (thread-safe).

    Args:
        answers: The answers in order: texts, exceptions to raise (a ``VLMTimeoutError`` on the
            second call, say), or functions of ``(prompt, images)`` returning a text.
        repeat_last: After the script ends, repeat its last answer (default: raise).
        model: The model name a cache or a log sees (``client.model``).

    A request after the script ends raises :class:`~spotlight.errors.VLMError`, so a test
    notices a script that is too short.

    Examples:
        >>> vlm = ScriptedVLM(["yes"])
        >>> vlm.complete("Did the lamp turn on?", []), len(vlm.calls)
        ('yes', 1)
    """

    def __init__(
        self, answers: Iterable[Answer], *, repeat_last: bool = False, model: str = "scripted"
    ) -> None:
        self.answers: list[Answer] = list(answers)
        if not self.answers or not all(
            isinstance(a, (str, BaseException)) or callable(a) for a in self.answers
        ):
            raise InvalidInputError(
                "answers: expected a non-empty sequence of texts, exceptions or callables",
                argument="answers",
            )
        self.repeat_last = repeat_last
        self.model = model
        self.calls: list[VLMCall] = []
        self._lock = threading.Lock()

    def complete(
        self, prompt: str, images: Sequence[ImageU8], *, schema: Mapping[str, Any] | None = None
    ) -> str:
        """The next scripted answer to ``prompt`` about ``images``."""
        with self._lock:
            self.calls.append(VLMCall(prompt, tuple(images), schema))
            i = len(self.calls) - 1
        if i >= len(self.answers) and not self.repeat_last:
            raise VLMError(
                f"ScriptedVLM: request {i + 1} but the script has {len(self.answers)} answers"
            )
        answer = self.answers[min(i, len(self.answers) - 1)]
        if isinstance(answer, BaseException):
            raise answer
        return answer if isinstance(answer, str) else answer(prompt, images)
