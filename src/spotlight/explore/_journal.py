"""The append-only JSON-lines exploration journal and its replay.

One JSON object a line: ``start`` (the plan), then ``observe``, ``interaction`` and ``verdict``
events as they happen, ``restore`` and ``done`` at the end. Every event but ``start`` carries
``counts`` = ``[robot actions, captures, VLM calls]`` so far. A second run with the same
journal replays the recorded interactions (with their verdicts) instead of repeating them.

Crash safety: each event is one ``write`` of one line, fsynced before the next step. A process
killed mid-write leaves at most a torn last line; opening the journal truncates it on disk (a
warning, :attr:`Journal.repairs` and a ``repair`` event say so) before anything is appended, so
the next append starts on a clean line. With ``state=``, each event also carries a snapshot of
the caller's world (e.g. the simulator's lamps and switches) taken when it was written, so the
world and the journal are saved by the same write and a resumed run can restore the world as the
last event saw it (:attr:`Journal.last_state`).
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from spotlight.errors import InvalidInputError
from spotlight.explore._records import JOURNAL_VERSION, InteractionRecord, Verdict

__all__ = ["Journal", "Recorded", "Repair", "Resume"]

logger = logging.getLogger(__name__)

Event = dict[str, Any]


@dataclass(frozen=True, slots=True)
class Repair:
    """A torn tail cut off a journal when it was opened.

    Attributes:
        offset: Byte offset where the file now ends (the end of the last whole line).
        dropped_bytes: Bytes removed.
        preview: The first bytes removed (``repr`` of up to 80 bytes), for the log.
    """

    offset: int
    dropped_bytes: int
    preview: str

    def as_event(self) -> Event:
        """The ``repair`` event written to the journal."""
        return {
            "type": "repair",
            "offset": self.offset,
            "dropped_bytes": self.dropped_bytes,
            "preview": self.preview,
        }


def _parse_line(raw: bytes) -> Event | None:
    """One journal line as an event, or ``None`` if it is not a JSON object."""
    try:
        ev = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return None
    return ev if isinstance(ev, dict) and isinstance(ev.get("type"), str) else None


def _read_events(data: bytes, name: str) -> tuple[list[Event], int]:
    """The events of a journal file's bytes and the length of its sound part.

    Only the last non-blank line may be torn (a crash can cut only the line being written): it
    is left out, and the sound part stops where it begins. A whole last event that merely lacks
    its newline is kept.

    Raises:
        InvalidInputError: If a line before the last one is not a JSON event.
    """
    lines = data.split(b"\n")
    last = max((i for i, raw in enumerate(lines) if raw.strip()), default=-1)
    events: list[Event] = []
    pos = 0
    for i, raw in enumerate(lines[: last + 1]):
        if raw.strip():
            ev = _parse_line(raw)
            if ev is None:
                if i == last:
                    return events, pos
                raise InvalidInputError(
                    f"journal: {name!r} line {i + 1} is not JSON", argument="journal"
                )
            events.append(ev)
        pos = min(pos + len(raw) + 1, len(data))
    return events, len(data)


@dataclass(frozen=True, slots=True)
class Recorded:
    """One journalled interaction and the verdicts that followed it."""

    interaction: Event
    verdicts: tuple[Event, ...]


@dataclass
class Resume:
    """What a journal says was done: interactions to replay, restoring presses made, the counters.

    ``pending`` and ``restores`` are oldest first.
    """

    pending: list[Recorded] = field(default_factory=list)
    n_observations: int = 0
    counts: tuple[int, int, int] = (0, 0, 0)
    restores: list[Event] = field(default_factory=list)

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
        state: Called at every append; its JSON-ready mapping is saved in the event as
            ``"state"`` (the world as it was when the event happened). ``None``: no snapshots.

    Attributes:
        repairs: The torn tail cut off when the file was opened (empty when it was sound).

    Raises:
        InvalidInputError: If the file holds a line that is not JSON (a torn last line is
            truncated instead) or is not a version-``JOURNAL_VERSION`` exploration journal.
    """

    def __init__(
        self, path: Path | None, *, state: Callable[[], Mapping[str, Any]] | None = None
    ) -> None:
        self.path = path
        self.state = state
        self.events: list[Event] = []
        self.repairs: list[Repair] = []
        if path is None or not path.exists():
            return
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise InvalidInputError(
                f"journal: cannot read {str(path)!r}: {exc}", argument="journal"
            ) from exc
        self.events, good = _read_events(data, str(path))
        if self.events and (
            self.events[0].get("type") != "start"
            or self.events[0].get("version") != JOURNAL_VERSION
        ):
            raise InvalidInputError(
                f"journal: {str(path)!r} is not a version-{JOURNAL_VERSION} exploration journal",
                argument="journal",
            )
        if good < len(data):
            self._repair(data, good)
        elif data and not data.endswith(b"\n"):
            with path.open("ab") as fh:  # a whole last event without its newline: complete it
                fh.write(b"\n")
                fh.flush()
                os.fsync(fh.fileno())

    def _repair(self, data: bytes, good: int) -> None:
        """Cut the torn tail at ``good`` (on disk, fsynced) and record that it was cut."""
        assert self.path is not None
        tail = data[good:]
        repair = Repair(good, len(tail), repr(tail[:80]))
        with self.path.open("r+b") as fh:
            fh.truncate(good)
            fh.flush()
            os.fsync(fh.fileno())
        logger.warning(
            "journal %s: truncated a torn last line (%d bytes at offset %d: %s)",
            self.path,
            repair.dropped_bytes,
            repair.offset,
            repair.preview,
        )
        self.repairs.append(repair)
        if self.events:  # an empty journal gets its start event first; the warning says enough
            self._write(repair.as_event())  # no snapshot: the world has not been restored yet

    @property
    def last_state(self) -> Mapping[str, Any] | None:
        """The world snapshot of the newest event that carries one (``None``: no snapshot)."""
        for ev in reversed(self.events):
            st = ev.get("state")
            if isinstance(st, Mapping):
                return st
        return None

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
            elif ev["type"] == "restore":
                out.restores.append(ev)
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
        """Record the end of the exploration and the edges found (once: a replay adds nothing)."""
        ev = {"type": "done", "edges": sorted(map(list, edges)), "counts": list(counts)}
        last = self.events[-1] if self.events else {}
        if {k: last.get(k) for k in ev} == ev:
            return
        self.append(ev)

    def append(self, event: Event) -> None:
        """Append one event (and write it through to the file: one write, then fsync).

        A write that fails (a full disk) is cut back off the file before the error propagates,
        so the file never keeps a partial line from this process.
        """
        if self.state is not None:
            event = {**event, "state": dict(self.state())}
        self._write(event)

    def _write(self, event: Event) -> None:
        line = (json.dumps(event, allow_nan=False) + "\n").encode("utf-8")
        self.events.append(event)
        if self.path is None:
            return
        created = not self.path.exists()
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            start = os.fstat(fd).st_size
            try:
                view = memoryview(line)
                while view:
                    view = view[os.write(fd, view) :]
                os.fsync(fd)
            except BaseException:
                os.ftruncate(fd, start)
                self.events.pop()
                raise
        finally:
            os.close(fd)
        if created:
            _fsync_dir(self.path.parent)


def _fsync_dir(folder: Path) -> None:
    """Make a new file's name durable (a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
