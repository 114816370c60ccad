"""``discover_wiring``: the public entry point, the plan, the graph update and the report."""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from spotlight._progress import progress_iter
from spotlight.affordance import VLMClient
from spotlight.errors import InvalidInputError
from spotlight.explore._config import WiringConfig
from spotlight.explore._explorer import NoViewError, _Explorer
from spotlight.explore._journal import Journal
from spotlight.explore._operate import pipeline_operate
from spotlight.explore._records import LampView, OperateFn, WiringReport
from spotlight.explore._robot import plan_lamp_views
from spotlight.explore._votes import CHANGED
from spotlight.pipeline import Pipeline
from spotlight.robot import Robot
from spotlight.robot.motion import DriftCorrection
from spotlight.scene_graph import ControlEvidence, NodeKind, RelationKind, SceneGraph, SceneNode

__all__ = ["discover_wiring"]

logger = logging.getLogger(__name__)


def _default_operate(
    graph: SceneGraph, vlm: VLMClient, pipeline: Pipeline | None, drift: DriftCorrection | None
) -> OperateFn:
    """The operation used when ``discover_wiring`` gets none (the one place that picks it)."""
    return pipeline_operate(pipeline or Pipeline.default(vlm=vlm), graph, drift=drift)


def discover_wiring(
    robot: Robot,
    graph: SceneGraph,
    vlm: VLMClient,
    config: WiringConfig = WiringConfig(),  # noqa: B008 (frozen: one shared default is safe)
    *,
    operate: OperateFn | None = None,
    journal: str | os.PathLike[str] | Journal | None = None,
    switch_ids: Sequence[str] | None = None,
    lamp_ids: Sequence[str] | None = None,
    views: Mapping[str, Sequence[LampView]] | None = None,
    pipeline: Pipeline | None = None,
) -> WiringReport:
    """Learn the hidden switch → lamp wiring by operating every switch and watching every lamp.

    Args:
        robot: Any :class:`~spotlight.robot.Robot`.
        graph: Scene graph with switch nodes (with poses and motion primitives) and lamp nodes.
        vlm: A :class:`~spotlight.affordance.VLMClient` (``complete(prompt, images) -> str``).
        config: The policy (:class:`WiringConfig`: strategy, vote margin, retries, crops,
            pre-check, drift correction, progress bar).
        operate: ``operate(robot, switch, primitive) -> InteractionOutcome``; default
            :func:`pipeline_operate` (``pipeline``'s :meth:`~spotlight.Pipeline.actuate`: base
            poses clear of the graph's furniture, the switch re-found by the detector before
            executing, stow). It gets a counting wrapper of ``robot``, so its commands are
            counted.
        journal: JSON-lines file appended after every observation, interaction and verdict. If it
            exists, the exploration resumes from it: recorded interactions are not repeated (a
            torn last line, left by a crash mid-write, is truncated first). A :class:`Journal`
            may be given instead, e.g. one that saves a world snapshot with every event.
        switch_ids: Only these switches (default: every switch node with primitives).
        lamp_ids: Only these lamps (default: every lamp node).
        views: Candidate :class:`LampView` per lamp (default :func:`plan_lamp_views`); the first
            one that shows the lamp unoccluded (by depth) is kept.
        pipeline: The default ``operate``'s pipeline (default ``Pipeline.default(vlm=vlm)``).

    Returns:
        A :class:`WiringReport`; ``report.edges`` is the set of ``(switch_id, lamp_id)`` pairs.

    Raises:
        InvalidInputError: For a config that is not a :class:`WiringConfig`, unknown ids, a graph
            without lamps, lamps no view shows, or a journal that does not match the plan.
        RobotError: Whatever the robot raises propagates; the journal keeps everything learned
            so far and a second call with the same journal resumes.
    """
    cfg = config
    if not isinstance(cfg, WiringConfig):
        raise InvalidInputError(
            f"config: expected a WiringConfig, got {type(cfg).__name__}", argument="config"
        )
    if not isinstance(graph, SceneGraph):
        raise InvalidInputError("graph: expected a SceneGraph", argument="graph")
    lamps = _plan_lamps(graph, lamp_ids)
    switches, skipped = _plan_switches(graph, switch_ids)
    jr = (
        journal
        if isinstance(journal, Journal)
        else Journal(None if journal is None else Path(journal))
    )
    jr.start(cfg.strategy, cfg.margin, [s.id for s in switches], lamps)
    drift = DriftCorrection() if cfg.correct_drift else None
    ex = _Explorer(
        robot,
        graph,
        vlm,
        cfg,
        operate=operate or _default_operate(graph, vlm, pipeline, drift),
        drift=drift,
        journal=jr,
        views=views if views is not None else plan_lamp_views(graph, lamps),
        switches=switches,
        lamps=lamps,
    )
    for s in progress_iter(switches, desc="exploring switches", progress=cfg.progress):
        try:
            ex.explore_switch(s)
        except NoViewError as exc:
            raise InvalidInputError(
                f"views: no candidate view shows lamp {exc.lamp_id!r} (all unreachable or occluded)",
                argument="views",
            ) from None
    votes = ex.votes
    edges = frozenset(
        (s.id, lamp)
        for s in switches
        for lamp in lamps
        if votes.final_edge(s.id, len(s.primitives), lamp)
    )
    restored = ex.restore(edges) if cfg.restore_lamps else False
    if cfg.update_graph:
        _update_graph(graph, ex, edges)
    report = WiringReport(
        edges=edges,
        strategy=cfg.strategy,
        robot_actions=ex.counts.actions,
        captures=ex.counts.captures,
        vlm_calls=ex.counts.calls,
        interactions=tuple(ex.interactions),
        verdicts=tuple(votes.verdicts),
        failed=tuple(r for r in ex.interactions if not r.ok),
        skipped_switches=tuple(skipped),
        lamp_states=dict(votes.state),
        initial_lamp_states=dict(votes.initial),
        restored=restored,
        timeline=tuple(ex.timeline),
    )
    jr.done(edges, ex.counts.as_list())
    logger.info(
        "wiring: %d edges, %d robot actions, %d VLM calls (%s)",
        len(edges),
        report.robot_actions,
        report.vlm_calls,
        cfg.strategy,
    )
    return report


