"""The README's main command, end to end: ``spotlight demo`` in the simulated apartment."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from spotlight.cli import main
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
