"""Interactive perception: discover which switch controls which lamp by operating the switches.

For every switch of a :class:`~spotlight.scene_graph.SceneGraph` the robot looks at the lamps,
operates the switch's motion primitives one at a time, looks again and asks a VLM, for each lamp,
whether it changed (the paper's Sec. IV "Extending the Scene Graph"). A change adds a
``controls`` edge with its evidence and sets the lamp's state. Each "after" image is reused as the
next "before". Two strategies:

- ``"single"`` (the paper's): every primitive once, every lamp asked once; one "changed" verdict
  makes an edge. Exact with a perfect VLM, fragile with a noisy one.
- ``"verify"``: re-toggles and re-asks, per (primitive, lamp), until the "changed" and "no change"
  votes differ by ``margin`` (a sequential test), asking only about lamps still undecided.

Everything done is appended to a JSON-lines journal (when ``journal`` is given), so an exploration
interrupted by a robot failure resumes from it without repeating any interaction.
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np

from spotlight._checks import check_positive
from spotlight._progress import progress_iter
from spotlight._typing import ImageU8
from spotlight.errors import InvalidInputError, VLMError, VLMResponseError
from spotlight.geometry import HAND_CAMERA, Transform, look_at
from spotlight.robot import InteractionOutcome, OutcomeStatus, Robot, SE2Pose
from spotlight.scene_graph import ControlEvidence, NodeKind, RelationKind, SceneGraph, SceneNode
from spotlight.types import MotionPrimitive, RGBDFrame

__all__ = [
    "JOURNAL_VERSION",
    "InteractionRecord",
    "LampView",
    "OperateFn",
    "Strategy",
    "Verdict",
    "WiringReport",
    "default_operate",
    "discover_wiring",
    "plan_lamp_views",
    "wiring_scores",
]

logger = logging.getLogger(__name__)

Strategy = Literal["single", "verify"]
#: ``operate(robot, switch, primitive) -> outcome``: perform one primitive of a switch.
OperateFn = Callable[[Robot, SceneNode, MotionPrimitive], InteractionOutcome]
JOURNAL_VERSION = 1


class _VLM(Protocol):
    def complete(self, prompt: str, images: Sequence[ImageU8], *, schema: Any = None) -> str:
        """Answer ``prompt`` about ``images``."""
        ...


@dataclass(frozen=True, slots=True)
class LampView:
    """Where the robot stands and looks to observe one lamp.

    Args:
        lamp_id: The lamp node id.
        base: Base pose to drive to first, or ``None`` to stay.
        T_world_camera: Hand-camera pose looking at the lamp (OpenCV camera frame).
    """

    lamp_id: str
    base: SE2Pose | None
    T_world_camera: Transform


@dataclass(frozen=True, slots=True)
class InteractionRecord:
    """One operation of one primitive of a switch (possibly after retries)."""

    id: str
    switch_id: str
    primitive_index: int
    label: str
    status: OutcomeStatus
    reason: str
    attempts: int
    cycle: int
    resumed: bool = False

    @property
    def ok(self) -> bool:
        """Whether the operation succeeded."""
        return self.status is OutcomeStatus.SUCCESS


@dataclass(frozen=True, slots=True)
class Verdict:
    """The VLM's answer for one lamp after one interaction."""

    interaction: str
    switch_id: str
    primitive_index: int
    lamp_id: str
    change: str
    before_frame: str
    after_frame: str


