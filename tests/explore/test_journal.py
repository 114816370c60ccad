"""The append-only journal and its replay."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from spotlight.errors import InvalidInputError
from spotlight.explore._journal import Journal
from spotlight.explore._records import JOURNAL_VERSION, InteractionRecord, Verdict
from spotlight.robot import OutcomeStatus


def _write_run(path: Path) -> None:
    jr = Journal(path)
    jr.start("single", 3, ["s0"], ["l0"])
    jr.observe("obs-0000", "l0", [2, 1, 0])
    rec = InteractionRecord("op-0000", "s0", 0, "b0", OutcomeStatus.SUCCESS, "", 1, 0)
    jr.interaction(rec, [5, 1, 0])
    jr.observe("obs-0001", "l0", [7, 2, 0])
    jr.verdict(Verdict("op-0000", "s0", 0, "l0", "off_to_on", "obs-0000", "obs-0001"), [7, 2, 1])


def test_journal_round_trip_and_resume(tmp_path: Path) -> None:
    path = tmp_path / "j.jsonl"
    _write_run(path)
    events = [json.loads(line) for line in path.read_text().splitlines()]
    assert [e["type"] for e in events] == ["start", "observe", "interaction", "observe", "verdict"]
    assert events[0]["version"] == JOURNAL_VERSION
    jr = Journal(path)
    jr.start("single", 3, ["s0"], ["l0"])  # the same plan: accepted, nothing written
    assert len(path.read_text().splitlines()) == 5
    resume = jr.resume()
    assert resume.n_observations == 2
    assert resume.counts == (7, 2, 1)
    rec = resume.next("s0", 0)
    assert rec is not None
    assert rec.interaction["id"] == "op-0000"
    assert [v["change"] for v in rec.verdicts] == ["off_to_on"]
    assert resume.next("s0", 0) is None


def test_journal_refuses_another_plan_and_bad_files(tmp_path: Path) -> None:
    path = tmp_path / "j.jsonl"
    _write_run(path)
    with pytest.raises(InvalidInputError, match="journal") as exc:
        Journal(path).start("verify", 3, ["s0"], ["l0"])
    assert exc.value.argument == "journal"
    with pytest.raises(InvalidInputError, match="does not match the plan"):
        Journal(path).resume().next("s1", 0)
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"type": "something"}\n')
    with pytest.raises(InvalidInputError, match="journal"):
        Journal(bad)
    broken = tmp_path / "broken.jsonl"
    broken.write_text(path.read_text().replace('"observe"', '"observe', 1))
    with pytest.raises(InvalidInputError, match="line 2 is not JSON"):
        Journal(broken)


def _lines(path: Path) -> list[dict[str, object]]:
    return [json.loads(line) for line in path.read_bytes().decode().splitlines()]


@pytest.mark.parametrize(
    "tail",
    [
        b'{"type": "obs',  # half a line: the write was cut
        b'{"type": "observe", "id": "obs-0002", "lamp": "l0", "cou',
        b"\x00\x00\x00\x00\x00\x00",  # the size grew, the data never came
        b"\xff\xfe garbage",  # not UTF-8
        b"garbage\n\n  \n",  # trailing garbage with newlines
        b'{"type": "verdict"} trailing',  # a whole object followed by junk
        b"[1, 2]\n",  # JSON, but not an event
    ],
    ids=["half", "mid-field", "zeros", "not-utf8", "garbage-lines", "junk-after", "not-event"],
)
def test_torn_tail_is_truncated_reported_and_appends_start_clean(
    tmp_path: Path, tail: bytes, caplog: pytest.LogCaptureFixture
) -> None:
    path = tmp_path / "j.jsonl"
    _write_run(path)
    sound = path.read_bytes()
    path.write_bytes(sound + tail)
    jr = Journal(path)
    assert [e["type"] for e in jr.events][:5] == [
        "start",
        "observe",
        "interaction",
        "observe",
        "verdict",
    ]
    assert len(jr.repairs) == 1
    assert jr.repairs[0].offset == len(sound)
    assert jr.repairs[0].dropped_bytes == len(tail)
    assert "torn last line" in caplog.text
    # on disk: the sound part, then the repair event on its own line; nothing of the tail
    data = path.read_bytes()
    assert data.startswith(sound)
    rest = data[len(sound) :]
    assert rest.count(b"\n") == 1
    assert rest.endswith(b"\n")
    assert _lines(path)[-1]["type"] == "repair"
    assert _lines(path)[-1]["dropped_bytes"] == len(tail)
    # the next append starts on a clean line, and the resume after that works
    jr.observe("obs-0002", "l0", [9, 3, 1])
    again = Journal(path)
    assert again.repairs == []
    assert [e["type"] for e in again.events] == [
        "start", "observe", "interaction", "observe", "verdict", "repair", "observe",
    ]  # fmt: skip
    resume = again.resume()
    assert resume.n_observations == 3
    assert resume.counts == (9, 3, 1)
    assert resume.next("s0", 0) is not None


def test_whole_last_event_without_newline_is_kept(tmp_path: Path) -> None:
    path = tmp_path / "j.jsonl"
    _write_run(path)
    path.write_bytes(path.read_bytes().rstrip(b"\n"))
    jr = Journal(path)
    assert jr.repairs == []
    assert len(jr.events) == 5
    assert path.read_bytes().endswith(b"}\n")
    jr.observe("obs-0002", "l0", [9, 3, 1])
    assert len(Journal(path).events) == 6


def test_torn_first_line_leaves_an_empty_journal(tmp_path: Path) -> None:
    path = tmp_path / "j.jsonl"
    path.write_bytes(b'{"type": "start", "vers')
    jr = Journal(path)
    assert jr.events == []
    assert len(jr.repairs) == 1
    assert path.read_bytes() == b""
    jr.start("single", 3, ["s0"], ["l0"])
    assert [e["type"] for e in Journal(path).events] == ["start"]


def test_garbage_before_the_last_line_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "j.jsonl"
    _write_run(path)
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join([*lines[:2], b"garbage\n", *lines[2:]]))
    with pytest.raises(InvalidInputError, match="line 3 is not JSON"):
        Journal(path)
    assert b"garbage" in path.read_bytes()  # a corrupt journal is not "repaired"


def test_state_snapshots_ride_with_every_event(tmp_path: Path) -> None:
    path = tmp_path / "j.jsonl"
    world = {"lamp": False}
    jr = Journal(path, state=lambda: {"lamp": world["lamp"]})
    jr.start("single", 3, ["s0"], ["l0"])
    world["lamp"] = True
    jr.observe("obs-0000", "l0", [1, 1, 0])
    assert [e["state"] for e in _lines(path)] == [{"lamp": False}, {"lamp": True}]
    path.write_bytes(path.read_bytes() + b'{"type": "interaction", "state": {"lamp": fa')
    again = Journal(path, state=lambda: {"lamp": "not restored yet"})
    assert again.last_state == {"lamp": True}  # the repair event carries no snapshot
    assert "state" not in again.events[-1]
    assert Journal(None).last_state is None


def test_in_memory_journal_writes_nothing(tmp_path: Path) -> None:
    jr = Journal(None)
    jr.start("verify", 3, [], ["l0"])
    jr.done(frozenset({("s0", "l0")}), [1, 2, 3])
    assert jr.events[-1] == {"type": "done", "edges": [["s0", "l0"]], "counts": [1, 2, 3]}
    assert list(tmp_path.iterdir()) == []
