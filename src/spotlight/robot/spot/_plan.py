"""Pure numpy plans for the motion primitives: which tool poses, forces and gripper moves.

Nothing here needs the SDK; ``_builders`` turns a plan into ``RobotCommand`` protos. Spot's tool
frame has x pointing out of the jaws, z up when the gripper is level; presses, turns and toggles
place the lower jaw's tip (``SpotConfig.wrist_tform_tool_m``), grasps the ``hand`` frame between
the jaws (``wrist_tform_hand_m``).
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from spotlight._typing import Vec3
from spotlight.articulated import gripper_frame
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
    "turn_about_tool_x",
]

_PARALLEL_COS = math.cos(math.radians(30.0))  # axis within 30° of the normal: a knob
_HINGE_M = 0.10  # a rotation axis this far from the element is a door's hinge, not a lever's pivot


class UnsupportedPrimitiveError(InvalidInputError):
    """A valid primitive this adapter cannot perform (e.g. a translation along the surface)."""


class PrimitiveKind(str, enum.Enum):
    """How the adapter performs a primitive."""

    PUSH = "push"  # translation into the surface (buttons, rocker halves)
    TURN = "turn"  # rotation about the surface normal (rotary knob)
    TOGGLE = "toggle"  # rotation about an axis in the surface plane (toggle lever)
    DRAG = "drag"  # grasp a handle and drag it along gripper waypoints (doors, drawers)
    PULL = "pull"  # a drawer pull: a translation away from the surface, performed as a drag
    SWING = "swing"  # a door swing: a rotation about a hinge away from the handle, as a drag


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
        gripper: A claw opening sent with a MOVE in the same synchronized command (``None``:
            the claw is left as it is).
        push_stiffness: Stiffness along tool x for an IMPEDANCE step (``None``: the config's).
        check: What the feedback must show: ``"press"`` (resistance met, else ``NO_EFFECT``),
            ``"turn"`` (resistance met and kept, else ``NO_EFFECT`` / ``CONTACT_LOST``),
            ``"grasp"`` (the claw closed on something, else ``CONTACT_LOST``), ``"hold"`` (still
            holding after the step, else ``CONTACT_LOST``), or ``""``.
    """

    kind: StepKind
    name: str
    poses: tuple[Transform, ...] = ()
    times_s: tuple[float, ...] = ()
    wrench: tuple[float, float, float, float, float, float] = (0.0,) * 6
    open_fraction: float = 1.0
    contact: bool = False
    gripper: float | None = None
    push_stiffness: float | None = None
    check: str = ""

    @property
    def duration_s(self) -> float:
        """Nominal duration of the motion (last trajectory time), seconds; 0 for GRIPPER."""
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
    tool: str = "tip"  # "tip" (lower jaw tip) or "hand" (between the jaws, for grasps)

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

    A translation is a push when it moves into the surface (``-axis`` opposes ``at.normal``) and
    a drawer pull when it moves away from it. A rotation about an axis within 30° of the normal
    is a knob turn; about another axis through a point more than 10 cm from the element (off
    the axis) a door swing about that hinge; otherwise a toggle about a lever's pivot.

    Raises:
        UnsupportedPrimitiveError: For a translation along the surface.
    """
    n = at.normal
    if primitive.type is MotionType.TRANSLATION:
        along = float(primitive.axis @ n)
        if abs(along) <= 1e-6:
            raise UnsupportedPrimitiveError(
                "primitive: a translation along the surface is neither a press nor a pull",
                argument="primitive",
            )
        return PrimitiveKind.PUSH if along > 0 else PrimitiveKind.PULL
    if abs(float(primitive.axis @ n)) >= _PARALLEL_COS:
        return PrimitiveKind.TURN
    offset = at.center - primitive.origin
    off_axis = offset - (offset @ primitive.axis) * primitive.axis
    if float(np.linalg.norm(off_axis)) > _HINGE_M:
        return PrimitiveKind.SWING
    return PrimitiveKind.TOGGLE


def plan_primitive(
    primitive: MotionPrimitive, at: ElementPose, config: SpotConfig | None = None
) -> PrimitivePlan:
    """Plan the tool motion for ``primitive`` performed on the element at ``at``.

    Push (authors' ``push_light_switch``): move the jaw tip to ``push_approach_m`` in front of the
    contact point while the claw opens to ``push_gripper_open_fraction``, impedance-press towards
    ``push_depth_m`` past it (``push_force_n`` on the plate at the surface: feed-forward plus the
    soft ``push_stiffness_n_per_m`` spring), retreat to ``push_retreat_m``.

    Turn (authors' ``turn_light_switch``): move to ``turn_approach_m`` in front while the claw
    closes to a fist, impedance move onto the knob (``turn_depth_m`` past its face) and roll
    ``turn_angle_deg`` right-handed about the approach axis (tool x, into the surface: the
    authors' +70°, whatever the sign of the primitive's axis), retreat ``turn_retreat_m``.

    Toggle: move in front of the lever tip (``toggle_lever_m`` out from the pivot, ``toggle_lead_deg``
    before its rest angle) with the claw closed, impedance-sweep ``toggle_lead_deg + toggle_angle_deg``
    about the primitive axis through the pivot, retreat along the normal.

    Pull (drawer) and swing (door): grasp the handle at ``at`` and drag it ``pull_distance_m``
    along ``-axis`` or ``pull_angle_deg`` about the hinge (:func:`plan_trajectory`).

    Args:
        primitive: World-frame primitive; ``origin`` is the contact point (push), the knob
            centre (turn), the lever pivot (toggle) or a point on the hinge (swing).
        at: The element's pose; its normal sets the approach direction.
        config: Parameters; defaults to ``SpotConfig()``.

    Returns:
        A :class:`PrimitivePlan` whose poses are ``T_world_tool``.

    Raises:
        UnsupportedPrimitiveError: For a translation along the surface.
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
    if kind is PrimitiveKind.TOGGLE:
        return _plan_toggle(primitive, at, cfg, offset)
    return _plan_pull(primitive, at, cfg, kind)


def _plan_push(p: MotionPrimitive, cfg: SpotConfig, offset: Vec3) -> PrimitivePlan:
    d = -p.axis  # push direction, into the surface
    contact = p.origin + offset
    approach = tool_pose_facing(contact - cfg.push_approach_m * d, d)
    pressed = tool_pose_facing(contact + cfg.push_depth_m * d, d)
    retreat = tool_pose_facing(contact - cfg.push_retreat_m * d, d)
    move = max(cfg.arm_move_duration_s, cfg.gripper_duration_s)
    steps = (
        PlanStep(
            StepKind.MOVE,
            "approach",
            (approach,),
            (move,),
            gripper=cfg.push_gripper_open_fraction,
        ),
        PlanStep(
            StepKind.IMPEDANCE,
            "press",
            (pressed,),
            (cfg.push_duration_s,),
            wrench=(cfg.push_feed_forward_n, 0.0, 0.0, 0.0, 0.0, 0.0),
            contact=True,
            push_stiffness=cfg.push_stiffness_n_per_m,
            check="press",
        ),
        PlanStep(StepKind.MOVE, "retreat", (retreat,), (cfg.arm_move_duration_s,)),
    )
    return PrimitivePlan(
        PrimitiveKind.PUSH, steps, retreat, label=p.label, targets=(approach, pressed, retreat)
    )


def turn_about_tool_x(T: Transform, angle_rad: float) -> Transform:
    """``T`` rolled by ``angle_rad`` right-handed about its own x axis (through its origin)."""
    M = T.matrix.copy()
    M[:3, :3] = M[:3, :3] @ rotation_about_axis(np.array([1.0, 0.0, 0.0]), angle_rad)
    return Transform(M, "world", "tool")


def _plan_turn(p: MotionPrimitive, at: ElementPose, cfg: SpotConfig, offset: Vec3) -> PrimitivePlan:
    n = at.normal
    centre = p.origin + offset
    grip = tool_pose_facing(centre - cfg.turn_depth_m * n, -n)
    approach = tool_pose_facing(centre + cfg.turn_approach_m * n, -n)
    turned = turn_about_tool_x(grip, math.radians(cfg.turn_angle_deg))
    retreat = tool_pose_facing(centre + cfg.turn_retreat_m * n, -n)
    settle = min(1.0, cfg.turn_duration_s / 4)
    move = max(cfg.arm_move_duration_s, cfg.gripper_duration_s)
    steps = (
        PlanStep(StepKind.MOVE, "approach", (approach,), (move,), gripper=0.0),
        PlanStep(
            StepKind.IMPEDANCE,
            "turn",
            (grip, turned),
            (settle, cfg.turn_duration_s),
            contact=True,
            check="turn",
        ),
        PlanStep(StepKind.MOVE, "retreat", (retreat,), (cfg.arm_move_duration_s,)),
    )
    return PrimitivePlan(
        PrimitiveKind.TURN,
        steps,
        retreat,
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
    move = max(cfg.arm_move_duration_s, cfg.gripper_duration_s)
    steps = (
        PlanStep(StepKind.MOVE, "approach", (approach,), (move,), gripper=0.0),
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


def _plan_pull(
    p: MotionPrimitive, at: ElementPose, cfg: SpotConfig, kind: PrimitiveKind
) -> PrimitivePlan:
    """A drawer pull along ``-axis`` or a door swing about the hinge, as a grasp-and-drag."""
    grasp = Transform(gripper_frame(at).matrix, "world", "tool")
    path = [grasp]
    for k in range(1, cfg.pull_steps + 1):
        f = k / cfg.pull_steps
        if kind is PrimitiveKind.PULL:
            M = grasp.matrix.copy()
            M[:3, 3] = M[:3, 3] - f * cfg.pull_distance_m * p.axis
        else:
            R = rotation_about_axis(p.axis, f * math.radians(cfg.pull_angle_deg))
            H = np.eye(4)
            H[:3, :3] = R
            H[:3, 3] = p.origin - R @ p.origin
            M = H @ grasp.matrix
        path.append(Transform(M, "world", "tool"))
    plan = plan_trajectory(path, cfg)
    return PrimitivePlan(
        kind, plan.steps, plan.retreat, True, p.label, plan.targets, tool=plan.tool
    )


def _backed_off(T: Transform, distance: float) -> Transform:
    """``T`` moved ``distance`` m back along its own x axis (out of the jaws' way)."""
    M = T.matrix.copy()
    M[:3, 3] = M[:3, 3] - distance * M[:3, 0]
    return Transform(M, "world", "tool")


def plan_trajectory(waypoints: Sequence[Transform], cfg: SpotConfig) -> PrimitivePlan:
    """The plan of a grasp-and-drag along ``T_world_tool`` ``waypoints`` (the grasp first).

    Approach ``grasp_approach_m`` behind the grasp while the claw opens, reach it, close the
    claw (it must close on the handle: ``STATUS_APPLYING_FORCE``, else ``CONTACT_LOST``), follow
    the remaining waypoints as one compliant impedance trajectory (no feed-forward wrench, so the
    door or drawer steers the tool) at ``trajectory_speed_mps`` (the claw must still hold the
    handle after it), release and retreat ``turn_retreat_m`` along the tool's x axis. The tool
    is the ``hand`` frame between the jaws, oriented as
    :func:`spotlight.articulated.gripper_frame` (x into the handle, z up at zero roll).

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
    approach = _backed_off(poses[0], cfg.grasp_approach_m)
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
        PlanStep(
            StepKind.MOVE,
            "approach",
            (approach,),
            (max(move, cfg.gripper_duration_s),),
            gripper=1.0,
        ),
        PlanStep(StepKind.MOVE, "reach", (poses[0],), (move,)),
        PlanStep(StepKind.GRIPPER, "grasp", open_fraction=0.0, contact=True, check="grasp"),
        PlanStep(StepKind.IMPEDANCE, "drag", tuple(poses[1:]), times, contact=True, check="hold"),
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
        tool="hand",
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