@dataclass(frozen=True)
class WiringReport:
    """What :func:`discover_wiring` found and what it cost.

    Attributes:
        edges: Discovered ``(switch_id, lamp_id)`` pairs (the form of ``world.wiring``).
        strategy: ``"single"`` or ``"verify"``.
        robot_actions: Robot motion commands issued (``move_base``, ``move_camera``, ``execute``,
            ``stow``), this run plus the journal's earlier runs.
        captures: Camera captures.
        vlm_calls: VLM requests (re-asks included).
        interactions: Every interaction, in order (those replayed from the journal are marked
            ``resumed``).
        verdicts: Every lamp verdict, in order.
        failed: Interactions that failed after all attempts (skipped).
        skipped_switches: Switches that could not be explored (no primitives or no pose).
        lamp_states: Final believed lamp states (``"on"``/``"off"``/``None`` when unknown).
        initial_lamp_states: Lamp states inferred for the start of the exploration.
        restored: Whether the lamps were put back to their initial states.
    """

    edges: frozenset[tuple[str, str]]
    strategy: str
    robot_actions: int
    captures: int
    vlm_calls: int
    interactions: tuple[InteractionRecord, ...]
    verdicts: tuple[Verdict, ...]
    failed: tuple[InteractionRecord, ...]
    skipped_switches: tuple[str, ...]
    lamp_states: Mapping[str, str | None]
    initial_lamp_states: Mapping[str, str | None]
    restored: bool = False
    timeline: tuple[dict[str, Any], ...] = field(default=(), repr=False)

    def scores(self, truth: set[tuple[str, str]] | frozenset[tuple[str, str]]) -> dict[str, float]:
        """Precision, recall and F1 of :attr:`edges` against ``truth`` (see :func:`wiring_scores`)."""
        return wiring_scores(self.edges, truth)


def wiring_scores(
    found: set[tuple[str, str]] | frozenset[tuple[str, str]],
    truth: set[tuple[str, str]] | frozenset[tuple[str, str]],
) -> dict[str, float]:
    """``{"precision", "recall", "f1", "tp", "fp", "fn"}`` of ``found`` edges vs ``truth``.

    Precision of an empty ``found`` is 1 and recall of an empty ``truth`` is 1.
    """
    f, t = set(found), set(truth)
    tp = len(f & t)
    p = tp / len(f) if f else 1.0
    r = tp / len(t) if t else 1.0
    f1 = 2 * p * r / (p + r) if p + r > 0 else 0.0
    return {"precision": p, "recall": r, "f1": f1, "tp": tp, "fp": len(f - t), "fn": len(t - f)}


# ---------------------------------------------------------------------------- robot helpers
class _Counter:
    """Counts robot commands and VLM calls; wraps the robot and the VLM."""

    def __init__(
        self, robot: Robot, vlm: _VLM, actions: int = 0, captures: int = 0, calls: int = 0
    ) -> None:
        self.robot, self.vlm = robot, vlm
        self.actions, self.captures, self.calls = actions, captures, calls

    def move_base(self, pose: SE2Pose) -> InteractionOutcome:
        self.actions += 1
        return self.robot.move_base(pose)

    def move_camera(self, T: Transform) -> InteractionOutcome:
        self.actions += 1
        return self.robot.move_camera(T)

    def capture(self) -> RGBDFrame:
        self.captures += 1
        return self.robot.capture(HAND_CAMERA)

    def stow(self) -> InteractionOutcome:
        self.actions += 1
        return self.robot.stow()

    def ask(self, prompt: str, images: Sequence[ImageU8]) -> str:
        self.calls += 1
        return self.vlm.complete(prompt, images)


class _CountingRobot:
    """A Robot view that counts every command (what a user-supplied ``operate`` does too)."""

    def __init__(self, counter: _Counter) -> None:
        self._c = counter

    def capture(self, camera: str) -> RGBDFrame:
        self._c.captures += 1
        return self._c.robot.capture(camera)

    def move_base(self, pose: SE2Pose, *, timeout_s: float = 30.0) -> InteractionOutcome:
        self._c.actions += 1
        return self._c.robot.move_base(pose, timeout_s=timeout_s)

    def move_camera(
        self, T_world_camera: Transform, *, timeout_s: float = 10.0
    ) -> InteractionOutcome:
        self._c.actions += 1
        return self._c.robot.move_camera(T_world_camera, timeout_s=timeout_s)

    def execute(
        self, primitive: MotionPrimitive, *, at: Any, timeout_s: float = 15.0
    ) -> InteractionOutcome:
        self._c.actions += 1
        return self._c.robot.execute(primitive, at=at, timeout_s=timeout_s)

    def stow(self) -> InteractionOutcome:
        self._c.actions += 1
        return self._c.robot.stow()


