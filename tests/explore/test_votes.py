"""The vote / verification policy, without a robot."""

from __future__ import annotations

import pytest

from spotlight.explore._records import Verdict
from spotlight.explore._votes import VoteBook, plan_restore
from spotlight.scene_graph import SceneNode
from spotlight.types import ElementPose, MotionPrimitive


def _vote(book: VoteBook, change: str, *, j: int = 0, lamp: str = "l0", n: int = 1) -> None:
    for _ in range(n):
        book.record(Verdict("op", "s0", j, lamp, change, "a", "b"))


def test_single_decides_on_the_first_vote() -> None:
    book = VoteBook("single", 3, ["l0", "l1"])
    assert book.pair_state("s0", 0, "l0") == 0
    _vote(book, "uncertain")
    assert book.pair_state("s0", 0, "l0") == 0  # uncertain counts for neither
    _vote(book, "no_change")
    assert book.pair_state("s0", 0, "l0") == -1
    _vote(book, "off_to_on")
    assert book.pair_state("s0", 0, "l0") == 1  # one "changed" is enough
    assert book.edge_state("s0", 2, "l0") == 1
    assert book.edge_state("s0", 2, "l1") == 0


@pytest.mark.parametrize(
    ("changed", "unchanged", "state"),
    [(3, 0, 1), (4, 1, 1), (2, 0, 0), (1, 3, 0), (0, 3, -1), (2, 5, -1)],
    ids=["3-0", "4-1", "2-0", "1-3", "0-3", "2-5"],
)
def test_verify_needs_the_margin(changed: int, unchanged: int, state: int) -> None:
    book = VoteBook("verify", 3, ["l0"])
    _vote(book, "on_to_off", n=changed)
    _vote(book, "no_change", n=unchanged)
    assert book.pair_state("s0", 0, "l0") == state
    assert book.counts("s0", 0, "l0") == (changed, unchanged)


def test_edge_needs_every_primitive_decided_against() -> None:
    book = VoteBook("verify", 2, ["l0"])
    _vote(book, "no_change", j=0, n=2)
    assert book.edge_state("s0", 2, "l0") == 0  # primitive 1 undecided
    _vote(book, "no_change", j=1, n=2)
    assert book.edge_state("s0", 2, "l0") == -1
    assert not book.final_edge("s0", 2, "l0")


def test_final_edge_goes_by_majority_when_undecided() -> None:
    book = VoteBook("verify", 3, ["l0", "l1"])
    _vote(book, "off_to_on", n=2)
    _vote(book, "no_change", n=1)
    _vote(book, "off_to_on", lamp="l1")
    _vote(book, "no_change", lamp="l1")
    assert book.edge_state("s0", 1, "l0") == 0
    assert book.final_edge("s0", 1, "l0")
    assert not book.final_edge("s0", 1, "l1")  # a tie: no edge
    assert book.confidence("s0", 1, "l0") == pytest.approx(2 / 3)
    assert book.confidence("s0", 1, "nothing") == 0.0


def test_lamp_states_follow_the_changes() -> None:
    book = VoteBook("single", 1, ["l0", "l1"])
    _vote(book, "on_to_off")
    _vote(book, "off_to_on")
    assert book.initial == {"l0": "on", "l1": None}
    assert book.state == {"l0": "on", "l1": None}


def test_plan_restore_finds_the_fewest_presses() -> None:
    p = ElementPose([0.0, 0.0, 1.0], [0.0, 1.0, 0.0])
    prim = MotionPrimitive("translation", [0, 1, 0], [0.0, 0.0, 1.0])
    s0 = SceneNode("s0", "light switch", [0.0, 0.0, 1.0], pose=p, primitives=(prim, prim))
    book = VoteBook("single", 1, ["l0", "l1"])
    assert plan_restore(book, [s0], frozenset()) == []  # nothing changed
    _vote(book, "off_to_on", j=0, lamp="l0")
    _vote(book, "off_to_on", j=0, lamp="l1")
    _vote(book, "on_to_off", j=1, lamp="l1")
    edges = frozenset({("s0", "l0"), ("s0", "l1")})
    assert plan_restore(book, [s0], frozenset()) is None  # l0 changed, no learned effect
    # l0 on (was off), l1 off (as at the start): press 0 flips both, press 1 flips l1 back
    plan = plan_restore(book, [s0], edges)
    assert plan is not None
    assert [(s.id, j) for s, j, _ in plan] == [("s0", 0), ("s0", 1)]
    _vote(book, "off_to_on", j=1, lamp="l1")  # l1 on now: one press of primitive 0 restores both
    plan = plan_restore(book, [s0], edges)
    assert plan is not None
    assert [(s.id, j, eff) for s, j, eff in plan] == [("s0", 0, frozenset({"l0", "l1"}))]
