"""The exploration state machine: observe, operate, ask, vote, replay the journal."""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from spotlight._typing import ImageU8
from spotlight.errors import InvalidInputError, VLMError, VLMResponseError
from spotlight.explore._records import (
    _VLM,
    InteractionRecord,
    LampView,
    OperateFn,
    Strategy,
    Verdict,
)
from spotlight.explore._robot import _Counter, _CountingRobot, _Journal
from spotlight.robot import InteractionOutcome, OutcomeStatus, Robot
from spotlight.robot.motion import DriftCorrectedRobot, DriftCorrection
from spotlight.scene_graph import OrientedBox, SceneGraph, SceneNode
from spotlight.types import BBox, RGBDFrame

__all__ = ["_CHANGED", "_Explorer", "_NoViewError", "_Obs", "match_exposure"]

logger = logging.getLogger(__name__)

# ---------------------------------------------------------------------------- exploration
_CHANGED = ("off_to_on", "on_to_off")


@dataclass
class _Obs:
    frame_id: str
    image: ImageU8 | None  # None: known from the journal only (must be re-observed)
    fresh: bool
    full: ImageU8 | None = None  # the whole frame (for the photometric pre-check)
    region: BBox | None = None  # the lamp's box in ``full``, grown by the search margin
    geometry: tuple[float, float, float] | None = None  # predicted (u, v, half crop side)
    frame: RGBDFrame | None = None
    lamp_id: str = ""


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
        crop_size_m: float | None,
        crop_scale: float,
        min_crop_px: int,
        prompt: str,
        switches: list[SceneNode],
        lamps: list[str],
        correct_drift: bool = True,
        precheck_threshold: float | None = None,
    ) -> None:
        self.precheck_threshold = precheck_threshold
        self.search_margin = 0.25
        self.photometric: list[tuple[float, float]] = []
        self.graph, self.operate, self.strategy = graph, operate, strategy
        self.margin, self.max_cycles, self.max_attempts = margin, max_cycles, max_attempts
        self.journal, self.views, self.prompt = journal, dict(views), prompt
        self.crop_size_m, self.crop_scale, self.min_crop_px = crop_size_m, crop_scale, min_crop_px
        self.switches, self.lamps = switches, lamps
        self.drift = DriftCorrection()
        self.c = _Counter(DriftCorrectedRobot(robot, self.drift) if correct_drift else robot, vlm)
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

    def _crop_geometry(
        self, frame: RGBDFrame, lamp: SceneNode
    ) -> tuple[float, float, float] | None:
        """(u, v, half side) in pixels of the lamp crop, or None when the lamp is behind."""
        K = frame.intrinsics
        p_cam = frame.T_world_camera.inverse().apply(lamp.position)
        if p_cam[2] <= 0.05:
            return None
        uv = K.project(p_cam[None, :])[0]
        side = self.crop_size_m
        if side is None:
            side = 0.8 if lamp.box is None else self.crop_scale * float(lamp.box.extent.max())
        half = max(self.min_crop_px / 2, K.fx * side / 2 / p_cam[2])
        return float(uv[0]), float(uv[1]), float(half)

    @staticmethod
    def _cut(rgb: ImageU8, u: float, v: float, half: float) -> ImageU8:
        """A square of side ``2 half + 1`` px about (u, v), shifted inside the image."""
        H, W = rgb.shape[:2]
        side = min(int(2 * half) + 1, W, H)
        if side < 8:
            return rgb
        x0 = min(max(0, round(u - side / 2)), W - side)
        y0 = min(max(0, round(v - side / 2)), H - side)
        return np.ascontiguousarray(rgb[y0 : y0 + side, x0 : x0 + side])

    def _lamp_crop(self, frame: RGBDFrame, lamp: SceneNode) -> ImageU8:
        geo = self._crop_geometry(frame, lamp)
        return frame.rgb if geo is None else self._cut(frame.rgb, *geo)

    def glow_centre(self, obs: _Obs, mask: np.ndarray | None = None) -> tuple[float, float] | None:
        """Where the lamp glows in one observation, or ``None`` (not glowing, or no frame).

        The map (and the drift estimate) can put the lamp some centimetres off, and two
        observations from the same planned view differ by the drift in between; so each crop is
        centred on its own frame's glow: the saturated pixels whose depth puts them at the
        lamp's height (± half its box and 8 cm) and within its radius plus ``search_margin``
        plus 0.15 m of it horizontally (a drift is horizontal), the front-most of them (the
        shade, not the wall it lights up behind it).
        """
        f = obs.frame
        if f is None or obs.region is None or not obs.lamp_id:
            return None
        lamp = self.graph.node(obs.lamp_id)
        r = obs.region
        H, W = f.shape
        x0, y0 = max(0, int(r.x1)), max(0, int(r.y1))
        x1, y1 = min(W, int(np.ceil(r.x2))), min(H, int(np.ceil(r.y2)))
        if x1 - x0 < 2 or y1 - y0 < 2:
            return None
        glow = (f.rgb[y0:y1, x0:x1].min(axis=2) >= 240) if mask is None else mask[y0:y1, x0:x1]
        z = f.depth[y0:y1, x0:x1].astype(np.float64)
        ii, jj = np.nonzero(glow & np.isfinite(z) & (z > 0))
        if len(ii) < 4:
            return None
        K = f.intrinsics
        zz = z[ii, jj]
        u, v = jj + x0, ii + y0
        pc = np.stack([(u - K.cx) * zz / K.fx, (v - K.cy) * zz / K.fy, zz], axis=1)
        pw = f.T_world_camera.apply(pc)
        ext = np.array([0.3, 0.3, 0.2]) if lamp.box is None else lamp.box.extent
        rad = 0.5 * float(ext[:2].max())
        # a base drift moves things horizontally only: loose across, tight in height
        dxy = np.linalg.norm(pw[:, :2] - lamp.position[:2], axis=1)
        near = (dxy <= rad + self.search_margin + 0.15) & (
            np.abs(pw[:, 2] - lamp.position[2]) <= 0.5 * float(ext[2]) + 0.08
        )
        if near.sum() < 4:
            return None
        # the shade is in front of the wall it lights: keep the front-most glow
        zn = zz[near]
        front = zn <= np.percentile(zn, 5) + 2.4 * rad
        return float(u[near][front].mean()), float(v[near][front].mean())

    def pair_crops(self, before: _Obs, after: _Obs) -> tuple[ImageU8, ImageU8]:
        """Crops of one lamp before/after, each centred on its own glow (:meth:`glow_centre`).

        A crop whose frame shows no glow is centred on the lamp's predicted place; both crops
        have the same size (the after one's).
        """
        assert before.image is not None
        assert after.image is not None
        if before.full is None or after.full is None or after.geometry is None:
            return before.image, after.image
        half = after.geometry[2]
        cb, ca = self.glow_centre(before), self.glow_centre(after)
        if cb is not None and ca is not None and before.full.shape == after.full.shape:
            # on in both: align the frames and keep what glows in both (the shade; a wall
            # saturates only at the brighter exposure)
            g0, g1 = _edges(before.full), _edges(after.full)
            win = cv2.createHanningWindow((g0.shape[1], g0.shape[0]), cv2.CV_32F)
            (dx, dy), response = cv2.phaseCorrelate(g0, g1, win)
            own = (ca[0] - cb[0], ca[1] - cb[1])
            agree = math.hypot(dx - own[0], dy - own[1]) < 0.3 * half
            if (agree or response > 0.2) and abs(dx) < half and abs(dy) < half:
                H, W = g0.shape
                M = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]], np.float32)
                gb = (before.full.min(axis=2) >= 240).astype(np.uint8)
                moved = cv2.warpAffine(gb, M, (W, H), flags=cv2.INTER_NEAREST) > 0
                c = self.glow_centre(after, mask=moved & (after.full.min(axis=2) >= 240))
                if c is not None:
                    ca, cb = c, (c[0] - dx, c[1] - dy)
        out: list[ImageU8] = []
        for o, img, c in ((before, before.image, cb), (after, after.image, ca)):
            assert o.full is not None
            if c is None and o.geometry is not None:
                c = (o.geometry[0], o.geometry[1])
            out.append(img if c is None else self._cut(o.full, c[0], c[1], half))
        return out[0], out[1]

    def _lamp_region(self, frame: RGBDFrame, lamp: SceneNode) -> BBox | None:
        """The lamp's box, grown by ``search_margin`` m (the residual drift), in the frame."""
        if lamp.box is None:
            return None
        b = lamp.box
        grow = 2 * self.search_margin
        pts = OrientedBox(b.center, b.extent + grow, b.R_world_box).corners()
        p_cam = frame.T_world_camera.inverse().apply(pts)
        if np.any(p_cam[:, 2] <= 0.05):
            return None
        uv = frame.intrinsics.project(p_cam)
        H, W = frame.shape
        x1, y1 = max(0.0, float(uv[:, 0].min())), max(0.0, float(uv[:, 1].min()))
        x2, y2 = min(float(W), float(uv[:, 0].max())), min(float(H), float(uv[:, 1].max()))
        if x2 - x1 < 2 or y2 - y1 < 2:
            return None
        return BBox(x1, y1, x2, y2)

    def exposure_gain(self, before: _Obs, after: _Obs) -> float | None:
        """Exposure ratio after/before, or None without full frames.

        The median luminance of the full frames outside the lamp's search region (unsaturated
        pixels), clipped to [0.6, 1.6] (what exposure jitter explains); a crop's own border is
        lit by the lamp and would compensate the change away.
        """
        if before.full is None or after.full is None:
            return None
        lb, la = _outside(before), _outside(after)
        if lb.size < 16 or la.size < 16 or float(np.median(lb)) <= 1.0:
            return None
        return float(np.clip(np.median(la) / np.median(lb), 0.6, 1.6))

    def precheck(self, crop_before: ImageU8, crop_after: ImageU8) -> bool | None:
        """False when the photometric pre-check finds no change in the exposure-matched crops.

        :func:`spotlight.affordance.photometric_change` without a region (the crops are already
        matched; pixels clipped in both count as unchanged).
        """
        from spotlight.affordance import photometric_change

        if self.precheck_threshold is None or crop_before.shape != crop_after.shape:
            return None
        pc = photometric_change(crop_before, crop_after, None, threshold=self.precheck_threshold)
        self.photometric.append((pc.delta, pc.changed_fraction))
        return bool(pc.changed)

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
        r = max(8, int(K.fx * 0.3 / p_cam[2]))  # the view around the lamp must hold depth
        around = frame.depth[max(0, i - r) : i + r + 1, max(0, j - r) : j + r + 1]
        if np.mean(np.isfinite(around) & (around > 0)) < 0.3:
            return False  # a camera inside geometry or facing nothing
        patch = frame.depth[max(0, i - 3) : i + 4, max(0, j - 3) : j + 4]
        good = patch[np.isfinite(patch) & (patch > 0)]
        if good.size == 0:
            return True  # nothing measured at the lamp itself (e.g. a bright shade)
        return bool(np.median(good) > p_cam[2] - 0.35)

    def observe(self, lamp_id: str) -> _Obs:
        lamp = self.graph.node(lamp_id)
        known = self.view_ok.get(lamp_id)
        candidates = list(self.views.get(lamp_id, ()))
        if known is not None:  # the view that worked before first, then the others
            candidates = [known] + [v for v in candidates if v is not known]
        if not candidates:
            raise InvalidInputError(f"views: no view of lamp {lamp_id!r}", argument="views")
        frame: RGBDFrame | None = None
        for view in candidates:
            if view.base is not None and not self.c.move_base(view.base).ok:
                continue
            if not self.c.move_camera(view.T_world_camera).ok:
                continue
            frame = self.c.capture()
            if self._view_ok(frame, lamp):
                self.view_ok[lamp_id] = view
                break
            frame = None
        if frame is None:
            raise _NoViewError(lamp_id)
        obs = _Obs(
            f"obs-{self.n_obs:04d}",
            self._lamp_crop(frame, lamp),
            True,
            frame.rgb,
            self._lamp_region(frame, lamp),
            self._crop_geometry(frame, lamp),
            frame,
            lamp_id,
        )
        self.n_obs += 1
        self.obs[lamp_id] = obs
        self.journal.append(
            {"type": "observe", "id": obs.frame_id, "lamp": lamp_id, "counts": self._counts()}
        )
        self.timeline.append({"event": "observe", "lamp": lamp_id, "frame": obs.frame_id})
        return obs

    def _observe_or_skip(self, lamp_id: str) -> _Obs | None:
        """Observe; a lamp seen before but not now (e.g. every view blocked) is skipped."""
        try:
            return self.observe(lamp_id)
        except _NoViewError:
            if lamp_id not in self.view_ok:
                raise
            logger.warning("lamp %s: no view works now; skipped for this interaction", lamp_id)
            self.obs.pop(lamp_id, None)
            self.timeline.append({"event": "observe_failed", "lamp": lamp_id})
            return None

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
                    s,
                    j,
                    rec.id,
                    v["lamp"],
                    v["change"],
                    v["before"],
                    v["after"],
                    journal=False,
                    source=v.get("source", "vlm"),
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
        seen = []
        for lamp in watch:
            known = self.obs.get(lamp)
            stale = known is None or not known.fresh or known.image is None
            if stale and self._observe_or_skip(lamp) is None:
                continue
            seen.append(lamp)
        watch = seen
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
            got = self._observe_or_skip(lamp)
            if got is None:
                continue
            after = got
            b = before[lamp]
            assert b.image is not None  # observed in this run
            assert after.image is not None
            cb, ca = match_exposure(*self.pair_crops(b, after), gain=self.exposure_gain(b, after))
            if self.precheck(cb, ca) is False:
                change, source = "no_change", "photometric"
            else:
                change, source = self.ask(cb, ca), "vlm"
            self._record_verdict(
                s, j, op_id, lamp, change, b.frame_id, after.frame_id, journal=True, source=source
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
        source: str = "vlm",
    ) -> None:
        v = Verdict(op_id, s.id, j, lamp, change, before, after, source)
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
                    "source": source,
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


