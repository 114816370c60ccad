"""``discover_wiring``: the public entry point, graph update and lamp restoration."""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from spotlight._checks import check_in_range, check_positive, check_positive_int
from spotlight._progress import progress_iter
from spotlight.errors import InvalidInputError
from spotlight.explore._explorer import _CHANGED, _Explorer, _NoViewError
from spotlight.explore._operate import pipeline_operate
from spotlight.explore._records import (
    _VLM,
    JOURNAL_VERSION,
    LampView,
    OperateFn,
    Strategy,
    WiringReport,
)
from spotlight.explore._robot import _Journal, plan_lamp_views
from spotlight.pipeline import Pipeline
from spotlight.robot import InteractionOutcome, Robot
from spotlight.scene_graph import ControlEvidence, NodeKind, RelationKind, SceneGraph, SceneNode

__all__ = ["discover_wiring"]


def _unset_operate(*_: object) -> InteractionOutcome:  # replaced before the first operation
    raise AssertionError("operate was not set")


logger = logging.getLogger(__name__)


def discover_wiring(
    robot: Robot,
    graph: SceneGraph,
    vlm: _VLM,
    *,
    operate: OperateFn | None = None,
    pipeline: Pipeline | None = None,
    strategy: Strategy = "verify",
    margin: int = 3,
    max_cycles: int = 6,
    max_attempts: int = 2,
    journal: str | os.PathLike[str] | None = None,
    switch_ids: Sequence[str] | None = None,
    lamp_ids: Sequence[str] | None = None,
    views: Mapping[str, Sequence[LampView]] | None = None,
    restore_lamps: bool = False,
    update_graph: bool = True,
    crop_size_m: float | None = None,
    crop_scale: float = 1.6,
    precheck_threshold: float | None = 0.1,
    correct_drift: bool = True,
    min_crop_px: int = 48,
    prompt: str | None = None,
    progress: bool = True,
) -> WiringReport:
    """Learn the hidden switch → lamp wiring by operating every switch and watching every lamp.

    Args:
        robot: Any :class:`~spotlight.robot.Robot`.
        graph: Scene graph with switch nodes (with poses and motion primitives) and lamp nodes.
        vlm: A VLM client with ``complete(prompt, images) -> str``.
        operate: ``operate(robot, switch, primitive) -> InteractionOutcome``; default
            :func:`pipeline_operate` (``pipeline``'s :meth:`~spotlight.Pipeline.actuate`: base
            poses clear of the graph's furniture, the switch re-found by the detector before
            executing, stow). It gets a counting wrapper of ``robot``, so its commands are counted.
        pipeline: The pipeline of the default ``operate`` (default ``Pipeline.default(vlm=vlm)``).
        strategy: ``"single"`` (ask once per primitive and lamp) or ``"verify"`` (re-toggle until
            the votes for each (primitive, lamp) differ by ``margin``).
        margin: Vote margin that decides a pair under ``"verify"``.
        max_cycles: At most this many passes over a switch's primitives under ``"verify"``; pairs
            still undecided then go by the majority (ties: no edge).
        max_attempts: Tries per operation before it is recorded as failed and skipped
            (``unreachable`` is not retried).
        journal: JSON-lines file appended after every observation, interaction and verdict. If it
            exists, the exploration resumes from it: recorded interactions are not repeated.
        switch_ids: Only these switches (default: every switch node with primitives).
        lamp_ids: Only these lamps (default: every lamp node).
        views: Candidate :class:`LampView` per lamp (default :func:`plan_lamp_views`); the first
            one that shows the lamp unoccluded (by depth) is kept.
        restore_lamps: At the end, re-press primitives so that every lamp is back in its
            initial state (from the learned effects).
        update_graph: Add ``controls`` edges with evidence and set lamp states in ``graph``.
        crop_size_m: Side of the square (metres at the lamp) cropped around the lamp for the VLM;
            default ``crop_scale`` × the largest side of the lamp node's box (0.8 m without a
            box): a tight crop shows one lamp, centred, with little of the wall it lights.
        crop_scale: See ``crop_size_m``.
        precheck_threshold: Threshold of :func:`spotlight.affordance.photometric_change` on
            the lamp's box in the full before/after frames (exposure compensated): below it the
            lamp counts as unchanged without a VLM call (verdict ``source="photometric"``).
            ``None`` asks the VLM about every lamp.
        correct_drift: Estimate the robot's localisation drift from the switches it re-finds
            (:class:`DriftCorrection`) and command, and read frames, in the map frame.
        min_crop_px: Smallest crop side in pixels.
        prompt: State-change prompt (default: ``affordance.state_change_prompt()``).
        progress: Show a progress bar over the switches.

    Returns:
        A :class:`WiringReport`; ``report.edges`` is the set of ``(switch_id, lamp_id)`` pairs.

    Raises:
        InvalidInputError: For an unknown strategy, unknown ids, a graph without lamps, or a
            journal that does not match the plan.
        RobotError: Whatever the robot raises propagates; the journal keeps everything learned
            so far and a second call with the same journal resumes.
    """
    from spotlight.affordance import state_change_prompt

    if strategy not in ("single", "verify"):
        raise InvalidInputError(
            f"strategy: expected 'single' or 'verify', got {strategy!r}", argument="strategy"
        )
    for name, val in (
        ("margin", margin),
        ("max_cycles", max_cycles),
        ("max_attempts", max_attempts),
    ):
        check_positive_int(name, val)
    if not isinstance(graph, SceneGraph):
        raise InvalidInputError("graph: expected a SceneGraph", argument="graph")
    if crop_size_m is not None:
        check_positive("crop_size_m", crop_size_m)
    check_positive("crop_scale", crop_scale)
    if precheck_threshold is not None:
        check_in_range("precheck_threshold", precheck_threshold, 0.0, 1.0)
    lamps = [n.id for n in graph.lamps()] if lamp_ids is None else list(lamp_ids)
    for lid in lamps:
        if lid not in graph or graph.node(lid).kind is not NodeKind.LAMP:
            raise InvalidInputError(
                f"lamp_ids: {lid!r} is not a lamp of the graph", argument="lamp_ids"
            )
    if not lamps:
        raise InvalidInputError("graph: has no lamps to observe", argument="graph")
    cands = graph.switches() if switch_ids is None else [graph.node(i) for i in switch_ids]
    skipped: list[str] = []
    switches: list[SceneNode] = []
    for s in cands:
        if s.kind is not NodeKind.SWITCH:
            raise InvalidInputError(f"switch_ids: {s.id!r} is not a switch", argument="switch_ids")
        if not s.primitives or s.pose is None:
            logger.warning(
                "skipping switch %s: %s", s.id, "no primitives" if not s.primitives else "no pose"
            )
            skipped.append(s.id)
        else:
            switches.append(s)
    jpath = None if journal is None else Path(journal)
    jr = _Journal(jpath)
    if not jr.events:
        jr.append(
            {
                "type": "start",
                "version": JOURNAL_VERSION,
                "strategy": strategy,
                "margin": margin,
                "switches": [s.id for s in switches],
                "lamps": lamps,
            }
        )
    elif (
        jr.events[0].get("switches") != [s.id for s in switches]
        or jr.events[0].get("lamps") != lamps
        or jr.events[0].get("strategy") != strategy
    ):
        raise InvalidInputError(
            f"journal: {str(jpath)!r} was written for other switches, lamps or strategy",
            argument="journal",
        )
    ex = _Explorer(
        robot,
        graph,
        vlm,
        operate=operate or _unset_operate,
        strategy=strategy,
        margin=margin,
        max_cycles=max_cycles,
        max_attempts=max_attempts,
        journal=jr,
        views=views if views is not None else plan_lamp_views(graph, lamps),
        crop_size_m=crop_size_m,
        crop_scale=crop_scale,
        precheck_threshold=precheck_threshold,
        correct_drift=correct_drift,
        min_crop_px=min_crop_px,
        prompt=prompt or state_change_prompt(),
        switches=switches,
        lamps=lamps,
    )
    if operate is None:
        pipe = pipeline if pipeline is not None else Pipeline.default(vlm=vlm)
        ex.operate = pipeline_operate(pipe, graph, drift=ex.drift if correct_drift else None)
    for s in progress_iter(switches, desc="exploring switches", progress=progress):
        try:
            ex.explore_switch(s)
        except _NoViewError as exc:
            raise InvalidInputError(
                f"views: no candidate view shows lamp {exc.lamp_id!r} (all unreachable or occluded)",
                argument="views",
            ) from None
    edges = frozenset((s.id, lamp) for s in switches for lamp in lamps if ex.final_edge(s, lamp))
    restored = False
    if restore_lamps:
        restored = _restore(ex, edges)
    if update_graph:
        _update_graph(graph, ex, edges)
    report = WiringReport(
        edges=edges,
        strategy=strategy,
        robot_actions=ex.c.actions,
        captures=ex.c.captures,
        vlm_calls=ex.c.calls,
        interactions=tuple(ex.interactions),
        verdicts=tuple(ex.verdicts),
        failed=tuple(r for r in ex.interactions if not r.ok),
        skipped_switches=tuple(skipped),
        lamp_states=dict(ex.state),
        initial_lamp_states=dict(ex.initial),
        restored=restored,
        timeline=tuple(ex.timeline),
    )
    jr.append({"type": "done", "edges": sorted(map(list, edges)), "counts": ex._counts()})
    logger.info(
        "wiring: %d edges, %d robot actions, %d VLM calls (%s)",
        len(edges),
        report.robot_actions,
        report.vlm_calls,
        strategy,
    )
    return report