def _standoff_base(point: np.ndarray, normal: np.ndarray, distance: float) -> SE2Pose:
    """A base pose ``distance`` m in front of a wall point, facing it."""
    n = np.array([normal[0], normal[1], 0.0])
    if np.linalg.norm(n) < 1e-6:
        n = np.array([1.0, 0.0, 0.0])
    n /= np.linalg.norm(n)
    p = point[:2] + distance * n[:2]
    return SE2Pose(float(p[0]), float(p[1]), float(math.atan2(-n[1], -n[0])))


def default_operate(
    robot: Robot, switch: SceneNode, primitive: MotionPrimitive, *, standoff: float = 0.75
) -> InteractionOutcome:
    """Drive in front of the switch and execute one of its primitives, then stow.

    Args:
        robot: The robot.
        switch: A switch node with a pose.
        primitive: One of its motion primitives (world frame).
        standoff: Base distance from the switch along its normal, metres.

    Returns:
        The outcome of ``execute`` (or of ``move_base`` when that failed).
    """
    if switch.pose is None:
        return InteractionOutcome(OutcomeStatus.FAILED, f"switch {switch.id!r} has no pose")
    moved = robot.move_base(_standoff_base(switch.pose.center, switch.pose.normal, standoff))
    if not moved.ok:
        return moved
    out = robot.execute(primitive, at=switch.pose)
    robot.stow()
    return out


def plan_lamp_views(
    graph: SceneGraph,
    lamp_ids: Sequence[str] | None = None,
    *,
    distance: float = 1.6,
    camera_height: float = 1.3,
    n_candidates: int = 8,
) -> dict[str, list[LampView]]:
    """Candidate views of each lamp, best first.

    Candidates stand on a circle of radius ``distance`` around the lamp, the hand camera at
    ``camera_height`` m looking at the lamp centre; they are sorted by how close they are to the
    centroid of the graph's nodes within 3 m of the lamp (the room the lamp is in), so the first
    candidate tends to look from the room's inside rather than through a wall.
    """
    d = check_positive("distance", distance)
    h = check_positive("camera_height", camera_height)
    ids = [n.id for n in graph.lamps()] if lamp_ids is None else list(lamp_ids)
    all_pos = np.stack([n.position for n in graph]) if len(graph) else np.zeros((0, 3))
    out: dict[str, list[LampView]] = {}
    for lid in ids:
        lamp = graph.node(lid)
        c = lamp.position
        near = all_pos[np.linalg.norm(all_pos[:, :2] - c[:2], axis=1) < 3.0]
        room = near.mean(axis=0) if len(near) > 1 else c + np.array([1.0, 0.0, 0.0])
        views: list[tuple[float, LampView]] = []
        for k in range(n_candidates):
            a = 2 * math.pi * k / n_candidates
            eye_xy = c[:2] + d * np.array([math.cos(a), math.sin(a)])
            eye = np.array([eye_xy[0], eye_xy[1], h])
            if np.linalg.norm(eye - c) < 0.3:
                eye[2] = h + 0.5
            base_xy = c[:2] + (d + 0.55) * np.array([math.cos(a), math.sin(a)])
            yaw = math.atan2(c[1] - base_xy[1], c[0] - base_xy[0])
            view = LampView(
                lid, SE2Pose(float(base_xy[0]), float(base_xy[1]), yaw), look_at(eye, c)
            )
            views.append((float(np.linalg.norm(eye_xy - room[:2])), view))
        views.sort(key=lambda t: t[0])
        out[lid] = [v for _, v in views]
    return out