def _outside(obs: _Obs) -> np.ndarray:
    """Luminance of a full frame outside the lamp's search region, unsaturated pixels only."""
    assert obs.full is not None
    lum = obs.full.astype(np.float32).mean(axis=2)
    mask = lum < 235
    if obs.region is not None:
        r = obs.region
        mask[max(0, int(r.y1)) : int(np.ceil(r.y2)), max(0, int(r.x1)) : int(np.ceil(r.x2))] = False
    out: np.ndarray = lum[mask]
    return out


def _edges(image: ImageU8) -> np.ndarray:
    """Gradient magnitude of the log luminance (exposure changes cancel), float32."""
    g = np.log1p(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float32))
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
    out: np.ndarray = cv2.magnitude(gx, gy)
    return out


def _ring(image: ImageU8, width: float = 0.15) -> np.ndarray:
    """Luminance of the crop's border ring (the background around a centred lamp)."""
    lum = image.astype(np.float32).mean(axis=2)
    h, w = lum.shape
    bh, bw = max(1, int(h * width)), max(1, int(w * width))
    mask = np.ones((h, w), bool)
    mask[bh : h - bh, bw : w - bw] = False
    vals = lum[mask]
    out: np.ndarray = vals[vals < 235]  # clipped pixels carry no exposure information
    return out