def _update_graph(graph: SceneGraph, ex: _Explorer, edges: frozenset[tuple[str, str]]) -> None:
    for s_id, lamp in sorted(edges):
        ev = [
            ControlEvidence(v.interaction, v.before_frame, v.after_frame, v.change, 1.0)
            for v in ex.verdicts
            if v.switch_id == s_id and v.lamp_id == lamp and v.change in _CHANGED
        ]
        votes = [
            ex.votes.get((s_id, j, lamp), [0, 0]) for j in range(len(graph.node(s_id).primitives))
        ]
        c = sum(v[0] for v in votes)
        u = sum(v[1] for v in votes)
        conf = c / (c + u) if c + u else 0.0
        if graph.relation(s_id, lamp, RelationKind.CONTROLS) is not None:
            graph.remove_relation(s_id, lamp, RelationKind.CONTROLS)
        graph.add_relation(
            s_id, lamp, RelationKind.CONTROLS, evidence=ev, confidence=min(1.0, max(conf, 0.0))
        )
    for lamp, st in ex.state.items():
        if st is not None:
            graph.set_state(lamp, st)  # type: ignore[arg-type]


def _restore(ex: _Explorer, edges: frozenset[tuple[str, str]]) -> bool:
    """Re-press toggling primitives so each lamp returns to its initial believed state."""
    need = {
        lamp
        for lamp in ex.lamps
        if ex.initial[lamp] is not None and ex.state[lamp] != ex.initial[lamp]
    }
    if not need:
        return True
    # effect of one more press of each primitive: the lamps it was decided (or voted) to toggle
    actions: list[tuple[SceneNode, int, frozenset[str]]] = []
    for s in ex.switches:
        for j in range(len(s.primitives)):
            eff = frozenset(
                lamp
                for lamp in ex.lamps
                if (s.id, lamp) in edges
                and (lambda v: v[0] > v[1])(ex.votes.get((s.id, j, lamp), [0, 0]))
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
    if best is None:
        logger.warning("cannot restore lamps %s with the learned effects", sorted(need))
        return False
    for i in best:
        s, j, eff = actions[i]
        out = ex.operate(ex.counting_robot, s, s.primitives[j])
        ex.timeline.append(
            {"event": "restore", "switch": s.id, "primitive": j, "status": out.status.value}
        )
        ex.journal.append(
            {
                "type": "restore",
                "switch": s.id,
                "primitive": j,
                "status": out.status.value,
                "counts": ex._counts(),
            }
        )
        if not out.ok:
            return False
        for lamp in eff:
            ex.state[lamp] = "on" if ex.state[lamp] == "off" else "off"
    return True
