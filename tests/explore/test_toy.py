from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from spotlight.affordance import state_change_prompt
from spotlight.errors import InvalidInputError, RobotError, VLMTimeoutError
from spotlight.explore import WiringConfig, discover_wiring
from spotlight.explore._records import wiring_scores

from ._toy import ToyRobot, ToyVLM, ToyWorld

LAMPS = ["l0", "l1", "l2", "l3"]


def _cfg(**fields: object) -> WiringConfig:
    return WiringConfig(progress=False, **fields)  # type: ignore[arg-type]


def _world() -> ToyWorld:
    # s0: two buttons on two lamps; s1 two-way with s0's first lamp; s2 one press -> two lamps; s3 nothing
    return ToyWorld(
        {"s0": [{"l0"}, {"l1"}], "s1": [{"l0"}], "s2": [{"l2", "l3"}], "s3": [set()]}, LAMPS
    )


@pytest.mark.parametrize("strategy", ["single", "verify"])
def test_exact_with_perfect_vlm(strategy: str) -> None:
    world = _world()
    g = world.graph()
    report = discover_wiring(ToyRobot(world), g, ToyVLM(), _cfg(strategy=strategy))  # type: ignore[arg-type]
    assert report.edges == world.wiring
    assert g.wiring() == world.wiring
    assert report.scores(world.wiring)["f1"] == 1.0
    assert report.vlm_calls > 0
    assert report.robot_actions > 0
    rel = g.relation("s2", "l3", "controls")
    assert rel is not None
    assert rel.evidence[0].verdict == "off_to_on"
    assert [n.id for n in g.switches_controlling("l0")] == ["s0", "s1"]
    # l0 toggled by s0 and s1 under single: off->on->off
    assert report.lamp_states["l2"] == g.node("l2").state


def test_single_uses_fewer_calls_than_verify() -> None:
    r1 = discover_wiring(ToyRobot(w := _world()), w.graph(), ToyVLM(), _cfg(strategy="single"))  # type: ignore[arg-type]
    r2 = discover_wiring(ToyRobot(w := _world()), w.graph(), ToyVLM(), _cfg(strategy="verify"))  # type: ignore[arg-type]
    # single: one verdict per (primitive, lamp), except lamps already known to hang on the switch
    # (s0's second button is not asked about l0 again)
    assert len(r1.verdicts) == 5 * 4 - 1
    # the photometric pre-check settles the unchanged lamps without a VLM call
    assert r1.vlm_calls == sum(v.source == "vlm" for v in r1.verdicts) < len(r1.verdicts)
    assert r2.vlm_calls > r1.vlm_calls
    r0 = discover_wiring(
        ToyRobot(w := _world()),
        w.graph(),
        ToyVLM(),
        _cfg(strategy="single", precheck_threshold=None),
    )  # type: ignore[arg-type]
    assert r0.vlm_calls == 5 * 4 - 1
    assert r0.edges == r1.edges == w.wiring


def test_verify_beats_single_with_noisy_vlm() -> None:
    single, verify = [], []
    for seed in range(6):
        w = _world()
        single.append(
            discover_wiring(
                ToyRobot(w), w.graph(), ToyVLM(0.2, seed), _cfg(strategy="single")
            ).scores(w.wiring)
        )  # type: ignore[arg-type]
        w = _world()
        verify.append(
            discover_wiring(
                ToyRobot(w), w.graph(), ToyVLM(0.2, seed), _cfg(strategy="verify")
            ).scores(w.wiring)
        )  # type: ignore[arg-type]
    f1_single = sum(s["f1"] for s in single) / len(single)
    f1_verify = sum(s["f1"] for s in verify) / len(verify)
    assert f1_verify > f1_single
    assert f1_verify >= 0.95


def test_failed_operation_is_retried_then_recorded() -> None:
    w = _world()
    robot = ToyRobot(w, fail=[0])
    report = discover_wiring(robot, w.graph(), ToyVLM(), _cfg(strategy="single"))  # type: ignore[arg-type]
    assert report.edges == w.wiring
    assert report.interactions[0].attempts == 2
    assert report.failed == ()
    w = _world()
    robot = ToyRobot(w, fail=[0, 1])  # both attempts fail: skipped
    report = discover_wiring(robot, w.graph(), ToyVLM(), _cfg(strategy="single", max_attempts=2))  # type: ignore[arg-type]
    assert len(report.failed) == 1
    assert report.failed[0].switch_id == "s0"
    assert report.failed[0].status.value == "contact_lost"
    assert report.edges == w.wiring - {("s0", "l0")}  # the skipped button's lamp is not learned


