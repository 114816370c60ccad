"""Exploration records: lamp views, interactions, verdicts and the report."""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from spotlight.geometry import Transform
from spotlight.robot import InteractionOutcome, OutcomeStatus, Robot, SE2Pose
from spotlight.scene_graph import SceneNode
from spotlight.types import MotionPrimitive

__all__ = [
    "JOURNAL_VERSION",
    "InteractionRecord",
    "LampView",
    "OperateFn",
    "Strategy",
    "Verdict",
    "WiringReport",
    "wiring_scores",
]

logger = logging.getLogger(__name__)

Strategy = Literal["single", "verify"]
#: ``operate(robot, switch, primitive) -> outcome``: perform one primitive of a switch.
OperateFn = Callable[[Robot, SceneNode, MotionPrimitive], InteractionOutcome]
JOURNAL_VERSION = 1


@dataclass(frozen=True, slots=True)
class LampView:
    """Where the robot stands and looks to observe one lamp.

    Args:
        lamp_id: The lamp node id.
        base: Base pose to drive to first, or ``None`` to stay.
        T_world_camera: Hand-camera pose looking at the lamp (OpenCV camera frame).
    """

    lamp_id: str
    base: SE2Pose | None
    T_world_camera: Transform


@dataclass(frozen=True, slots=True)
class InteractionRecord:
    """One operation of one primitive of a switch (possibly after retries)."""

    id: str
    switch_id: str
    primitive_index: int
    label: str
    status: OutcomeStatus
    reason: str
    attempts: int
    cycle: int
    resumed: bool = False

    @property
    def ok(self) -> bool:
        """Whether the operation succeeded."""
        return self.status is OutcomeStatus.SUCCESS


@dataclass(frozen=True, slots=True)
class Verdict:
    """The VLM's answer for one lamp after one interaction."""

    interaction: str
    switch_id: str
    primitive_index: int
    lamp_id: str
    change: str
    before_frame: str
    after_frame: str
    source: str = "vlm"  # "vlm", or "photometric" when the pre-check found no change


@dataclass(frozen=True)
class WiringReport:
    """What :func:`discover_wiring` found and what it cost.

    Attributes:
        edges: Discovered ``(switch_id, lamp_id)`` pairs (the form of ``world.wiring``).
        strategy: ``"single"`` or ``"verify"``.
        robot_actions: Robot motion commands issued (``move_base``, ``move_camera``, ``execute``,
            ``stow``), this run plus the journal's earlier runs.
        captures: Camera captures.
        vlm_calls: VLM requests (re-asks included).
        interactions: Every interaction, in order (those replayed from the journal are marked
            ``resumed``).
        verdicts: Every lamp verdict, in order.
        failed: Interactions that failed after all attempts (skipped).
        skipped_switches: Switches that could not be explored (no primitives or no pose).
        lamp_states: Final believed lamp states (``"on"``/``"off"``/``None`` when unknown).
        initial_lamp_states: Lamp states inferred for the start of the exploration.
        restored: Whether the lamps were put back to their initial states.
    """

    edges: frozenset[tuple[str, str]]
    strategy: str
    robot_actions: int
    captures: int
    vlm_calls: int
    interactions: tuple[InteractionRecord, ...]
    verdicts: tuple[Verdict, ...]
    failed: tuple[InteractionRecord, ...]
    skipped_switches: tuple[str, ...]
    lamp_states: Mapping[str, str | None]
    initial_lamp_states: Mapping[str, str | None]
    restored: bool = False
    timeline: tuple[dict[str, Any], ...] = field(default=(), repr=False)

    def scores(self, truth: set[tuple[str, str]] | frozenset[tuple[str, str]]) -> dict[str, float]:
        """Precision, recall and F1 of :attr:`edges` against ``truth`` (see :func:`wiring_scores`)."""
        return wiring_scores(self.edges, truth)


def wiring_scores(
    found: set[tuple[str, str]] | frozenset[tuple[str, str]],
    truth: set[tuple[str, str]] | frozenset[tuple[str, str]],
) -> dict[str, float]:
    """``{"precision", "recall", "f1", "tp", "fp", "fn"}`` of ``found`` edges vs ``truth``.

    Precision of an empty ``found`` is 1 and recall of an empty ``truth`` is 1.
    """
    f, t = set(found), set(truth)
    tp = len(f & t)
    p = tp / len(f) if f else 1.0
    r = tp / len(t) if t else 1.0
    f1 = 2 * p * r / (p + r) if p + r > 0 else 0.0
    return {"precision": p, "recall": r, "f1": f1, "tp": tp, "fp": len(f - t), "fn": len(t - f)}
