"""Pure numpy plans for the motion primitives: which tool poses, forces and gripper moves.

Nothing here needs the SDK; ``_builders`` turns a plan into ``RobotCommand`` protos. Spot's tool
frame has x pointing out of the jaws, z up when the gripper is level.
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from spotlight._typing import Vec3
from spotlight.errors import InvalidInputError
from spotlight.geometry import Transform, as_transform, rotation_about_axis
from spotlight.robot.spot._config import SpotConfig
from spotlight.types import ElementPose, MotionPrimitive, MotionType

__all__ = [
    "PlanStep",
    "PrimitiveKind",
    "PrimitivePlan",
    "StepKind",
    "UnsupportedPrimitiveError",
    "classify_primitive",
    "plan_primitive",
    "plan_trajectory",
    "reach_violations",
    "tool_pose_facing",
]

_PARALLEL_COS = math.cos(math.radians(30.0))  # axis within 30° of the normal: a knob


class UnsupportedPrimitiveError(InvalidInputError):
    """A valid primitive this adapter cannot perform (e.g. a pull, which needs a grasp)."""


class PrimitiveKind(str, enum.Enum):
    """How the adapter performs a primitive."""

    PUSH = "push"  # translation into the surface (buttons, rocker halves)
    TURN = "turn"  # rotation about the surface normal (rotary knob)
    TOGGLE = "toggle"  # rotation about an axis in the surface plane (toggle lever)
    DRAG = "drag"  # grasp a handle and drag it along gripper waypoints (doors, drawers)


class StepKind(str, enum.Enum):
    """One robot command in a plan."""

    GRIPPER = "gripper"
    MOVE = "move"  # Cartesian move of the tool to one pose
    IMPEDANCE = "impedance"  # impedance trajectory with a feed-forward wrench


@dataclass(frozen=True)
class PlanStep:
    """One command of a primitive's plan.

    Attributes:
        kind: What command this is.
        name: Short phase name (``"approach"``, ``"press"``, ``"retreat"`` …).
        poses: World-frame ``T_world_tool`` targets (one for MOVE, the trajectory for IMPEDANCE).
        times_s: Time of each pose after the command starts, seconds.
        wrench: (6,) feed-forward ``[fx, fy, fz, tx, ty, tz]`` in the desired-tool frame.
        open_fraction: Claw opening for GRIPPER steps (0 closed … 1 open).
        contact: Whether the tool is in contact with the element during or after this step
            (used to decide what to undo when a later step fails).
    """

    kind: StepKind
    name: str
    poses: tuple[Transform, ...] = ()
    times_s: tuple[float, ...] = ()
    wrench: tuple[float, float, float, float, float, float] = (0.0,) * 6
    open_fraction: float = 1.0
    contact: bool = False

    @property
    def duration_s(self) -> float:
        """Nominal duration of the step (last trajectory time), seconds; 0 for GRIPPER."""
        return self.times_s[-1] if self.times_s else 0.0


@dataclass(frozen=True)
class PrimitivePlan:
    """The steps that perform one primitive, and the stand-off pose to return to on failure."""

    kind: PrimitiveKind
    steps: tuple[PlanStep, ...]
    retreat: Transform
    reopen_gripper: bool = False
    label: str = ""
    targets: tuple[Transform, ...] = field(default=(), repr=False)

    @property
    def duration_s(self) -> float:
        """Sum of the nominal step durations (gripper steps excluded), seconds."""
        return float(sum(s.duration_s for s in self.steps))


def tool_pose_facing(position: Vec3, x_axis: Vec3, up: Vec3 | None = None) -> Transform:
    """``T_world_tool`` at ``position`` with tool x along ``x_axis`` and tool z as close to up.

    Args:
        position: (3,) tool origin, world frame (m).
        x_axis: (3,) direction the jaws point to (normalised here).
        up: (3,) preferred tool z; world +z by default. When ``x_axis`` is (nearly) vertical
            world +x stands in.
    """
    x = np.asarray(x_axis, dtype=np.float64)
    x = x / np.linalg.norm(x)
    u = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=np.float64)
    z = u - (u @ x) * x
    if np.linalg.norm(z) < 1e-3:
        alt = np.array([1.0, 0.0, 0.0]) if abs(x[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        z = alt - (alt @ x) * x
    z = z / np.linalg.norm(z)
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=1)
    return Transform.from_rt(R, np.asarray(position, dtype=np.float64), "world", "tool")


def _rotated_about(T: Transform, axis: Vec3, origin: Vec3, angle_rad: float) -> Transform:
    """``T`` rotated by ``angle_rad`` about the world line through ``origin`` along ``axis``."""
    R = rotation_about_axis(axis, angle_rad)
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = origin - R @ origin
    return Transform(M @ T.matrix, "world", "tool")


def classify_primitive(primitive: MotionPrimitive, at: ElementPose) -> PrimitiveKind:
    """Decide how a primitive is performed.

    A translation is a push when it moves into the surface (``-axis`` opposes ``at.normal``);
    a rotation about an axis within 30° of the normal is a knob turn, otherwise a toggle.

    Raises:
        UnsupportedPrimitiveError: For a translation that moves away from the surface (a pull).
    """
    n = at.normal
    if primitive.type is MotionType.TRANSLATION:
        if float(primitive.axis @ n) <= 1e-6:  # moving along -axis must go into the surface
            raise UnsupportedPrimitiveError(
                "primitive: a translation away from the surface (a pull) needs a grasp, which the "
                "Spot adapter does not perform",
                argument="primitive",
            )
        return PrimitiveKind.PUSH
    if abs(float(primitive.axis @ n)) >= _PARALLEL_COS:
        return PrimitiveKind.TURN
    return PrimitiveKind.TOGGLE


def plan_primitive(
    primitive: MotionPrimitive, at: ElementPose, config: SpotConfig | None = None
) -> PrimitivePlan:
    """Plan the tool motion for ``primitive`` performed on the element at ``at``.

    Push (authors' ``push_light_switch``): open the claw to ``push_gripper_open_fraction``, move
    to ``push_approach_m`` in front of the contact point, impedance-press to ``push_depth_m``
    past it with ``push_force_n`` along tool x, retreat to ``push_retreat_m``.

    Turn (authors' ``turn_light_switch``): move to ``turn_approach_m`` in front, close the claw,
    impedance move onto the knob and roll ``turn_angle_deg`` about the primitive axis, open,
    retreat ``turn_retreat_m``.

    Toggle: move in front of the lever tip (``toggle_lever_m`` out from the pivot, ``toggle_lead_deg``
    before its rest angle), close the claw, impedance-sweep ``toggle_lead_deg + toggle_angle_deg``
    about the primitive axis through the pivot, retreat along the normal.

    Args:
        primitive: World-frame primitive; ``origin`` is the contact point (push), the knob
            centre (turn) or the lever pivot (toggle).
        at: The element's pose; its normal sets the approach direction.
        config: Parameters; defaults to ``SpotConfig()``.

    Returns:
        A :class:`PrimitivePlan` whose poses are ``T_world_tool``.

    Raises:
        UnsupportedPrimitiveError: For a pull.
        InvalidInputError: If ``primitive`` or ``at`` have the wrong type.
    """
    if not isinstance(primitive, MotionPrimitive):
        raise InvalidInputError("primitive: expected a MotionPrimitive", argument="primitive")
    if not isinstance(at, ElementPose):
        raise InvalidInputError("at: expected an ElementPose", argument="at")
    cfg = config if config is not None else SpotConfig()
    kind = classify_primitive(primitive, at)
    offset = np.array([0.0, 0.0, cfg.contact_offset_z_m])
    if kind is PrimitiveKind.PUSH:
        return _plan_push(primitive, cfg, offset)
    if kind is PrimitiveKind.TURN:
        return _plan_turn(primitive, at, cfg, offset)
    return _plan_toggle(primitive, at, cfg, offset)


def _plan_push(p: MotionPrimitive, cfg: SpotConfig, offset: Vec3) -> PrimitivePlan:
    d = -p.axis  # push direction, into the surface
    contact = p.origin + offset
    approach = tool_pose_facing(contact - cfg.push_approach_m * d, d)
    pressed = tool_pose_facing(contact + cfg.push_depth_m * d, d)
    retreat = tool_pose_facing(contact - cfg.push_retreat_m * d, d)
    steps = (
        PlanStep(StepKind.GRIPPER, "open", open_fraction=cfg.push_gripper_open_fraction),
        PlanStep(StepKind.MOVE, "approach", (approach,), (cfg.arm_move_duration_s,)),
        PlanStep(
            StepKind.IMPEDANCE,
            "press",
            (pressed,),
            (cfg.push_duration_s,),
            wrench=(cfg.push_force_n, 0.0, 0.0, 0.0, 0.0, 0.0),
            contact=True,
        ),
        PlanStep(StepKind.MOVE, "retreat", (retreat,), (cfg.arm_move_duration_s,)),
    )
    return PrimitivePlan(
        PrimitiveKind.PUSH, steps, retreat, label=p.label, targets=(approach, pressed, retreat)
    )


def _plan_turn(p: MotionPrimitive, at: ElementPose, cfg: SpotConfig, offset: Vec3) -> PrimitivePlan:
    n = at.normal
    centre = p.origin + offset
    grip = tool_pose_facing(centre, -n)
    approach = tool_pose_facing(centre + cfg.turn_approach_m * n, -n)
    turned = _rotated_about(grip, p.axis, centre, math.radians(cfg.turn_angle_deg))
    retreat = tool_pose_facing(centre + cfg.turn_retreat_m * n, -n)
    settle = min(1.0, cfg.turn_duration_s / 4)
    steps = (
        PlanStep(StepKind.MOVE, "approach", (approach,), (cfg.arm_move_duration_s,)),
        PlanStep(StepKind.GRIPPER, "close", open_fraction=0.0),
        PlanStep(
            StepKind.IMPEDANCE,
            "turn",
            (grip, turned),
            (settle, cfg.turn_duration_s),
            contact=True,
        ),
        PlanStep(StepKind.GRIPPER, "open", open_fraction=1.0, contact=True),
        PlanStep(StepKind.MOVE, "retreat", (retreat,), (cfg.arm_move_duration_s,)),
    )
    return PrimitivePlan(
        PrimitiveKind.TURN,
        steps,
        retreat,
        reopen_gripper=True,
        label=p.label,
        targets=(approach, grip, turned, retreat),
    )


def _plan_toggle(
    p: MotionPrimitive, at: ElementPose, cfg: SpotConfig, offset: Vec3
) -> PrimitivePlan:
    n = at.normal
    pivot = p.origin + offset
    axis = p.axis - (p.axis @ n) * n  # keep the axis in the surface plane
    axis = axis / np.linalg.norm(axis)
    tip = tool_pose_facing(pivot + cfg.toggle_lever_m * n, -n)
    lead = math.radians(cfg.toggle_lead_deg)
    sweep = math.radians(cfg.toggle_angle_deg)
    start = _rotated_about(tip, axis, pivot, -lead)
    # Stand off along the normal from the start pose, keeping its orientation.
    a_m = start.matrix.copy()
    a_m[:3, 3] = a_m[:3, 3] + cfg.toggle_approach_m * n
    approach = Transform(a_m, "world", "tool")
    n_pts = 4
    angles = np.linspace(-lead, sweep, n_pts + 1)[1:]
    times = tuple(float(t) for t in np.linspace(0.0, cfg.toggle_duration_s, n_pts + 1)[1:])
    sweep_poses = tuple(_rotated_about(tip, axis, pivot, float(a)) for a in angles)
    r_m = sweep_poses[-1].matrix.copy()
    r_m[:3, 3] = r_m[:3, 3] + cfg.toggle_retreat_m * n
    retreat = Transform(r_m, "world", "tool")
    steps = (
        PlanStep(StepKind.GRIPPER, "close", open_fraction=0.0),
        PlanStep(StepKind.MOVE, "approach", (approach,), (cfg.arm_move_duration_s,)),
        PlanStep(StepKind.MOVE, "contact", (start,), (cfg.arm_move_duration_s,), contact=True),
        PlanStep(StepKind.IMPEDANCE, "sweep", sweep_poses, times, contact=True),
        PlanStep(StepKind.MOVE, "retreat", (retreat,), (cfg.arm_move_duration_s,)),
    )
    return PrimitivePlan(
        PrimitiveKind.TOGGLE,
        steps,
        retreat,
        label=p.label,
        targets=(approach, start, *sweep_poses, retreat),
    )


def _backed_off(T: Transform, distance: float) -> Transform:
    """``T`` moved ``distance`` m back along its own x axis (out of the jaws' way)."""
    M = T.matrix.copy()
    M[:3, 3] = M[:3, 3] - distance * M[:3, 0]
    return Transform(M, "world", "tool")


def plan_trajectory(waypoints: Sequence[Transform], cfg: SpotConfig) -> PrimitivePlan:
    """The plan of a grasp-and-drag along ``T_world_tool`` ``waypoints`` (the grasp first).

    Open the claw, approach ``turn_approach_m`` behind the grasp, reach it, close the claw, follow
    the remaining waypoints as one compliant impedance trajectory (no feed-forward wrench, so the
    door or drawer steers the tool) at ``trajectory_speed_mps``, release and retreat
    ``turn_retreat_m`` along the tool's x axis. The tool frame is
    :func:`spotlight.articulated.gripper_frame`'s (x into the handle, z up at zero roll).

    Raises:
        InvalidInputError: Fewer than 2 waypoints or a non-rigid one.
    """
    if isinstance(waypoints, (str, bytes)) or not isinstance(waypoints, Sequence):
        raise InvalidInputError("waypoints: expected a sequence of poses", argument="waypoints")
    poses = [
        Transform(as_transform(w, f"waypoints[{k}]").matrix, "world", "tool")
        for k, w in enumerate(waypoints)
    ]
    if len(poses) < 2:
        raise InvalidInputError(
            f"waypoints: need the grasp pose and at least one more, got {len(poses)}",
            argument="waypoints",
        )
    approach = _backed_off(poses[0], cfg.turn_approach_m)
    retreat = _backed_off(poses[-1], cfg.turn_retreat_m)
    segments = [
        float(np.linalg.norm(b.translation - a.translation)) for a, b in itertools.pairwise(poses)
    ]
    # at least 50 ms per segment, so the impedance trajectory's times strictly increase
    times = tuple(
        float(t) for t in np.cumsum(np.maximum(np.array(segments) / cfg.trajectory_speed_mps, 0.05))
    )
    move = cfg.arm_move_duration_s
    steps = (
        PlanStep(StepKind.GRIPPER, "open", open_fraction=1.0),
        PlanStep(StepKind.MOVE, "approach", (approach,), (move,)),
        PlanStep(StepKind.MOVE, "reach", (poses[0],), (move,)),
        PlanStep(StepKind.GRIPPER, "grasp", open_fraction=0.0, contact=True),
        PlanStep(StepKind.IMPEDANCE, "drag", tuple(poses[1:]), times, contact=True),
        PlanStep(StepKind.GRIPPER, "release", open_fraction=1.0, contact=True),
        PlanStep(StepKind.MOVE, "retreat", (retreat,), (move,)),
    )
    return PrimitivePlan(
        PrimitiveKind.DRAG,
        steps,
        retreat,
        reopen_gripper=True,
        label="trajectory",
        targets=(approach, *poses, retreat),
    )


def reach_violations(
    targets: Sequence[Transform],
    T_world_body: Transform,
    *,
    shoulder_in_body: Sequence[float],
    min_reach_m: float,
    max_reach_m: float,
) -> list[str]:
    """Describe every target whose tool position lies outside the arm's reach shell.

    Args:
        targets: ``T_world_tool`` poses.
        T_world_body: The body pose now, world frame.
        shoulder_in_body: (3,) arm base in the body frame (m).
        min_reach_m: Inner radius of the shell around the shoulder (m).
        max_reach_m: Outer radius (m).

    Returns:
        One message per violating target (empty when all are reachable).
    """
    shoulder = T_world_body.apply(np.asarray(shoulder_in_body, dtype=np.float64))
    out: list[str] = []
    for i, T in enumerate(targets):
        dist = float(np.linalg.norm(T.translation - shoulder))
        if not (min_reach_m <= dist <= max_reach_m):
            out.append(
                f"target {i} at {np.round(T.translation, 3).tolist()} is {dist:.3f} m from the "
                f"shoulder (reach {min_reach_m:.2f}-{max_reach_m:.2f} m)"
            )
    return out
