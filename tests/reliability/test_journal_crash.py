"""SIGKILL an exploration at fixed points (and tear its journal), resume, compare: deterministic.

The child (``_crash_child.py``) explores the toy world with a journal whose events carry the
world's state and kills itself right after a press or a capture, before the journal hears of
it: the worst moment. Each resume restores the world from the journal's last snapshot, so the
press the journal never saw is undone with the process, and done once more by the resume.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

HERE = Path(__file__).resolve().parent
CHILD = HERE / "_crash_child.py"


def _child(journal: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    paths = [str(HERE.parent / "explore"), env.get("PYTHONPATH", "")]
    env["PYTHONPATH"] = os.pathsep.join(p for p in paths if p)
    return subprocess.run(
        [sys.executable, str(CHILD), str(journal), "--strategy", "single", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=False,
    )


def _events(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def _interactions(events: list[dict[str, Any]]) -> list[tuple[str, int, int, str, str]]:
    return [
        (e["id"], e["switch"], e["primitive"], e["cycle"], e["status"])
        for e in events
        if e["type"] == "interaction"
    ]


@pytest.mark.slow
def test_three_sigkills_and_a_torn_tail_end_like_an_uninterrupted_run(tmp_path: Path) -> None:
    ref_path = tmp_path / "reference.jsonl"
    ref = _child(ref_path)
    assert ref.returncode == 0, ref.stderr
    expected = json.loads(ref.stdout)
    assert expected["restored"]  # the lamps were put back: restore presses are part of the run
    n_presses = expected["presses"]

    path = tmp_path / "killed.jsonl"
    # 1. right after the 2nd press of the exploration, before it is journalled
    assert _child(path, "--press-rel", "2").returncode == -9
    # 2. right after a capture of the resumed run (mid-observation)
    assert _child(path, "--capture-rel", "5").returncode == -9
    # 3. a crash mid-write leaves half a line; then a kill at the very last press (a restore)
    whole = path.read_bytes()
    last = whole.rstrip(b"\n").rsplit(b"\n", 1)[-1]
    path.write_bytes(whole + last[: len(last) // 2])
    third = _child(path, "--press-abs", str(n_presses))
    assert third.returncode == -9
    assert "truncated a torn last line" in third.stderr
    # 4. the last resume finishes
    final = _child(path)
    assert final.returncode == 0, final.stderr
    got = json.loads(final.stdout)

    assert got["edges"] == expected["edges"]
    assert got["lamps"] == expected["lamps"]  # the world ends as the uninterrupted one did
    assert got["presses"] == n_presses  # no press executed twice, none lost
    events, ref_events = _events(path), _events(ref_path)  # every line parses: no torn line
    assert _interactions(events) == _interactions(ref_events)
    keys = [(s, j, c) for _, s, j, c, _ in _interactions(events)]
    assert len(set(keys)) == len(keys)
    restores = [(e["switch"], e["primitive"]) for e in events if e["type"] == "restore"]
    assert restores == [(e["switch"], e["primitive"]) for e in ref_events if e["type"] == "restore"]
    assert next(e for e in events if e["type"] == "repair")["dropped_bytes"] == len(last) // 2
    assert [e["edges"] for e in events if e["type"] == "done"] == [expected["edges"]]