def _plan_lamps(graph: SceneGraph, lamp_ids: Sequence[str] | None) -> list[str]:
    lamps = [n.id for n in graph.lamps()] if lamp_ids is None else list(lamp_ids)
    for lid in lamps:
        if lid not in graph or graph.node(lid).kind is not NodeKind.LAMP:
            raise InvalidInputError(
                f"lamp_ids: {lid!r} is not a lamp of the graph", argument="lamp_ids"
            )
    if not lamps:
        raise InvalidInputError("graph: has no lamps to observe", argument="graph")
    return lamps


def _plan_switches(
    graph: SceneGraph, switch_ids: Sequence[str] | None
) -> tuple[list[SceneNode], list[str]]:
    """The switches to explore, and those skipped (no primitives or no pose)."""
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
    return switches, skipped


def _update_graph(graph: SceneGraph, ex: _Explorer, edges: frozenset[tuple[str, str]]) -> None:
    votes = ex.votes
    for s_id, lamp in sorted(edges):
        ev = [
            ControlEvidence(v.interaction, v.before_frame, v.after_frame, v.change, 1.0)
            for v in votes.verdicts
            if v.switch_id == s_id and v.lamp_id == lamp and v.change in CHANGED
        ]
        conf = votes.confidence(s_id, len(graph.node(s_id).primitives), lamp)
        if graph.relation(s_id, lamp, RelationKind.CONTROLS) is not None:
            graph.remove_relation(s_id, lamp, RelationKind.CONTROLS)
        graph.add_relation(s_id, lamp, RelationKind.CONTROLS, evidence=ev, confidence=conf)
    for lamp, st in votes.state.items():
        if st is not None:
            graph.set_state(lamp, st)  # type: ignore[arg-type]
