"""What an arm impedance trajectory does to the simulated world: press, turn, sweep or nothing.

Pure functions over the *true* world (:mod:`spotlight.sim._physics` does the switch physics).
The loopback receives tool trajectories, not primitives; it reads them as a real arm would
act: the jaw tip (``T_WR1_JAW_TIP``, whatever tool frame the command named) moves from where it
is along the commanded wrist path, stops at the first surface in its way, and pushes with the
impedance spring plus the feed-forward force, up to the command's force limit.

* little rotation (< 10°) → a press along the jaw tip's motion; blocked at the first surface
  hit by a ray cast through the scene; :func:`~spotlight.sim._physics.push` decides what it did;
* a rotation → the motion's fixed axis and a point on it; a knob turns when the jaw tip presses
  on it or the claw holds it, a toggle lever flips under the claw
  (:func:`~spotlight.sim._physics.turn`);
* with a door or drawer handle in the closed claw → a drag of the jaw tip along the trajectory
  (:func:`~spotlight.sim._physics.execute_opening`: the front follows its hinge or rail, or the
  grasp slips).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from spotlight._typing import Mat4, Vec3
from spotlight.geometry import Transform
from spotlight.robot import OutcomeStatus
from spotlight.sim._models import HandleElement, SwitchElement, World
from spotlight.sim._physics import execute_opening, push, turn
from spotlight.sim._robot_config import SimulatedRobotConfig
from spotlight.sim._spot_loopback_geometry import T_WR1_HAND, T_WR1_JAW_TIP

__all__ = ["Contact", "ImpedancePlan", "nearest_grippable", "plan_impedance"]

_TURN_MIN_RAD = math.radians(10.0)
_SURFACE_MARGIN_M = 0.002  # a path that ends this close to a surface touches it
_GRIP_RADIUS_M = 0.02  # the closed claw holds a knob or handle this close to the jaw tip


@dataclass(frozen=True, slots=True)
class Contact:
    """Where the jaw tip met the world during one arm command (true world frame; scoring only).

    Attributes:
        kind: ``"press"``, ``"turn"`` or ``"drag"`` (a grasped door or drawer handle).
        point: (3,) jaw-tip contact point (press) or the rotation's fixed point (turn), m.
        element_id: The nearest element (``""`` when none was near).
        status: What the simulator's physics did (``SUCCESS`` when the element actuated).
        reason: The physics' reason.
    """

    kind: str
    point: Vec3
    element_id: str
    status: OutcomeStatus
    reason: str


@dataclass
class ImpedancePlan:
    """What one impedance trajectory will do, decided when it arrives.

    Attributes:
        end_wr1: (4, 4) believed-frame wrist pose where the arm ends (at contact when blocked).
        blocked: Whether a surface stopped the tool before the end of the trajectory.
        contact_fraction: Fraction of the duration after which the tool is in contact (1: never).
        wrench: (6,) measured ``[fx, fy, fz, tx, ty, tz]`` at the tool in the desired-tool frame
            once in contact (N, N·m).
        action: ``"press"``, ``"turn"`` or ``""`` (nothing to actuate).
        point: (3,) true world point of the action (contact or rotation origin).
        direction: (3,) true world unit vector: the press motion or the rotation axis.
        touch: (3,) true world point where the jaw tip met the surface (press) or the
            rotation's fixed point (turn).
        waypoints: True-frame poses of the point between the jaws (``hand``, x along the jaws)
            of a drag, the grasp first.
    """

    end_wr1: Mat4
    blocked: bool = False
    contact_fraction: float = 1.0
    wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))
    action: str = ""
    point: Vec3 = field(default_factory=lambda: np.zeros(3))
    direction: Vec3 = field(default_factory=lambda: np.zeros(3))
    touch: Vec3 = field(default_factory=lambda: np.zeros(3))
    waypoints: list[Transform] = field(default_factory=list)

    def apply(self, world: World, config: SimulatedRobotConfig) -> Contact | None:
        """Run the action on the world (its switch changes only on ``SUCCESS``)."""
        if not self.action:
            return None
        if self.action == "drag":
            result = execute_opening(world, self.waypoints)
            o = result.outcome
            end = self.waypoints[-1].translation
            return Contact("drag", end, result.handle_id, o.status, o.reason)
        if self.action == "press":
            status, reason = push(
                world, self.point, self.direction, tolerance_deg=config.push_tolerance_deg
            )
        else:
            status, reason = turn(
                world,
                self.point,
                self.direction,
                tolerance_deg=config.turn_tolerance_deg,
                center_tolerance=config.center_tolerance,
            )
        element = _nearest_element(world, self.touch, 0.15)
        return Contact(self.action, self.touch.copy(), element, status, reason)


def _nearest_element(world: World, p: Vec3, radius: float) -> str:
    best, dbest = "", radius
    for e in world.elements:
        d = float(np.linalg.norm(np.asarray(e.center) - p))
        if d < dbest:
            best, dbest = e.element_id, d
    return best


def nearest_grippable(world: World, between_jaws: Sequence[Vec3]) -> str:
    """The knob, lever or handle the closing claw holds (``""``: none).

    Args:
        world: The world (true frame).
        between_jaws: (3,) true world points between the jaws, from the ``hand`` frame out to
            the jaw tip: the claw holds what lies within ``_GRIP_RADIUS_M`` of one of them.
    """
    for e in world.elements:
        if isinstance(e, HandleElement):
            c = np.asarray(e.center)
            ax = np.asarray(e.axis) / np.linalg.norm(e.axis)
            for p in between_jaws:
                t = float(np.clip((p - c) @ ax, -e.length / 2, e.length / 2))
                if float(np.linalg.norm(p - (c + t * ax))) < _GRIP_RADIUS_M + e.bar_radius:
                    return e.element_id
        elif isinstance(e, SwitchElement):
            for b in e.buttons:
                if b.action in ("turn", "lever"):
                    d = min(float(np.linalg.norm(p - np.asarray(b.center))) for p in between_jaws)
                    if d < _GRIP_RADIUS_M + b.protrusion:
                        return e.element_id
    return ""


def _first_hit(world: World, origin: Vec3, direction: Vec3, length: float) -> float | None:
    """Distance (m) along ``direction`` to the first surface within ``length``; None if none."""
    from spotlight.sim._raycast import _o3d
    from spotlight.sim._scene import build_scene

    scene = build_scene(world)
    rays = np.concatenate([origin, direction]).astype(np.float32)[None, :]
    ans = scene.raycaster.cast_rays(_o3d().core.Tensor.from_numpy(rays))
    t = float(ans["t_hit"].numpy()[0])
    return t if math.isfinite(t) and t <= length + _SURFACE_MARGIN_M else None


def _fixed_line(R: np.ndarray, t: Vec3, near: Vec3) -> tuple[Vec3, Vec3]:
    """(axis, point) of the rigid motion ``x -> R x + t``: the point is the one nearest ``near``."""
    rotvec = Rotation.from_matrix(R).as_rotvec()
    axis = rotvec / np.linalg.norm(rotvec)
    A = np.eye(3) - R
    p, *_ = np.linalg.lstsq(np.vstack([A, axis[None, :]]), np.append(t, axis @ near), rcond=None)
    p = p + ((near - p) @ axis) * axis
    return axis, p


def _press_wrench(
    R_desired: np.ndarray,
    overshoot: Vec3,
    stiffness: Sequence[float],
    feed_forward: Sequence[float],
    max_force: float,
) -> np.ndarray:
    """(6,) tool wrench when the spring is stretched by ``overshoot`` (world, m)."""
    e = R_desired.T @ overshoot
    f = np.asarray(stiffness[:3]) * e + np.asarray(feed_forward[:3])
    n = float(np.linalg.norm(f))
    if n > max_force:
        f = f * (max_force / n)
    return np.concatenate([f, np.zeros(3)])


def plan_impedance(
    world: World,
    T_true_believed: Mat4,
    start_wr1: Mat4,
    desired_wr1: Sequence[Mat4],
    desired_tool: Sequence[Mat4],
    *,
    slip: Vec3,
    grasped: str,
    stiffness: Sequence[float],
    feed_forward: Sequence[float],
    max_force: float,
) -> ImpedancePlan:
    """Decide what an impedance trajectory does (nothing changes until :meth:`ImpedancePlan.apply`).

    Args:
        world: The world (true frame).
        T_true_believed: (4, 4) maps the robot's frame (``vision``) into the true world.
        start_wr1: (4, 4) wrist pose now, believed frame.
        desired_wr1: The commanded wrist poses, believed frame.
        desired_tool: The commanded tool poses, believed frame (the wrench's frame).
        slip: (3,) the gripper's execution error, true frame (m).
        grasped: Id of the element the claw holds (``""``: none).
        stiffness: (6,) diagonal stiffness of the command.
        feed_forward: (6,) feed-forward wrench of the command.
        max_force: The command's force limit (N).
    """
    M = T_true_believed
    tip0 = (M @ start_wr1 @ T_WR1_JAW_TIP)[:3, 3] + slip
    end = desired_wr1[-1]
    if grasped and isinstance(world.element(grasped), HandleElement):
        return _drag(M, [start_wr1, *desired_wr1], slip)
    tip1 = (M @ end @ T_WR1_JAW_TIP)[:3, 3] + slip
    press = _press(world, M, end, tip0, tip1, desired_tool[-1], stiffness, feed_forward, max_force)
    R_rel = end[:3, :3] @ start_wr1[:3, :3].T
    angle = float(np.linalg.norm(Rotation.from_matrix(R_rel).as_rotvec()))
    if angle < _TURN_MIN_RAD:
        return press
    Rt = M[:3, :3] @ R_rel @ M[:3, :3].T
    A0, A1 = M @ start_wr1, M @ end
    axis, point = _fixed_line(Rt, A1[:3, 3] - Rt @ A0[:3, 3], tip0)
    element = _nearest_element(world, point, 0.1)
    e = world.element(element) if element else None
    kinds = {b.action for b in e.buttons} if isinstance(e, SwitchElement) else set()
    touching = press.action == "press" and element == _nearest_element(world, press.touch, 0.05)
    if "lever" in kinds:  # the lever yields along the sweep: nothing stops the claw
        lever = ImpedancePlan(end_wr1=end, action="turn", point=point, direction=axis, touch=point)
        lever.contact_fraction = 0.1
        lever.wrench = np.array([2.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # the lever pushes back
        return lever
    turned = ImpedancePlan(end_wr1=press.end_wr1, blocked=press.blocked)
    if "turn" in kinds and (touching or grasped == element):
        turned.action, turned.point, turned.direction, turned.touch = "turn", point, axis, point
        turned.contact_fraction = press.contact_fraction if touching else 0.1
        turned.wrench = press.wrench.copy()
        turned.wrench[3] = 0.35  # the knob's detent torque
    return turned


def _drag(M: Mat4, wr1_path: Sequence[Mat4], slip: Vec3) -> ImpedancePlan:
    """A compliant drag of a grasped handle along the wrist path (believed frame)."""
    waypoints = []
    for W in wr1_path:
        T = M @ W @ T_WR1_HAND  # the handle sits between the jaws
        T[:3, 3] += slip
        waypoints.append(Transform(T, "world", "gripper"))
    pull = np.array([-10.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # the front resists the pull along -x
    return ImpedancePlan(
        end_wr1=wr1_path[-1], contact_fraction=0.05, wrench=pull, action="drag",
        waypoints=waypoints,
    )  # fmt: skip


def _press(
    world: World,
    M: Mat4,
    end: Mat4,
    tip0: Vec3,
    tip1: Vec3,
    desired_tool: Mat4,
    stiffness: Sequence[float],
    feed_forward: Sequence[float],
    max_force: float,
) -> ImpedancePlan:
    """The translation part of a trajectory: free, or stopped by the first surface in its way."""
    travel = tip1 - tip0
    length = float(np.linalg.norm(travel))
    if length < 1e-4:
        return ImpedancePlan(end_wr1=end)
    d = travel / length
    s = _first_hit(world, tip0, d, length)
    if s is None:
        return ImpedancePlan(end_wr1=end)
    stop = end.copy()
    shortfall = (length - s) * (M[:3, :3].T @ d)  # believed frame
    stop[:3, 3] = end[:3, 3] - shortfall
    wrench = _press_wrench(desired_tool[:3, :3], shortfall, stiffness, feed_forward, max_force)
    return ImpedancePlan(
        end_wr1=stop,
        blocked=s < length - _SURFACE_MARGIN_M,
        contact_fraction=min(1.0, s / length),
        wrench=wrench,
        action="press",
        point=tip0,
        direction=d,
        touch=tip0 + s * d,
    )