# ---------------------------------------------------------------------------- journal
class _Journal:
    """Append-only JSON lines; each line is flushed and fsynced before the next step."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self.events: list[dict[str, Any]] = []
        if path is not None and path.exists():
            for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                if not line.strip():
                    continue
                try:
                    ev = json.loads(line)
                except json.JSONDecodeError:
                    # a line cut by a crash can only be the last one
                    if i == len(path.read_text(encoding="utf-8").splitlines()):
                        logger.warning("journal %s: dropping a truncated last line", path)
                        break
                    raise InvalidInputError(
                        f"journal: {str(path)!r} line {i} is not JSON", argument="journal"
                    ) from None
                self.events.append(ev)
            if self.events and (
                self.events[0].get("type") != "start"
                or self.events[0].get("version") != JOURNAL_VERSION
            ):
                raise InvalidInputError(
                    f"journal: {str(path)!r} is not a version-{JOURNAL_VERSION} exploration journal",
                    argument="journal",
                )

    def append(self, event: dict[str, Any]) -> None:
        self.events.append(event)
        if self.path is None:
            return
        with self.path.open("a", encoding="utf-8") as fh:
            fh.write(json.dumps(event) + "\n")
            fh.flush()
            os.fsync(fh.fileno())


# ---------------------------------------------------------------------------- exploration
_CHANGED = ("off_to_on", "on_to_off")


@dataclass
class _Obs:
    frame_id: str
    image: ImageU8 | None  # None: known from the journal only (must be re-observed)
    fresh: bool


class _Explorer:
    def __init__(
        self,
        robot: Robot,
        graph: SceneGraph,
        vlm: _VLM,
        *,
        operate: OperateFn,
        strategy: Strategy,
        margin: int,
        max_cycles: int,
        max_attempts: int,
        journal: _Journal,
        views: Mapping[str, Sequence[LampView]],
        crop_size_m: float,
        min_crop_px: int,
        prompt: str,
        switches: list[SceneNode],
        lamps: list[str],
    ) -> None:
        self.graph, self.operate, self.strategy = graph, operate, strategy
        self.margin, self.max_cycles, self.max_attempts = margin, max_cycles, max_attempts
        self.journal, self.views, self.prompt = journal, dict(views), prompt
        self.crop_size_m, self.min_crop_px = crop_size_m, min_crop_px
        self.switches, self.lamps = switches, lamps
        self.c = _Counter(robot, vlm)
        self.counting_robot = _CountingRobot(self.c)
        self.obs: dict[str, _Obs] = {}
        self.view_ok: dict[str, LampView] = {}
        self.votes: dict[tuple[str, int, str], list[int]] = {}
        self.interactions: list[InteractionRecord] = []
        self.verdicts: list[Verdict] = []
        self.timeline: list[dict[str, Any]] = []
        self.n_obs = 0
        self.n_ops = 0
        self.state: dict[str, str | None] = dict.fromkeys(lamps)
        self.initial: dict[str, str | None] = dict.fromkeys(lamps)
        self.presses: dict[tuple[str, int], int] = {}
        # journal replay: interactions already done, in order, with their verdicts
        self.replay: list[tuple[dict[str, Any], list[dict[str, Any]]]] = []
        for ev in journal.events:
            if ev["type"] == "interaction":
                self.replay.append((ev, []))
            elif ev["type"] == "verdict" and self.replay:
                self.replay[-1][1].append(ev)
            elif ev["type"] == "observe":
                self.n_obs = max(self.n_obs, int(ev["id"].split("-")[1]) + 1)
            if "counts" in ev:
                self.c.actions, self.c.captures, self.c.calls = ev["counts"]
        self.n_ops = len(self.replay)
        self.replay.reverse()  # pop() from the end = oldest first

    # -- observation ---------------------------------------------------------------------------
    def _counts(self) -> list[int]:
        return [self.c.actions, self.c.captures, self.c.calls]

    def _lamp_crop(self, frame: RGBDFrame, lamp: SceneNode) -> ImageU8:
        K = frame.intrinsics
        p_cam = frame.T_world_camera.inverse().apply(lamp.position)
        H, W = frame.shape
        if p_cam[2] <= 0.05:
            return frame.rgb
        uv = K.project(p_cam[None, :])[0]
        half = max(self.min_crop_px / 2, K.fx * self.crop_size_m / 2 / p_cam[2])
        x0, x1 = int(max(0, uv[0] - half)), int(min(W, uv[0] + half + 1))
        y0, y1 = int(max(0, uv[1] - half)), int(min(H, uv[1] + half + 1))
        if x1 - x0 < 8 or y1 - y0 < 8:
            return frame.rgb
        return np.ascontiguousarray(frame.rgb[y0:y1, x0:x1])

    def _view_ok(self, frame: RGBDFrame, lamp: SceneNode) -> bool:
        """The lamp is in the image and nothing closer hides it (depth at its pixel)."""
        K = frame.intrinsics
        p_cam = frame.T_world_camera.inverse().apply(lamp.position)
        if p_cam[2] <= 0.05:
            return False
        u, v = K.project(p_cam[None, :])[0]
        H, W = frame.shape
        if not (0 <= u < W and 0 <= v < H):
            return False
        i, j = round(v), round(u)
        patch = frame.depth[max(0, i - 3) : i + 4, max(0, j - 3) : j + 4]
        good = patch[np.isfinite(patch) & (patch > 0)]
        if good.size == 0:
            return True  # nothing measured in front (e.g. a bright shade): assume visible
        return bool(np.median(good) > p_cam[2] - 0.35)

    def observe(self, lamp_id: str) -> _Obs:
        lamp = self.graph.node(lamp_id)
        candidates = (
            [self.view_ok[lamp_id]]
            if lamp_id in self.view_ok
            else list(self.views.get(lamp_id, ()))
        )
        if not candidates:
            raise InvalidInputError(f"views: no view of lamp {lamp_id!r}", argument="views")
        frame: RGBDFrame | None = None
        for view in candidates:
            if view.base is not None and not self.c.move_base(view.base).ok:
                continue
            if not self.c.move_camera(view.T_world_camera).ok:
                continue
            frame = self.c.capture()
            if lamp_id in self.view_ok or self._view_ok(frame, lamp):
                self.view_ok[lamp_id] = view
                break
            frame = None
        if frame is None:
            raise _NoViewError(lamp_id)
        obs = _Obs(f"obs-{self.n_obs:04d}", self._lamp_crop(frame, lamp), True)
        self.n_obs += 1
        self.obs[lamp_id] = obs
        self.journal.append(
            {"type": "observe", "id": obs.frame_id, "lamp": lamp_id, "counts": self._counts()}
        )
        self.timeline.append({"event": "observe", "lamp": lamp_id, "frame": obs.frame_id})
        return obs

    def ask(self, before: ImageU8, after: ImageU8) -> str:
        from spotlight.affordance import parse_state_change

        for attempt in range(2):
            try:
                text = self.c.ask(self.prompt, [before, after])
                return parse_state_change(text).change
            except VLMResponseError:
                if attempt == 1:
                    return "uncertain"
            except VLMError as exc:
                logger.warning("VLM request failed (%s); counting the verdict as uncertain", exc)
                return "uncertain"
        return "uncertain"  # pragma: no cover

    # -- decisions -----------------------------------------------------------------------------
    def pair_state(self, s: str, j: int, lamp: str) -> int:
        """+1 decided toggles, -1 decided no effect, 0 undecided."""
        c, u = self.votes.get((s, j, lamp), [0, 0])
        if self.strategy == "single":
            return 1 if c > 0 else (-1 if c + u > 0 else 0)
        if c - u >= self.margin:
            return 1
        if u - c >= self.margin:
            return -1
        return 0

    def edge_state(self, s: SceneNode, lamp: str) -> int:
        states = [self.pair_state(s.id, j, lamp) for j in range(len(s.primitives))]
        if any(x > 0 for x in states):
            return 1
        if all(x < 0 for x in states):
            return -1
        return 0

    def final_edge(self, s: SceneNode, lamp: str) -> bool:
        if self.edge_state(s, lamp) != 0:
            return self.edge_state(s, lamp) > 0
        return any(
            (lambda v: v[0] > v[1])(self.votes.get((s.id, j, lamp), [0, 0]))
            for j in range(len(s.primitives))
        )

    # -- one interaction -----------------------------------------------------------------------
    def interact(self, s: SceneNode, j: int, cycle: int, watch: list[str]) -> None:
        prim = s.primitives[j]
        op_id = f"op-{self.n_ops:04d}"
        replayed = self.replay.pop() if self.replay else None
        if replayed is not None:
            ev, vs = replayed
            if ev["switch"] != s.id or ev["primitive"] != j:
                raise InvalidInputError(
                    f"journal: recorded interaction {ev['id']} ({ev['switch']}#{ev['primitive']}) does not match "
                    f"the plan ({s.id}#{j}); was the graph or strategy changed?",
                    argument="journal",
                )
            rec = InteractionRecord(
                ev["id"],
                s.id,
                j,
                prim.label,
                OutcomeStatus(ev["status"]),
                ev["reason"],
                ev["attempts"],
                cycle,
                True,
            )
            self.n_ops += 1
            self.interactions.append(rec)
            if rec.ok:
                self.presses[(s.id, j)] = self.presses.get((s.id, j), 0) + 1
                for o in self.obs.values():
                    o.fresh = False
            for v in vs:
                self._record_verdict(
                    s, j, rec.id, v["lamp"], v["change"], v["before"], v["after"], journal=False
                )
                self.obs[v["lamp"]] = _Obs(v["after"], None, False)
            self.timeline.append(
                {
                    "event": "interaction",
                    "switch": s.id,
                    "primitive": j,
                    "status": rec.status.value,
                    "resumed": True,
                }
            )
            return
        for lamp in watch:
            known = self.obs.get(lamp)
            if known is None or not known.fresh or known.image is None:
                self.observe(lamp)
        outcome = InteractionOutcome(OutcomeStatus.FAILED, "not attempted")
        attempts = 0
        for attempts in range(1, self.max_attempts + 1):
            outcome = self.operate(self.counting_robot, s, prim)
            if outcome.ok or outcome.status is OutcomeStatus.UNREACHABLE:
                break
            logger.info(
                "operating %s (%s) failed: %s; attempt %d",
                s.id,
                prim.label,
                outcome.reason,
                attempts,
            )
        rec = InteractionRecord(
            op_id, s.id, j, prim.label, outcome.status, outcome.reason, attempts, cycle
        )
        self.n_ops += 1
        self.interactions.append(rec)
        self.journal.append(
            {
                "type": "interaction",
                "id": op_id,
                "switch": s.id,
                "primitive": j,
                "label": prim.label,
                "status": outcome.status.value,
                "reason": outcome.reason,
                "attempts": attempts,
                "cycle": cycle,
                "counts": self._counts(),
            }
        )
        self.timeline.append(
            {
                "event": "interaction",
                "switch": s.id,
                "primitive": j,
                "status": outcome.status.value,
                "resumed": False,
            }
        )
        if not outcome.ok:
            return
        self.presses[(s.id, j)] = self.presses.get((s.id, j), 0) + 1
        before = {lamp: self.obs[lamp] for lamp in watch}
        for o in self.obs.values():
            o.fresh = False
        for lamp in watch:
            after = self.observe(lamp)
            b = before[lamp]
            assert b.image is not None  # observed in this run
            assert after.image is not None
            change = self.ask(b.image, after.image)
            self._record_verdict(
                s, j, op_id, lamp, change, b.frame_id, after.frame_id, journal=True
            )

    def _record_verdict(
        self,
        s: SceneNode,
        j: int,
        op_id: str,
        lamp: str,
        change: str,
        before: str,
        after: str,
        *,
        journal: bool,
    ) -> None:
        v = Verdict(op_id, s.id, j, lamp, change, before, after)
        self.verdicts.append(v)
        votes = self.votes.setdefault((s.id, j, lamp), [0, 0])
        if change in _CHANGED:
            votes[0] += 1
            new = "on" if change == "off_to_on" else "off"
            if self.initial[lamp] is None and all(
                x.lamp_id != lamp or x.change not in _CHANGED for x in self.verdicts[:-1]
            ):
                self.initial[lamp] = "off" if new == "on" else "on"
            self.state[lamp] = new
        elif change == "no_change":
            votes[1] += 1
        if journal:
            self.journal.append(
                {
                    "type": "verdict",
                    "interaction": op_id,
                    "lamp": lamp,
                    "change": change,
                    "before": before,
                    "after": after,
                    "counts": self._counts(),
                }
            )
        self.timeline.append({"event": "verdict", "switch": s.id, "lamp": lamp, "change": change})

    # -- the loop ------------------------------------------------------------------------------
    def explore_switch(self, s: SceneNode) -> None:
        cycles = 1 if self.strategy == "single" else self.max_cycles
        for cycle in range(cycles):
            pending = [lamp for lamp in self.lamps if self.edge_state(s, lamp) == 0]
            if not pending:
                return
            for j in range(len(s.primitives)):
                watch = [
                    lamp
                    for lamp in self.lamps
                    if self.edge_state(s, lamp) == 0 and self.pair_state(s.id, j, lamp) == 0
                ]
                if not watch:
                    continue
                self.interact(s, j, cycle, watch)


class _NoViewError(Exception):
    def __init__(self, lamp_id: str) -> None:
        super().__init__(lamp_id)
        self.lamp_id = lamp_id


def discover_wiring(
    robot: Robot,
    graph: SceneGraph,
    vlm: _VLM,
    *,
    operate: OperateFn | None = None,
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
    crop_size_m: float = 0.8,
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
            :func:`default_operate` (drive in front, execute, stow). It gets a counting wrapper of
            ``robot``, so its commands are counted.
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
        crop_size_m: Side of the square (metres at the lamp) cropped around the lamp for the VLM.
        min_crop_px: Smallest crop side in pixels.
        prompt: State-change prompt (default: ``affordance.prompts.state_change_prompt()``).
        progress: Show a progress bar over the switches.

    Returns:
        A :class:`WiringReport`; ``report.edges`` is the set of ``(switch_id, lamp_id)`` pairs.

    Raises:
        InvalidInputError: For an unknown strategy, unknown ids, a graph without lamps, or a
            journal that does not match the plan.
        RobotError: Whatever the robot raises propagates; the journal keeps everything learned
            so far and a second call with the same journal resumes.
    """
    from spotlight.affordance.prompts import state_change_prompt

    if strategy not in ("single", "verify"):
        raise InvalidInputError(
            f"strategy: expected 'single' or 'verify', got {strategy!r}", argument="strategy"
        )
    for name, val in (
        ("margin", margin),
        ("max_cycles", max_cycles),
        ("max_attempts", max_attempts),
    ):
        if isinstance(val, bool) or not isinstance(val, int) or val < 1:
            raise InvalidInputError(
                f"{name}: must be a positive integer, got {val!r}", argument=name
            )
    if not isinstance(graph, SceneGraph):
        raise InvalidInputError("graph: expected a SceneGraph", argument="graph")
    check_positive("crop_size_m", crop_size_m)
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
        operate=operate or default_operate,
        strategy=strategy,
        margin=margin,
        max_cycles=max_cycles,
        max_attempts=max_attempts,
        journal=jr,
        views=views if views is not None else plan_lamp_views(graph, lamps),
        crop_size_m=crop_size_m,
        min_crop_px=min_crop_px,
        prompt=prompt or state_change_prompt(),
        switches=switches,
        lamps=lamps,
    )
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
