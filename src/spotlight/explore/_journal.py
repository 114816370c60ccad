"""The append-only JSON-lines exploration journal and its replay.

One JSON object a line: ``start`` (the plan), then ``observe``, ``interaction`` and ``verdict``
events as they happen, ``restore`` and ``done`` at the end. Every event but ``start`` carries
``counts`` = ``[robot actions, captures, VLM calls]`` so far. A second run with the same
journal replays the recorded interactions (with their verdicts) instead of repeating them.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from spotlight.errors import InvalidInputError
from spotlight.explore._records import JOURNAL_VERSION, InteractionRecord, Verdict

__all__ = ["Journal", "Recorded", "Resume"]

logger = logging.getLogger(__name__)

Event = dict[str, Any]


@dataclass(frozen=True, slots=True)
class Recorded:
    """One journalled interaction and the verdicts that followed it."""

    interaction: Event
    verdicts: tuple[Event, ...]


@dataclass
class Resume:
    """What a journal says was done: interactions to replay (oldest first) and the counters."""

    pending: list[Recorded] = field(default_factory=list)
    n_observations: int = 0
    counts: tuple[int, int, int] = (0, 0, 0)

    def next(self, switch_id: str, j: int) -> Recorded | None:
        """The next recorded interaction, checked against the plan's ``switch_id``/``j``.

        Raises:
            InvalidInputError: If the journal recorded another interaction here.
        """
        if not self.pending:
            return None
        rec = self.pending.pop(0)
        ev = rec.interaction
        if ev["switch"] != switch_id or ev["primitive"] != j:
            raise InvalidInputError(
                f"journal: recorded interaction {ev['id']} ({ev['switch']}#{ev['primitive']}) "
                f"does not match the plan ({switch_id}#{j}); was the graph or strategy changed?",
                argument="journal",
            )
        return rec


class Journal:
    """Append-only JSON lines; each line is flushed and fsynced before the next step.

    Args:
        path: The file (read when it exists), or ``None`` to keep the events in memory only.

    Raises:
        InvalidInputError: If the file holds a line that is not JSON (a truncated last line is
            dropped) or is not a version-``JOURNAL_VERSION`` exploration journal.
    """

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self.events: list[Event] = []
        if path is None or not path.exists():
            return
        lines = path.read_text(encoding="utf-8").splitlines()
        for i, line in enumerate(lines, 1):
            if not line.strip():
                continue
            try:
                ev = json.loads(line)
            except json.JSONDecodeError:
                if i == len(lines):  # a line cut by a crash can only be the last one
                    logger.warning("journal %s: dropping a truncated last line", path)
                    break
                raise InvalidInputError(
                    f"journal: {str(path)!r} line {i} is not JSON", argument="journal"
                ) from None
            self.events.append(ev)
        if self.events and (
            self.events[0].get("type") != "start"
            or self.events[0].get("version") != JOURNAL_VERSION
        ):
            raise InvalidInputError(
                f"journal: {str(path)!r} is not a version-{JOURNAL_VERSION} exploration journal",
                argument="journal",
            )

    def start(
        self, strategy: str, margin: int, switches: Sequence[str], lamps: Sequence[str]
    ) -> None:
        """Write the plan, or check that a resumed journal was written for the same plan.

        Raises:
            InvalidInputError: If the journal was written for other switches, lamps or strategy.
        """
        if not self.events:
            self.append(
                {
                    "type": "start",
                    "version": JOURNAL_VERSION,
                    "strategy": strategy,
                    "margin": margin,
                    "switches": list(switches),
                    "lamps": list(lamps),
                }
            )
            return
        first = self.events[0]
        if (
            first.get("switches") != list(switches)
            or first.get("lamps") != list(lamps)
            or first.get("strategy") != strategy
        ):
            raise InvalidInputError(
                f"journal: {str(self.path)!r} was written for other switches, lamps or strategy",
                argument="journal",
            )

    def resume(self) -> Resume:
        """The interactions recorded so far, the next observation number and the last counts."""
        out = Resume()
        for ev in self.events:
            if ev["type"] == "interaction":
                out.pending.append(Recorded(ev, ()))
            elif ev["type"] == "verdict" and out.pending:
                last = out.pending[-1]
                out.pending[-1] = Recorded(last.interaction, (*last.verdicts, ev))
            elif ev["type"] == "observe":
                out.n_observations = max(out.n_observations, int(ev["id"].split("-")[1]) + 1)
            if "counts" in ev:
                a, c, v = ev["counts"]
                out.counts = (int(a), int(c), int(v))
        return out

    def observe(self, frame_id: str, lamp_id: str, counts: Sequence[int]) -> None:
        """Record an observation of ``lamp_id``."""
        self.append({"type": "observe", "id": frame_id, "lamp": lamp_id, "counts": list(counts)})

    def interaction(self, rec: InteractionRecord, counts: Sequence[int]) -> None:
        """Record an interaction (after its retries)."""
        self.append(
            {
                "type": "interaction",
                "id": rec.id,
                "switch": rec.switch_id,
                "primitive": rec.primitive_index,
                "label": rec.label,
                "status": rec.status.value,
                "reason": rec.reason,
                "attempts": rec.attempts,
                "cycle": rec.cycle,
                "counts": list(counts),
            }
        )

    def verdict(self, v: Verdict, counts: Sequence[int]) -> None:
        """Record a lamp verdict."""
        self.append(
            {
                "type": "verdict",
                "interaction": v.interaction,
                "lamp": v.lamp_id,
                "change": v.change,
                "before": v.before_frame,
                "after": v.after_frame,
                "source": v.source,
                "counts": list(counts),
            }
        )

    def restore(self, switch_id: str, j: int, status: str, counts: Sequence[int]) -> None:
        """Record a press made to put the lamps back."""
        self.append(
            {
                "type": "restore",
                "switch": switch_id,
                "primitive": j,
                "status": status,
                "counts": list(counts),
            }
        )

    def done(self, edges: frozenset[tuple[str, str]], counts: Sequence[int]) -> None:
        """Record the end of the exploration and the edges found."""
        self.append({"type": "done", "edges": sorted(map(list, edges)), "counts": list(counts)})

    def append(self, event: Event) -> None:
        """Append one event (and write it through to the file)."""
        self.events.append(event)
        if self.path is None:
            return
        with self.path.open("a", encoding="utf-8") as fh:
            fh.write(json.dumps(event) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