def match_exposure(
    before: ImageU8, after: ImageU8, *, gain: float | None = None
) -> tuple[ImageU8, ImageU8]:
    """Brighten the darker of two crops so that both have the same exposure.

    ``gain`` is the exposure ratio after/before (e.g. from the full frames); without it, the
    ratio of the median luminance of the crops' border rings (the lamp sits in the middle).
    Only the darker image is scaled up, so pixels that glow in either image keep glowing and
    nothing saturated is dimmed. Ratios beyond 1.6 (a real change of the room's light rather
    than exposure) are capped.
    """
    if gain is None:
        rb, ra = _ring(before), _ring(after)
        if rb.size < 16 or ra.size < 16:
            return before, after
        mb, ma = float(np.median(rb)), float(np.median(ra))
        if mb < 1.0 or ma < 1.0:
            return before, after
    else:
        mb, ma = 1.0, float(gain)
    if ma == mb:
        return before, after
    gain = min(max(mb, ma) / min(mb, ma), 1.6)

    def up(img: ImageU8) -> ImageU8:
        out: ImageU8 = np.clip(img.astype(np.float32) * gain + 0.5, 0, 255).astype(np.uint8)
        return out

    return (up(before), after) if mb < ma else (before, up(after))


class _NoViewError(Exception):
    def __init__(self, lamp_id: str) -> None:
        super().__init__(lamp_id)
        self.lamp_id = lamp_id
