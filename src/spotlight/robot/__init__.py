"""The one small interface every robot implements, and the outcome of what it did.

The camera vocabulary is one name: :data:`HAND_CAMERA`, what :class:`~spotlight.Pipeline` and
:mod:`~spotlight.explore` capture from; every adapter maps it to its own sources (the simulator
to its hand camera, the Spot adapter to ``hand_color_image`` + ``hand_depth_in_hand_color_frame``)
and answers any other name with an ``InvalidInputError`` listing the names it has.

A robot is anything with these verbs (structural typing: no inheritance needed). The
simulated robot (``spotlight.sim.SimulatedRobot``) and the Spot adapter
(``spotlight.robot.spot.SpotRobot``, extra ``spot``) implement it.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from spotlight._checks import check_finite_number
from spotlight.geometry import HAND_CAMERA, Transform
from spotlight.types import ElementPose, MotionPrimitive, RGBDFrame

__all__ = [
    "HAND_CAMERA",
    "InteractionOutcome",
    "OutcomeStatus",
    "Robot",
    "SE2Pose",
    "SupportsTrajectory",
]


class OutcomeStatus(str, enum.Enum):
    """What happened when the robot was asked to act."""

    SUCCESS = "success"
    UNREACHABLE = "unreachable"  # target outside reach/workspace; nothing moved
    CONTACT_LOST = "contact_lost"  # touched, slipped off, or missed the target
    NO_EFFECT = "no_effect"  # motion completed but the element did not actuate
    STALLED = "stalled"  # the controller stopped before reaching the goal
    CANCELLED = "cancelled"
    TIMEOUT = "timeout"
    FAILED = "failed"  # anything else; see ``reason``


@dataclass(frozen=True, slots=True)
class InteractionOutcome:
    """The result of one robot command.

    Args:
        status: An :class:`OutcomeStatus`.
        reason: Human-readable detail; required for every status but ``SUCCESS``.
        duration_s: Wall or simulated time the command took, seconds.
    """

    status: OutcomeStatus
    reason: str = ""
    duration_s: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", OutcomeStatus(self.status))
        if self.status is not OutcomeStatus.SUCCESS and not self.reason:
            object.__setattr__(self, "reason", self.status.value)

    @property
    def ok(self) -> bool:
        """Whether the status is ``SUCCESS``."""
        return self.status is OutcomeStatus.SUCCESS


@dataclass(frozen=True, slots=True)
class SE2Pose:
    """A planar base pose in the world frame: ``x``, ``y`` (m) and ``yaw`` (rad, about +z)."""

    x: float
    y: float
    yaw: float

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw"):
            object.__setattr__(self, name, check_finite_number(name, getattr(self, name)))

    def to_transform(self, z: float = 0.0) -> Transform:
        """``T_world_body`` with the body at height ``z``."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Transform.from_rt(
            [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], [self.x, self.y, z], "world", "body"
        )


@runtime_checkable
class Robot(Protocol):
    """The verbs the pipeline calls. Every motion returns an :class:`InteractionOutcome`."""

    def capture(self, camera: str) -> RGBDFrame:
        """Capture a registered RGB-D frame (with intrinsics and ``T_world_camera``) from ``camera``."""
        ...

    def move_base(self, pose: SE2Pose, *, timeout_s: float = 30.0) -> InteractionOutcome:
        """Drive the base to a world-frame SE(2) pose."""
        ...

    def move_camera(
        self, T_world_camera: Transform, *, timeout_s: float = 10.0
    ) -> InteractionOutcome:
        """Move the arm so the hand camera reaches a world pose (OpenCV camera frame)."""
        ...

    def execute(
        self, primitive: MotionPrimitive, *, at: ElementPose, timeout_s: float = 15.0
    ) -> InteractionOutcome:
        """Perform a motion primitive on the element whose pose is ``at``."""
        ...

    def stow(self) -> InteractionOutcome:
        """Stow the arm (safe posture)."""
        ...


@runtime_checkable
class SupportsTrajectory(Protocol):
    """An optional capability: drag a grasped handle along gripper waypoints (doors, drawers).

    Check for it with ``isinstance(robot, SupportsTrajectory)``; :class:`Robot` does not
    require it. ``SimulatedRobot`` and ``SpotRobot`` implement it.
    """

    def follow_trajectory(
        self, waypoints: Sequence[Transform], *, timeout_s: float = 30.0
    ) -> InteractionOutcome:
        """Grasp at ``waypoints[0]`` (``T_world_gripper``, x into the handle) and follow the rest.

        ``spotlight.articulated.opening_trajectory(art, include_grasp=True)`` gives such a path.
        """
        ...
