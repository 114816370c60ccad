"""The default ``operate`` of wiring discovery: :meth:`Pipeline.actuate` with a memory per switch.

A mobile robot's localisation drifts between base motions, so a switch pose stored in the scene
graph (the map) and the robot's current believed frame disagree by the drift; executing the
stored primitives directly then misses small buttons. :meth:`spotlight.Pipeline.actuate` drives
in front of the switch (clear of the graph's furniture), re-finds it with the detector, moves the
primitive by the offset and executes it. This module adds what discovery needs across calls: the
base pose that worked for each switch is tried first next time, and a switch for which no base
pose worked is not searched again.
"""

from __future__ import annotations

import logging

from spotlight.pipeline import Pipeline
from spotlight.robot import InteractionOutcome, OutcomeStatus, Robot, SE2Pose
from spotlight.robot.motion import DriftCorrection
from spotlight.scene_graph import NodeKind, OrientedBox, SceneGraph, SceneNode
from spotlight.types import MotionPrimitive

__all__ = ["PipelineOperate", "graph_obstacles", "pipeline_operate"]

logger = logging.getLogger(__name__)


def graph_obstacles(graph: SceneGraph, *, max_bottom: float = 0.5) -> tuple[OrientedBox, ...]:
    """The boxes of the graph's objects whose bottom is below ``max_bottom`` m (what a base hits)."""
    return tuple(
        n.box
        for n in graph
        if n.kind is NodeKind.OBJECT
        and n.box is not None
        and float(n.box.corners()[:, 2].min()) <= max_bottom
    )


class PipelineOperate:
    """``operate(robot, switch, primitive) -> InteractionOutcome`` through :meth:`Pipeline.actuate`.

    Made by :func:`pipeline_operate`; remembers per switch the base pose that worked (tried
    first next time) and the switches no base pose reached (not searched again).
    """

    def __init__(
        self,
        pipeline: Pipeline,
        obstacles: tuple[OrientedBox, ...] = (),
        drift: DriftCorrection | None = None,
    ) -> None:
        self.pipeline, self.obstacles, self.drift = pipeline, obstacles, drift
        self.bases: dict[str, SE2Pose] = {}
        self.unreachable: dict[str, str] = {}
        self.offsets: dict[str, float] = {}

    def __call__(
        self, robot: Robot, switch: SceneNode, primitive: MotionPrimitive
    ) -> InteractionOutcome:
        """Drive to the switch, re-find it, execute ``primitive`` (moved by the offset), stow."""
        if switch.pose is None:
            return InteractionOutcome(OutcomeStatus.FAILED, f"switch {switch.id!r} has no pose")
        if switch.id in self.unreachable:
            return InteractionOutcome(
                OutcomeStatus.UNREACHABLE, f"{switch.id}: {self.unreachable[switch.id]} (before)"
            )
        known = self.bases.get(switch.id)
        result = self.pipeline.actuate(
            robot,
            switch.pose,
            primitive,
            obstacles=self.obstacles,
            bases=() if known is None else (known,),
            drift=self.drift,
        )
        if result.offset is not None:
            self.offsets[switch.id] = result.offset
        if result.outcome.status is OutcomeStatus.UNREACHABLE:
            if known is None:
                self.unreachable[switch.id] = result.outcome.reason
        elif result.base is not None:
            self.bases[switch.id] = result.base
        return result.outcome


def pipeline_operate(
    pipeline: Pipeline, graph: SceneGraph, *, drift: DriftCorrection | None = None
) -> PipelineOperate:
    """The ``operate`` :func:`~spotlight.explore.discover_wiring` uses: ``pipeline`` around ``graph``'s furniture.

    Args:
        pipeline: The pipeline whose :meth:`~spotlight.Pipeline.actuate` operates each switch.
        graph: Its low objects are the obstacles base poses avoid (:func:`graph_obstacles`).
        drift: Corrected by every re-found switch (pass the robot's
            :class:`~spotlight.robot.motion.DriftCorrection` when commands go through its
            :class:`~spotlight.robot.motion.DriftCorrectedRobot`).
    """
    return PipelineOperate(pipeline, graph_obstacles(graph), drift)
