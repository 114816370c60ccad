"""Robot helpers (counting, default operation, lamp views) and the append-only journal."""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from spotlight._checks import check_positive
from spotlight._typing import ImageU8
from spotlight.errors import InvalidInputError
from spotlight.explore._records import _VLM, JOURNAL_VERSION, LampView
from spotlight.geometry import HAND_CAMERA, Transform, look_at
from spotlight.robot import InteractionOutcome, Robot, SE2Pose
from spotlight.scene_graph import SceneGraph
from spotlight.types import MotionPrimitive, RGBDFrame

__all__ = ["_Counter", "_CountingRobot", "_Journal", "plan_lamp_views"]

logger = logging.getLogger(__name__)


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

    @property
    def drift(self) -> Any:
        """The drift correction of the wrapped robot, if any."""
        return getattr(self._c.robot, "drift", None)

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


def plan_lamp_views(
    graph: SceneGraph,
    lamp_ids: Sequence[str] | None = None,
    *,
    distance: float = 1.6,
    camera_height: float = 1.3,
    n_candidates: int = 16,
) -> dict[str, list[LampView]]:
    """Candidate views of each lamp, best first.

    Candidates stand on circles of radius ``distance`` (then 0.65× and 1.4× that) around the lamp, the hand camera at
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
        for dist in (d, 0.75 * d, 1.25 * d, 1.5 * d, 1.9 * d):
            for k in range(n_candidates):
                a = 2 * math.pi * (k + 0.5 * (dist != d)) / n_candidates
                direction = np.array([math.cos(a), math.sin(a)])
                base_xy = c[:2] + dist * direction
                eye_xy = c[:2] + max(dist - 0.45, 0.3) * direction
                eye = np.array([eye_xy[0], eye_xy[1], h])
                yaw = math.atan2(c[1] - base_xy[1], c[0] - base_xy[0])
                view = LampView(
                    lid, SE2Pose(float(base_xy[0]), float(base_xy[1]), yaw), look_at(eye, c)
                )
                score = abs(dist - d) * 2.0 + float(np.linalg.norm(eye_xy - room[:2]))
                views.append((score, view))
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
