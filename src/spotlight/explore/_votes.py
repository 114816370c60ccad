"""The vote / verification policy: lamp verdicts → decided (primitive, lamp) pairs → edges."""

from __future__ import annotations

from collections.abc import Sequence

from spotlight.explore._records import Strategy, Verdict
from spotlight.scene_graph import SceneNode

__all__ = ["CHANGED", "VoteBook", "plan_restore"]

#: Verdicts that count as "the lamp changed".
CHANGED = ("off_to_on", "on_to_off")


class VoteBook:
    """Votes per (switch, primitive, lamp), the lamp states they imply, and the decision rule.

    A ``"changed"`` verdict is a vote for "this primitive toggles this lamp", ``"no_change"`` a
    vote against; ``"uncertain"`` counts for neither. Under ``"single"`` one "changed" vote
    decides a pair (and any vote decides it); under ``"verify"`` a pair is decided when the
    votes differ by ``margin``. A switch controls a lamp once any of its primitives is decided
    to toggle it, and not when all are decided not to; :meth:`final_edge` breaks what is still
    undecided (after ``max_cycles``) by the majority, ties meaning no edge.

    Args:
        strategy: ``"single"`` or ``"verify"``.
        margin: Vote margin that decides a pair under ``"verify"`` (≥ 1).
        lamps: The lamp ids whose states are tracked.
    """

    def __init__(self, strategy: Strategy, margin: int, lamps: list[str]) -> None:
        self.strategy, self.margin = strategy, margin
        self.votes: dict[tuple[str, int, str], list[int]] = {}  # [changed, unchanged]
        self.verdicts: list[Verdict] = []
        self.state: dict[str, str | None] = dict.fromkeys(lamps)
        self.initial: dict[str, str | None] = dict.fromkeys(lamps)

    def record(self, v: Verdict) -> None:
        """Count one verdict and update the believed state of its lamp."""
        self.verdicts.append(v)
        votes = self.votes.setdefault((v.switch_id, v.primitive_index, v.lamp_id), [0, 0])
        if v.change in CHANGED:
            votes[0] += 1
            new = "on" if v.change == "off_to_on" else "off"
            if self.initial[v.lamp_id] is None:  # the first change seen: it started opposite
                self.initial[v.lamp_id] = "off" if new == "on" else "on"
            self.state[v.lamp_id] = new
        elif v.change == "no_change":
            votes[1] += 1

    def counts(self, switch_id: str, j: int, lamp: str) -> tuple[int, int]:
        """``(changed, unchanged)`` votes of primitive ``j`` of ``switch_id`` on ``lamp``."""
        c, u = self.votes.get((switch_id, j, lamp), [0, 0])
        return c, u

    def toggles(self, switch_id: str, j: int, lamp: str) -> bool:
        """Whether most votes say primitive ``j`` toggles ``lamp`` (its effect for restoring)."""
        c, u = self.counts(switch_id, j, lamp)
        return c > u

    def pair_state(self, switch_id: str, j: int, lamp: str) -> int:
        """+1 decided toggles, -1 decided no effect, 0 undecided."""
        c, u = self.counts(switch_id, j, lamp)
        if self.strategy == "single":
            return 1 if c > 0 else (-1 if c + u > 0 else 0)
        if c - u >= self.margin:
            return 1
        if u - c >= self.margin:
            return -1
        return 0

    def edge_state(self, switch_id: str, n_primitives: int, lamp: str) -> int:
        """+1 the switch controls ``lamp``, -1 it does not, 0 undecided."""
        states = [self.pair_state(switch_id, j, lamp) for j in range(n_primitives)]
        if any(x > 0 for x in states):
            return 1
        if all(x < 0 for x in states):
            return -1
        return 0

    def final_edge(self, switch_id: str, n_primitives: int, lamp: str) -> bool:
        """The decision, or for an undecided pair the majority of any primitive's votes."""
        state = self.edge_state(switch_id, n_primitives, lamp)
        if state != 0:
            return state > 0
        return any(self.toggles(switch_id, j, lamp) for j in range(n_primitives))

    def confidence(self, switch_id: str, n_primitives: int, lamp: str) -> float:
        """Share of "changed" votes over all the switch's primitives on ``lamp``, in [0, 1]."""
        pairs = [self.counts(switch_id, j, lamp) for j in range(n_primitives)]
        c, u = sum(p[0] for p in pairs), sum(p[1] for p in pairs)
        return min(1.0, max(c / (c + u) if c + u else 0.0, 0.0))


def plan_restore(
    votes: VoteBook, switches: Sequence[SceneNode], edges: frozenset[tuple[str, str]]
) -> list[tuple[SceneNode, int, frozenset[str]]] | None:
    """The fewest presses that put every lamp back in its initial believed state.

    A press of primitive ``j`` toggles the lamps of ``edges`` whose votes say it does
    (:meth:`VoteBook.toggles`); the search is exhaustive over at most 16 such primitives.

    Returns:
        ``(switch, primitive index, lamps it toggles)`` per press, in order (empty when nothing
        needs restoring), or ``None`` when the learned effects cannot restore the lamps.
    """
    need = {
        lamp
        for lamp, initial in votes.initial.items()
        if initial is not None and votes.state[lamp] != initial
    }
    if not need:
        return []
    actions: list[tuple[SceneNode, int, frozenset[str]]] = []
    for s in switches:
        for j in range(len(s.primitives)):
            eff = frozenset(
                lamp
                for lamp in votes.state
                if (s.id, lamp) in edges and votes.toggles(s.id, j, lamp)
            )
            if eff:
                actions.append((s, j, eff))
    best: tuple[int, ...] | None = None
    n = len(actions)
    if n <= 16:
        for mask in range(1 << n):
            chosen = tuple(i for i in range(n) if mask >> i & 1)
            flipped: set[str] = set()
            for i in chosen:
                flipped ^= set(actions[i][2])
            if flipped == need and (best is None or len(chosen) < len(best)):
                best = chosen
    return None if best is None else [actions[i] for i in best]
