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


def test_truncated_last_line_is_dropped(tmp_path: Path) -> None:
    path = tmp_path / "j.jsonl"
    _write_run(path)
    path.write_text(path.read_text() + '{"type": "obs')
    assert len(Journal(path).events) == 5


def test_in_memory_journal_writes_nothing(tmp_path: Path) -> None:
    jr = Journal(None)
    jr.start("verify", 3, [], ["l0"])
    jr.done(frozenset({("s0", "l0")}), [1, 2, 3])
    assert jr.events[-1] == {"type": "done", "edges": [["s0", "l0"]], "counts": [1, 2, 3]}
    assert list(tmp_path.iterdir()) == []
