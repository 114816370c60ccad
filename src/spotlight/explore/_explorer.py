"""The exploration loop: observe lamps → operate → observe → ask / pre-check → vote → journal."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from spotlight._typing import ImageU8
from spotlight.affordance import StateChangeConfig, VLMClient, query_state_change
from spotlight.errors import InvalidInputError, VLMError, VLMResponseError
from spotlight.explore._config import WiringConfig
from spotlight.explore._journal import Journal, Recorded
from spotlight.explore._lamps import (
    LampShot,
    exposure_gain,
    match_exposure,
    pair_crops,
    shoot_lamp,
    view_shows_lamp,
)
from spotlight.explore._records import InteractionRecord, LampView, OperateFn, Verdict
from spotlight.explore._robot import CountingRobot, CountingVLM, Counts
from spotlight.explore._votes import VoteBook, plan_restore
from spotlight.robot import HAND_CAMERA, InteractionOutcome, OutcomeStatus, Robot
from spotlight.robot.motion import DriftCorrectedRobot, DriftCorrection
from spotlight.scene_graph import SceneGraph, SceneNode

__all__ = ["NoViewError", "ask_state_change"]

logger = logging.getLogger(__name__)


class NoViewError(Exception):
    """No candidate view shows the lamp ``lamp_id`` (all unreachable or occluded)."""

    def __init__(self, lamp_id: str) -> None:
        super().__init__(lamp_id)
        self.lamp_id = lamp_id


def ask_state_change(
    vlm: VLMClient, before: ImageU8, after: ImageU8, config: WiringConfig
) -> tuple[str, str]:
    """One lamp verdict on two exposure-matched crops: ``(change, source)``.

    The one VLM path, :func:`spotlight.affordance.query_state_change` (one re-ask after an
    unusable answer), with its photometric pre-check when ``config.precheck_threshold`` is set
    and the crops have the same size (``source="photometric"`` when it settled the verdict).
    A VLM failure, or a second unusable answer, is an ``"uncertain"`` verdict.
    """
    threshold = config.precheck_threshold
    precheck = threshold is not None and before.shape == after.shape
    try:
        settings = StateChangeConfig(
            variant=config.prompt_variant,
            max_reasks=1,
            precheck=precheck,
            precheck_threshold=0.03 if threshold is None else threshold,
        )
        query = query_state_change(vlm, before, after, config=settings)
    except VLMResponseError:
        return "uncertain", "vlm"
    except VLMError as exc:
        logger.warning("VLM request failed (%s); counting the verdict as uncertain", exc)
        return "uncertain", "vlm"
    return query.change.change, "photometric" if query.skipped_vlm else "vlm"


@dataclass
class _Obs:
    frame_id: str
    shot: LampShot | None  # None: known from the journal only (must be re-observed)
    fresh: bool  # taken since the last successful interaction


class _Explorer:
    """One exploration run: the robot, the VLM, the votes and the journal, switch by switch."""

    def __init__(
        self,
        robot: Robot,
        graph: SceneGraph,
        vlm: VLMClient,
        config: WiringConfig,
        *,
        operate: OperateFn,
        drift: DriftCorrection | None,
        journal: Journal,
        views: Mapping[str, Sequence[LampView]],
        switches: list[SceneNode],
        lamps: list[str],
    ) -> None:
        self.graph, self.config, self.operate, self.journal = graph, config, operate, journal
        self.views, self.switches, self.lamps = dict(views), switches, lamps
        self.resume = journal.resume()
        self.counts = Counts(*self.resume.counts)
        moving = robot if drift is None else DriftCorrectedRobot(robot, drift)
        self.robot = CountingRobot(moving, self.counts)
        self.vlm = CountingVLM(vlm, self.counts)
        self.votes = VoteBook(config.strategy, config.margin, lamps)
        self.interactions: list[InteractionRecord] = []
        self.timeline: list[dict[str, Any]] = []
        self.obs: dict[str, _Obs] = {}
        self.view_ok: dict[str, LampView] = {}
        self.n_obs = self.resume.n_observations
        self.n_ops = 0  # replayed interactions count up to len(pending), then new ones follow

    # -- the loop ------------------------------------------------------------------------------
    def explore_switch(self, s: SceneNode) -> None:
        """Operate ``s``'s primitives, cycle after cycle, until every lamp is decided for it."""
        n = len(s.primitives)
        cycles = 1 if self.config.strategy == "single" else self.config.max_cycles
        for cycle in range(cycles):
            if all(self.votes.edge_state(s.id, n, lamp) != 0 for lamp in self.lamps):
                return
            for j in range(n):
                watch = [
                    lamp
                    for lamp in self.lamps
                    if self.votes.edge_state(s.id, n, lamp) == 0
                    and self.votes.pair_state(s.id, j, lamp) == 0
                ]
                if watch:
                    self.interact(s, j, cycle, watch)

    def interact(self, s: SceneNode, j: int, cycle: int, watch: list[str]) -> None:
        """One interaction: look at ``watch``, operate primitive ``j``, look again, vote."""
        recorded = self.resume.next(s.id, j)
        if recorded is not None:
            self._replay(s, j, cycle, recorded)
            return
        seen = [lamp for lamp in watch if self._fresh(lamp) or self._observe_or_skip(lamp)]
        rec = self._operate(s, j, cycle)
        if not rec.ok:
            return
        before = {lamp: self.obs[lamp] for lamp in seen}
        self._mark_stale()
        for lamp in seen:
            after = self._observe_or_skip(lamp)
            if after is None:
                continue
            b = before[lamp]
            change, source = self._judge(lamp, b, after)
            v = Verdict(rec.id, s.id, j, lamp, change, b.frame_id, after.frame_id, source)
            self._record(v, journal=True)

    def _judge(self, lamp_id: str, before: _Obs, after: _Obs) -> tuple[str, str]:
        """Pair crops centred on the glow, match their exposure, ask (or pre-check)."""
        assert before.shot is not None  # both observed in this run
        assert after.shot is not None
        node, margin = self.graph.node(lamp_id), self.config.search_margin
        cb, ca = pair_crops(before.shot, after.shot, node, search_margin=margin)
        cb, ca = match_exposure(cb, ca, gain=exposure_gain(before.shot, after.shot))
        return ask_state_change(self.vlm, cb, ca, self.config)

    # -- acting --------------------------------------------------------------------------------
    def _operate(self, s: SceneNode, j: int, cycle: int) -> InteractionRecord:
        """Operate primitive ``j`` of ``s`` (retried up to ``max_attempts``) and journal it."""
        prim = s.primitives[j]
        outcome = InteractionOutcome(OutcomeStatus.FAILED, "not attempted")
        attempts = 0
        for attempts in range(1, self.config.max_attempts + 1):
            outcome = self.operate(self.robot, s, prim)
            if outcome.ok or outcome.status is OutcomeStatus.UNREACHABLE:
                break
            logger.info(
                "operating %s (%s) failed: %s; attempt %d",
                s.id,
                prim.label,
                outcome.reason,
                attempts,
            )
        op_id = f"op-{self.n_ops:04d}"
        rec = InteractionRecord(
            op_id, s.id, j, prim.label, outcome.status, outcome.reason, attempts, cycle
        )
        self.n_ops += 1
        self.interactions.append(rec)
        self.journal.interaction(rec, self.counts.as_list())
        self._log_interaction(rec, resumed=False)
        return rec

    def restore(self, edges: frozenset[tuple[str, str]]) -> bool:
        """Re-press primitives so that each lamp returns to its initial believed state."""
        plan = plan_restore(self.votes, self.switches, edges)
        if plan is None:
            logger.warning("cannot restore the lamps with the learned effects")
            return False
        done = list(self.resume.restores)  # presses a previous run made (journalled): not redone
        for s, j, eff in plan:
            if done:
                ev = done.pop(0)
                if ev.get("switch") != s.id or ev.get("primitive") != j:
                    raise InvalidInputError(
                        f"journal: recorded restore {ev.get('switch')}#{ev.get('primitive')} "
                        f"does not match the plan ({s.id}#{j})",
                        argument="journal",
                    )
                status = str(ev["status"])
                ok = status == OutcomeStatus.SUCCESS.value
            else:
                out = self.operate(self.robot, s, s.primitives[j])
                status, ok = out.status.value, out.ok
                self.journal.restore(s.id, j, status, self.counts.as_list())
            self.timeline.append(
                {"event": "restore", "switch": s.id, "primitive": j, "status": status}
            )
            if not ok:
                return False
            for lamp in eff:
                self.votes.state[lamp] = "on" if self.votes.state[lamp] == "off" else "off"
        return True

    # -- observing -----------------------------------------------------------------------------
    def _fresh(self, lamp_id: str) -> bool:
        known = self.obs.get(lamp_id)
        return known is not None and known.fresh and known.shot is not None

    def _mark_stale(self) -> None:
        for o in self.obs.values():
            o.fresh = False

    def observe(self, lamp_id: str) -> _Obs:
        """Look at the lamp from the first view that shows it (the one that worked before first).

        Raises:
            NoViewError: If no candidate view shows it.
        """
        lamp = self.graph.node(lamp_id)
        known = self.view_ok.get(lamp_id)
        candidates = list(self.views.get(lamp_id, ()))
        if known is not None:
            candidates = [known] + [v for v in candidates if v is not known]
        if not candidates:
            raise InvalidInputError(f"views: no view of lamp {lamp_id!r}", argument="views")
        for view in candidates:
            if view.base is not None and not self.robot.move_base(view.base).ok:
                continue
            if not self.robot.move_camera(view.T_world_camera).ok:
                continue
            frame = self.robot.capture(HAND_CAMERA)
            if view_shows_lamp(frame, lamp):
                self.view_ok[lamp_id] = view
                break
        else:
            raise NoViewError(lamp_id)
        c = self.config
        shot = shoot_lamp(
            frame,
            lamp,
            crop_size_m=c.crop_size_m,
            crop_scale=c.crop_scale,
            min_crop_px=c.min_crop_px,
            search_margin=c.search_margin,
        )
        obs = _Obs(f"obs-{self.n_obs:04d}", shot, True)
        self.n_obs += 1
        self.obs[lamp_id] = obs
        self.journal.observe(obs.frame_id, lamp_id, self.counts.as_list())
        self.timeline.append({"event": "observe", "lamp": lamp_id, "frame": obs.frame_id})
        return obs

    def _observe_or_skip(self, lamp_id: str) -> _Obs | None:
        """Observe; a lamp seen before but not now (e.g. every view blocked) is skipped."""
        try:
            return self.observe(lamp_id)
        except NoViewError:
            if lamp_id not in self.view_ok:
                raise
            logger.warning("lamp %s: no view works now; skipped for this interaction", lamp_id)
            self.obs.pop(lamp_id, None)
            self.timeline.append({"event": "observe_failed", "lamp": lamp_id})
            return None

    # -- recording -----------------------------------------------------------------------------
    def _replay(self, s: SceneNode, j: int, cycle: int, recorded: Recorded) -> None:
        """Take a journalled interaction and its verdicts as if it had just been done."""
        ev = recorded.interaction
        status = OutcomeStatus(ev["status"])
        rec = InteractionRecord(
            ev["id"],
            s.id,
            j,
            s.primitives[j].label,
            status,
            ev["reason"],
            ev["attempts"],
            cycle,
            True,
        )
        self.n_ops += 1
        self.interactions.append(rec)
        if rec.ok:
            self._mark_stale()
        for v in recorded.verdicts:
            verdict = Verdict(
                rec.id,
                s.id,
                j,
                v["lamp"],
                v["change"],
                v["before"],
                v["after"],
                v.get("source", "vlm"),
            )
            self._record(verdict, journal=False)
            self.obs[v["lamp"]] = _Obs(v["after"], None, False)
        self._log_interaction(rec, resumed=True)

    def _record(self, v: Verdict, *, journal: bool) -> None:
        self.votes.record(v)
        if journal:
            self.journal.verdict(v, self.counts.as_list())
        self.timeline.append(
            {"event": "verdict", "switch": v.switch_id, "lamp": v.lamp_id, "change": v.change}
        )

    def _log_interaction(self, rec: InteractionRecord, *, resumed: bool) -> None:
        event = {"event": "interaction", "switch": rec.switch_id, "resumed": resumed}
        self.timeline.append(event | {"primitive": rec.primitive_index, "status": rec.status.value})