def test_crash_then_resume_from_journal(tmp_path: Path) -> None:
    journal = tmp_path / "explore.jsonl"
    w = _world()
    g = w.graph()
    robot = ToyRobot(w, crash_at=3)
    with pytest.raises(RobotError):
        discover_wiring(robot, g, ToyVLM(), _cfg(strategy="single"), journal=journal)  # type: ignore[arg-type]
    events = [json.loads(line) for line in journal.read_text().splitlines()]
    done_before = [e for e in events if e["type"] == "interaction"]
    assert len(done_before) == 3
    assert any(e["type"] == "verdict" for e in events)
    robot2 = ToyRobot(w)  # same physical world, a working robot
    report = discover_wiring(robot2, g, ToyVLM(), _cfg(strategy="single"), journal=journal)  # type: ignore[arg-type]
    assert report.edges == w.wiring
    assert robot2.executed == 5 - 3  # nothing repeated
    assert sum(r.resumed for r in report.interactions) == 3
    # the counts include the first run's work
    first_calls = [e for e in events if "counts" in e][-1]["counts"][2]
    assert report.vlm_calls >= first_calls


def test_journal_for_another_plan_is_refused(tmp_path: Path) -> None:
    journal = tmp_path / "j.jsonl"
    w = _world()
    discover_wiring(ToyRobot(w), w.graph(), ToyVLM(), _cfg(strategy="single"), journal=journal)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="journal"):
        discover_wiring(ToyRobot(w), w.graph(), ToyVLM(), _cfg(strategy="verify"), journal=journal)  # type: ignore[arg-type]
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"type": "something"}\n')
    with pytest.raises(InvalidInputError, match="journal"):
        discover_wiring(ToyRobot(w), w.graph(), ToyVLM(), _cfg(), journal=bad)  # type: ignore[arg-type]


def test_restore_lamps() -> None:
    w = _world()
    initial = dict(w.state)
    report = discover_wiring(
        ToyRobot(w), w.graph(), ToyVLM(), _cfg(strategy="verify", restore_lamps=True)
    )  # type: ignore[arg-type]
    assert report.restored
    assert w.state == initial
    assert dict(report.lamp_states) == {k: ("on" if v else "off") for k, v in initial.items()}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lamp_ids": ["s0"]}, "lamp_ids"),
        ({"switch_ids": ["l0"]}, "switch_ids"),
        ({"config": {"strategy": "single"}}, "config"),
    ],
    ids=["lamp-ids", "switch-ids", "config-not-a-WiringConfig"],
)
def test_bad_arguments(kwargs: dict[str, object], match: str) -> None:
    w = _world()
    kwargs.setdefault("config", _cfg())
    with pytest.raises(InvalidInputError, match=match):
        discover_wiring(ToyRobot(w), w.graph(), ToyVLM(), **kwargs)  # type: ignore[arg-type]


def test_scores() -> None:
    s = wiring_scores({("a", "x"), ("b", "y")}, {("a", "x"), ("c", "z")})
    assert s["precision"] == 0.5
    assert s["recall"] == 0.5
    assert wiring_scores(set(), set())["f1"] == 1.0


class _BadVLM(ToyVLM):
    """Answers garbage (or times out): every VLM verdict is uncertain."""

    def __init__(self, timeout: bool = False) -> None:
        super().__init__()
        self.timeout = timeout
        self.prompts: list[str] = []

    def complete(self, prompt: str, images: Sequence[np.ndarray], *, schema: Any = None) -> str:
        self.calls += 1
        self.prompts.append(prompt)
        if self.timeout:
            raise VLMTimeoutError("no answer")
        return "banana"


@pytest.mark.parametrize("timeout", [False, True], ids=["unusable", "timeout"])
def test_failing_vlm_gives_uncertain_verdicts(timeout: bool) -> None:
    w = _world()
    vlm = _BadVLM(timeout)
    cfg = _cfg(strategy="single", precheck_threshold=None, prompt_variant="paper")
    report = discover_wiring(ToyRobot(w), w.graph(), vlm, cfg)  # type: ignore[arg-type]
    assert report.edges == frozenset()
    assert {v.change for v in report.verdicts} == {"uncertain"}
    # an unusable answer is re-asked once; a transport failure is not
    assert report.vlm_calls == vlm.calls == len(report.verdicts) * (1 if timeout else 2)
    assert vlm.prompts[0] == state_change_prompt("paper")
