"""Robot helpers: counting wrappers, the default operation, lamp views."""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from spotlight._checks import check_positive
from spotlight._typing import ImageU8
from spotlight.affordance import VLMClient
from spotlight.explore._records import LampView
from spotlight.geometry import Transform, look_at
from spotlight.robot import InteractionOutcome, Robot, SE2Pose
from spotlight.scene_graph import SceneGraph
from spotlight.types import MotionPrimitive, RGBDFrame

__all__ = ["CountingRobot", "CountingVLM", "Counts", "plan_lamp_views"]

logger = logging.getLogger(__name__)


# ---------------------------------------------------------------------------- counting
@dataclass
class Counts:
    """Robot commands, camera captures and VLM requests issued so far."""

    actions: int = 0
    captures: int = 0
    calls: int = 0

    def as_list(self) -> list[int]:
        """``[actions, captures, calls]`` (the journal's ``counts``)."""
        return [self.actions, self.captures, self.calls]


class CountingRobot:
    """A :class:`~spotlight.robot.Robot` that counts every command and capture into ``counts``."""

    def __init__(self, robot: Robot, counts: Counts) -> None:
        self.robot, self.counts = robot, counts

    @property
    def drift(self) -> Any:
        """The drift correction of the wrapped robot, if any."""
        return getattr(self.robot, "drift", None)

    def capture(self, camera: str) -> RGBDFrame:
        self.counts.captures += 1
        return self.robot.capture(camera)

    def move_base(self, pose: SE2Pose, *, timeout_s: float = 30.0) -> InteractionOutcome:
        self.counts.actions += 1
        return self.robot.move_base(pose, timeout_s=timeout_s)

    def move_camera(
        self, T_world_camera: Transform, *, timeout_s: float = 10.0
    ) -> InteractionOutcome:
        self.counts.actions += 1
        return self.robot.move_camera(T_world_camera, timeout_s=timeout_s)

    def execute(
        self, primitive: MotionPrimitive, *, at: Any, timeout_s: float = 15.0
    ) -> InteractionOutcome:
        self.counts.actions += 1
        return self.robot.execute(primitive, at=at, timeout_s=timeout_s)

    def stow(self) -> InteractionOutcome:
        self.counts.actions += 1
        return self.robot.stow()


class CountingVLM:
    """A VLM client that counts its requests into ``counts`` (re-asks included)."""

    def __init__(self, vlm: VLMClient, counts: Counts) -> None:
        self.vlm, self.counts = vlm, counts

    def complete(
        self, prompt: str, images: Sequence[ImageU8], *, schema: Mapping[str, Any] | None = None
    ) -> str:
        """Answer ``prompt`` about ``images`` through the wrapped client."""
        self.counts.calls += 1
        if schema is None:  # as the plain VLMClient call, for clients without ``schema``
            return self.vlm.complete(prompt, images)
        return self.vlm.complete(prompt, images, schema=schema)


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
