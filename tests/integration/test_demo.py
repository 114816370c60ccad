"""The README's main command, end to end: ``spotlight demo`` in the simulated apartment."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from spotlight.cli import main
from spotlight.eval._demo import _load_state
from spotlight.scene_graph import SceneGraph


@pytest.mark.slow
def test_demo_operates_switches_learns_wiring_and_opens_a_door(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["switches"] >= 6
    assert summary["switches_operated"] >= summary["switches"] - 1
    assert summary["wiring_scores"]["precision"] >= 0.9
    assert summary["wiring_scores"]["recall"] >= 0.9
    assert summary["door"]["opened"]
    assert summary["door"]["angle_deg"] >= 80
    graph = SceneGraph.from_json(out / "scene_graph.json")
    assert graph.wiring() == {tuple(e) for e in summary["wiring_found"]}
    assert (out / "journal.jsonl").stat().st_size > 0


def _interactions(path: Path) -> list[tuple[str, int, int]]:
    events = [json.loads(line) for line in path.read_text().splitlines()]
    return [(e["switch"], e["primitive"], e["cycle"]) for e in events if e["type"] == "interaction"]


@pytest.mark.slow
def test_demo_rerun_resumes_a_cut_journal_and_ends_with_the_same_wiring(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--quiet"]) == 0
    first = json.loads((out / "summary.json").read_text())
    journal = out / "journal.jsonl"
    full = journal.read_bytes().splitlines(keepends=True)
    # what a kill in the middle of the wiring leaves: the first half, and a torn line
    cut = len(full) // 2
    journal.write_bytes(b"".join(full[:cut]))
    before = _interactions(journal)
    journal.write_bytes(b"".join(full[:cut]) + full[cut][: len(full[cut]) // 3])
    (out / "summary.json").unlink()
    assert main(["demo", "--out", str(out), "--quiet"]) == 0
    second = json.loads((out / "summary.json").read_text())
    assert second["wiring_found"] == first["wiring_found"]
    assert second["switches_operated"] == first["switches_operated"]
    assert second["door"]["opened"]
    assert second["resumed"]["switches_from_checkpoint"] == first["switches"]
    assert second["resumed"]["interactions_replayed"] > 0
    assert len(second["resumed"]["journal_repairs"]) == 1
    keys = _interactions(journal)
    assert len(set(keys)) == len(keys)  # nothing journalled twice
    assert keys[: len(before)] == before  # the journalled ones were replayed, then it went on
    # a finished run resumed again does nothing new; a run of another seed is refused
    assert main(["demo", "--out", str(out), "--quiet"]) == 0
    assert _interactions(journal) == keys
    assert main(["demo", "--out", str(out), "--quiet", "--seed", "1"]) == 2
    assert _load_state(out, seed=0, fresh=True) is None  # --fresh: the earlier run is gone
    assert sorted(p.name for p in out.iterdir()) == []
