"""Operating one switch primitive: base-pose search, switch re-localisation, execution.

A mobile robot's localisation drifts between base motions, so a switch pose stored in the scene
graph (the map) and the robot's current believed frame disagree by the drift. Executing the
stored primitives directly then misses small buttons. :class:`SwitchOperator` drives in front
of the switch, looks at it with the hand camera, finds the switch plate again (the patch that
stands out of the wall plane in the depth image, nearest to where the map puts it, of the
plate's size), re-estimates its pose with :func:`spotlight.pose.estimate_pose` and moves the
primitives by the rigid offset between the stored and the re-estimated pose before executing.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from spotlight._checks import check_positive_int
from spotlight._steps import stand_off_pose
from spotlight.errors import InvalidInputError, PoseError
from spotlight.geometry import HAND_CAMERA, Transform, as_transform, look_at, rotation_about_axis
from spotlight.robot import InteractionOutcome, OutcomeStatus, Robot, SE2Pose
from spotlight.scene_graph import NodeKind, OrientedBox, SceneGraph, SceneNode
from spotlight.types import BBox, ElementPose, MotionPrimitive, RGBDFrame

__all__ = [
    "DriftCorrection",
    "SwitchOperator",
    "_CorrectedRobot",
    "locate_switch",
    "shift_primitive",
]

logger = logging.getLogger(__name__)


def _xy_unit(v: np.ndarray) -> np.ndarray:
    n = np.array([v[0], v[1]], dtype=np.float64)
    norm = float(np.linalg.norm(n))
    return n / norm if norm > 1e-6 else np.array([1.0, 0.0])


def shift_primitive(
    primitive: MotionPrimitive, stored: ElementPose, observed: ElementPose
) -> MotionPrimitive:
    """Move ``primitive`` by the rigid motion that takes ``stored`` onto ``observed``.

    The motion is a rotation about the vertical through ``stored.center`` by the yaw between
    the two normals (a base drift is a planar motion), then the translation between the
    centres.

    Args:
        primitive: A primitive computed at ``stored`` (world frame).
        stored: The pose the primitive was computed for.
        observed: The same element's pose as seen now (the robot's current frame).

    Returns:
        The moved primitive (same type and label).
    """
    a0 = math.atan2(*_xy_unit(stored.normal)[::-1])
    a1 = math.atan2(*_xy_unit(observed.normal)[::-1])
    R = rotation_about_axis(np.array([0.0, 0.0, 1.0]), math.remainder(a1 - a0, 2 * math.pi))
    origin = R @ (primitive.origin - stored.center) + observed.center
    return MotionPrimitive(primitive.type, R @ primitive.axis, origin, primitive.label)


def locate_switch(
    frame: RGBDFrame,
    expected: ElementPose,
    plate_size: tuple[float, float] = (0.08, 0.08),
    *,
    search_m: float = 0.3,
    min_height: float = 0.003,
    max_height: float = 0.08,
    size_tolerance: float = 0.5,
) -> BBox | None:
    """Find a wall-mounted switch plate near where the map expects it, from depth alone.

    Fits the wall plane (RANSAC) to the depth within ``search_m`` metres (at the wall) of the
    expected centre, marks the pixels ``min_height``-``max_height`` m in front of it, and keeps
    the connected patch whose metric size is within ``size_tolerance`` (relative) of
    ``plate_size`` and whose centre is nearest the expected one.

    Args:
        frame: A posed RGB-D frame looking at the wall.
        expected: Stored switch pose (world frame, the frame's ``T_world_camera`` frame).
        plate_size: (width, height) of the plate, metres.
        search_m: Search radius around the expected centre, metres at the wall.
        min_height: Least protrusion from the wall plane, metres.
        max_height: Largest protrusion (knobs and levers included), metres.
        size_tolerance: Relative tolerance on the patch's width and height.

    Returns:
        The plate's box in continuous pixel coordinates, or ``None`` when nothing fits (or the
        best patch touches the image border, so its box would be cut).
    """
    found = _locate(
        frame,
        expected,
        plate_size,
        search_m=search_m,
        min_height=min_height,
        max_height=max_height,
        size_tolerance=size_tolerance,
    )
    return None if found is None else found[0]


def _locate(
    frame: RGBDFrame,
    expected: ElementPose,
    plate_size: tuple[float, float],
    *,
    search_m: float,
    min_height: float = 0.003,
    max_height: float = 0.08,
    size_tolerance: float = 0.5,
) -> tuple[BBox, np.ndarray] | None:
    from spotlight.pose import fit_plane_ransac

    K = frame.intrinsics
    H, W = frame.shape
    p_cam = frame.T_world_camera.inverse().apply(expected.center)
    if p_cam[2] <= 0.05:
        return None
    u0, v0 = K.project(p_cam[None, :])[0]
    half = K.fx * search_m / p_cam[2]
    x0, x1 = max(0, int(u0 - half)), min(W, int(u0 + half) + 1)
    y0, y1 = max(0, int(v0 - half)), min(H, int(v0 + half) + 1)
    if x1 - x0 < 8 or y1 - y0 < 8:
        return None
    z = frame.depth[y0:y1, x0:x1].astype(np.float64)
    valid = np.isfinite(z) & (z > 0)
    if valid.sum() < 50:
        return None
    jj, ii = np.meshgrid(np.arange(x0, x1), np.arange(y0, y1))
    P = np.stack(
        [(jj - K.cx) * z / K.fx, (ii - K.cy) * z / K.fy, z], axis=-1
    )  # camera frame, (h, w, 3)
    fit = fit_plane_ransac(P[valid], threshold=0.004, iterations=200, rng=0, confidence=0.999)
    if not fit.success:
        return None
    n = np.asarray(fit.normal, dtype=np.float64)
    d = float(fit.offset)
    if d < 0:  # orient towards the camera (origin): n . 0 + d > 0
        n, d = -n, -d
    h = np.where(valid, P @ n + d, 0.0)
    mask = ((h > min_height) & (h < max_height) & valid).astype(np.uint8)
    mask = np.asarray(cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    best: tuple[float, BBox] | None = None
    for k in range(1, count):
        bx, by, bw, bh, area = (int(x) for x in stats[k])
        if area < 12:
            continue
        zc = float(np.median(z[labels == k]))
        wm, hm = bw * zc / K.fx, bh * zc / K.fy
        if not (
            abs(wm - plate_size[0]) <= size_tolerance * plate_size[0]
            and abs(hm - plate_size[1]) <= size_tolerance * plate_size[1]
        ):
            continue
        if bx + x0 == 0 or by + y0 == 0 or bx + x0 + bw == W or by + y0 + bh == H:
            continue  # cut by the image border
        cu, cv_ = bx + x0 + (bw - 1) / 2, by + y0 + (bh - 1) / 2
        dist = math.hypot(cu - u0, cv_ - v0)
        if best is None or dist < best[0]:
            box = BBox(bx + x0 - 0.5, by + y0 - 0.5, bx + x0 + bw - 0.5, by + y0 + bh - 0.5)
            best = (dist, box)
    if best is None:
        return None
    wall_normal = frame.T_world_camera.matrix[:3, :3] @ n
    return best[1], wall_normal


def _box_blocks(box: OrientedBox, xy: np.ndarray, radius: float) -> bool:
    """Whether a disc of ``radius`` at ``xy`` overlaps the box's footprint (z axis up)."""
    rel = np.array([xy[0] - box.center[0], xy[1] - box.center[1], 0.0])
    local = box.R_world_box.T @ rel
    q = np.maximum(np.abs(local[:2]) - box.extent[:2] / 2, 0.0)
    return bool(math.hypot(float(q[0]), float(q[1])) < radius)


@dataclass
class SwitchOperator:
    """``operate(robot, switch, primitive)`` with base-pose search and switch re-localisation.

    Base poses face the switch from ``standoff`` m along its normal first, then from other
    distances (up to ``max_distance``) and angles (up to ``max_angle_deg`` off the normal),
    best first; poses whose footprint (radius ``footprint`` m) would overlap an ``obstacles``
    box, or that lie closer than ``footprint`` to the switch's wall, are skipped without
    moving. At most ``max_base_tries`` base motions are tried; the pose that worked is
    remembered per switch. With ``relocalize`` the hand camera then looks at the switch from
    ``coarse_distance`` m, :func:`locate_switch` finds its plate again within ``search_m`` of
    where the map puts it, a second look from ``view_distance`` m centred on it refines, and
    :func:`spotlight.pose.estimate_pose` re-estimates its pose; the primitive is moved by the
    offset (:func:`shift_primitive`) before :meth:`Robot.execute`. When the plate is not found
    (or the offset exceeds ``max_offset``), the stored pose is used. A switch for which no base
    pose worked is remembered as unreachable (``unreachable``) and not searched again. When the
    robot carries a :class:`DriftCorrection` (as the one :func:`discover_wiring` passes does),
    every re-found switch also corrects the drift estimate.

    Args:
        standoff: Preferred base distance from the switch along its normal, metres.
        max_distance: Largest base distance from the switch tried, metres.
        max_angle_deg: Largest angle off the switch normal of a base pose, degrees.
        footprint: Radius of the base footprint used to skip blocked poses, metres.
        obstacles: Boxes the base must not overlap (e.g. :meth:`for_graph`'s furniture).
        max_base_tries: Most base motions per operation.
        relocalize: Re-find the switch before executing.
        view_distance: Camera distance from the switch of the close look, metres.
        coarse_distance: Camera distance of the first, wide look, metres.
        search_m: How far from its stored position the switch is searched, metres.
        max_offset: Largest accepted offset between stored and re-estimated centre, metres.
    """

    standoff: float = 0.75
    max_distance: float = 1.2
    max_angle_deg: float = 80.0
    footprint: float = 0.3
    obstacles: tuple[OrientedBox, ...] = ()
    max_base_tries: int = 12
    relocalize: bool = True
    view_distance: float = 0.45
    coarse_distance: float = 0.9
    search_m: float = 0.6
    max_offset: float = 0.6
    bases: dict[str, SE2Pose] = field(default_factory=dict, repr=False)
    last_offset: dict[str, float] = field(default_factory=dict, repr=False)
    unreachable: dict[str, str] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        for name in (
            "standoff",
            "max_distance",
            "footprint",
            "view_distance",
            "coarse_distance",
            "search_m",
        ):
            val = getattr(self, name)
            if not isinstance(val, (int, float)) or not math.isfinite(val) or val <= 0:
                raise InvalidInputError(f"{name}: must be a positive number", argument=name)
        check_positive_int("max_base_tries", self.max_base_tries)
        self.obstacles = tuple(self.obstacles)

    @classmethod
    def for_graph(
        cls, graph: SceneGraph, *, max_bottom: float = 0.5, **kwargs: Any
    ) -> SwitchOperator:
        """An operator that avoids the graph's objects whose bottom is below ``max_bottom`` m."""
        obs = []
        for n in graph:
            if n.kind is not NodeKind.OBJECT or n.box is None:
                continue
            zs = n.box.corners()[:, 2]
            if float(zs.min()) <= max_bottom:
                obs.append(n.box)
        return cls(obstacles=tuple(obs), **kwargs)

    # -- base poses ---------------------------------------------------------------------------
    def base_candidates(self, pose: ElementPose) -> list[SE2Pose]:
        """Base poses facing the switch, best first, without the blocked ones (none if it faces up/down)."""
        if float(np.linalg.norm(pose.normal[:2])) < 1e-3:
            return []
        n = _xy_unit(pose.normal)
        c = pose.center[:2]
        scored: list[tuple[float, SE2Pose]] = []
        dists = np.arange(0.45, self.max_distance + 1e-9, 0.05)
        angles = np.radians(np.arange(-self.max_angle_deg, self.max_angle_deg + 1e-9, 5.0))
        for dist in dists:
            for ang in angles:
                base = stand_off_pose(pose, distance=float(dist), angle=float(ang))
                xy = np.array([base.x, base.y])
                if float((xy - c) @ n) < self.footprint + 0.02:
                    continue  # the base would touch the switch's wall
                if any(_box_blocks(b, xy, self.footprint + 0.02) for b in self.obstacles):
                    continue
                scored.append((abs(float(dist) - self.standoff) + 0.6 * abs(float(ang)), base))
        scored.sort(key=lambda t: t[0])
        # thin out near-duplicates so that successive tries differ by >= 10 cm
        out: list[SE2Pose] = []
        for _, p in scored:
            if all(math.hypot(p.x - q.x, p.y - q.y) >= 0.1 for q in out):
                out.append(p)
        return out

    def _view(self, pose: ElementPose, base: SE2Pose, distance: float) -> Any:
        n = _xy_unit(pose.normal)
        to_base = np.array([base.x, base.y]) - pose.center[:2]
        to_base /= max(float(np.linalg.norm(to_base)), 1e-9)
        direction = n + to_base
        direction /= max(float(np.linalg.norm(direction)), 1e-9)
        eye = pose.center + distance * np.array([direction[0], direction[1], 0.0])
        return look_at(eye, pose.center)

    # -- the operation ------------------------------------------------------------------------
    def __call__(
        self, robot: Robot, switch: SceneNode, primitive: MotionPrimitive
    ) -> InteractionOutcome:
        """Drive to the switch, re-find it, execute ``primitive`` (moved by the offset), stow."""
        if switch.pose is None:
            return InteractionOutcome(OutcomeStatus.FAILED, f"switch {switch.id!r} has no pose")
        pose = switch.pose
        if switch.id in self.unreachable:
            return InteractionOutcome(
                OutcomeStatus.UNREACHABLE, f"{switch.id}: {self.unreachable[switch.id]} (before)"
            )
        cands = self.base_candidates(pose)
        known = self.bases.get(switch.id)
        if known is not None:
            cands = [known] + [c for c in cands if c != known]
        last = InteractionOutcome(OutcomeStatus.UNREACHABLE, "no free base pose in front")
        tries = 0
        for base in cands:
            if tries >= self.max_base_tries:
                break
            tries += 1
            moved = robot.move_base(base)
            if not moved.ok:
                last = moved
                continue
            at, prim = pose, primitive
            if self.relocalize:
                seen = self._relocalize(robot, switch, base)
                if seen is _UNREACHABLE:
                    last = InteractionOutcome(
                        OutcomeStatus.UNREACHABLE, "cannot look at the switch from here"
                    )
                    continue
                if isinstance(seen, ElementPose):
                    at, prim = seen, shift_primitive(primitive, pose, seen)
            out = robot.execute(prim, at=at)
            robot.stow()
            if out.status is OutcomeStatus.UNREACHABLE:
                last = out
                continue
            self.bases[switch.id] = base
            return out
        if known is None and last.status is OutcomeStatus.UNREACHABLE:
            self.unreachable[switch.id] = last.reason
        return last

    def _look(
        self,
        robot: Robot,
        switch: SceneNode,
        expected: ElementPose,
        base: SE2Pose,
        distance: float,
        search: float,
    ) -> tuple[ElementPose, np.ndarray] | object | None:
        """Aim the camera at ``expected`` from ``distance`` m and re-find the plate."""
        from spotlight.pose import estimate_pose

        if not robot.move_camera(self._view(expected, base, distance)).ok:
            return _UNREACHABLE
        frame = robot.capture(HAND_CAMERA)
        size = (
            (0.08, 0.08)
            if switch.box is None
            else (float(switch.box.extent[0]), float(switch.box.extent[1]))
        )
        found = _locate(frame, expected, size, search_m=search)
        if found is None:
            return None
        try:
            return estimate_pose(frame, found[0]).pose, found[1]
        except PoseError as exc:
            logger.info("re-localising %s: %s", switch.id, exc)
            return None

    def _relocalize(self, robot: Robot, switch: SceneNode, base: SE2Pose) -> ElementPose | object:
        """The switch pose seen now: a wide look, then a close one centred on what it found."""
        assert switch.pose is not None
        stored = switch.pose
        coarse = self._look(robot, switch, stored, base, self.coarse_distance, self.search_m)
        if isinstance(coarse, tuple):
            fine = self._look(
                robot, switch, coarse[0], base, self.view_distance, 0.25 * self.search_m
            )
            seen_wall = fine if isinstance(fine, tuple) else coarse
        else:
            fine = self._look(robot, switch, stored, base, self.view_distance, self.search_m)
            if not isinstance(fine, tuple):
                if coarse is _UNREACHABLE and fine is _UNREACHABLE:
                    return _UNREACHABLE
                logger.info("re-localising %s: plate not found; using the stored pose", switch.id)
                return None
            seen_wall = fine
        assert isinstance(seen_wall, tuple)
        seen: ElementPose = seen_wall[0]
        wall: np.ndarray = np.asarray(seen_wall[1], dtype=np.float64)
        off = float(np.linalg.norm(seen.center - stored.center))
        self.last_offset[switch.id] = off
        if off > self.max_offset or float(seen.normal @ stored.normal) < math.cos(math.radians(30)):
            logger.info("re-localising %s: implausible offset %.2f m; ignored", switch.id, off)
            return None
        logger.debug("re-localised %s: offset %.3f m", switch.id, off)
        drift = getattr(robot, "drift", None)
        if isinstance(drift, DriftCorrection):
            if float(wall @ seen.normal) < 0:
                wall = -wall
            C = drift.update(ElementPose(seen.center, wall), stored)
            # the map frame moved: so does what we saw
            seen = ElementPose(C[:3, :3] @ seen.center + C[:3, 3], C[:3, :3] @ seen.normal)
        return seen


_UNREACHABLE = object()


class DriftCorrection:
    """The robot's localisation drift, estimated from switches re-found against the map.

    ``map = T_map_believed @ believed``: a planar rigid motion (rotation about z and a
    translation) that grows as the robot drives. :meth:`update` takes a re-localised switch
    pose (in the map frame as this correction sees it) and the pose the map stores, and
    corrects the estimate: the centre offset fully (switch centres are precise), the yaw by
    ``rotation_gain`` of the normals' yaw difference (a stored normal is noisier).

    Args:
        rotation_gain: Share of the measured yaw error applied per update, in [0, 1].
    """

    def __init__(self, rotation_gain: float = 0.5) -> None:
        if not 0.0 <= rotation_gain <= 1.0:
            raise InvalidInputError("rotation_gain: must be in [0, 1]", argument="rotation_gain")
        self.rotation_gain = rotation_gain
        self.T_map_believed = np.eye(4)
        self.updates = 0

    def to_believed(self, T: np.ndarray) -> np.ndarray:
        """A (4, 4) map-frame pose in the believed frame."""
        out: np.ndarray = np.linalg.solve(self.T_map_believed, T)
        return out

    def to_map(self, T: np.ndarray) -> np.ndarray:
        """A (4, 4) believed-frame pose in the map frame."""
        out: np.ndarray = self.T_map_believed @ T
        return out

    def update(self, observed: ElementPose, stored: ElementPose) -> np.ndarray:
        """Correct the estimate so that ``observed`` (map frame) moves onto ``stored``.

        Returns:
            The (4, 4) correction applied to the map frame (old map → new map).
        """
        a0 = math.atan2(*_xy_unit(observed.normal)[::-1])
        a1 = math.atan2(*_xy_unit(stored.normal)[::-1])
        dth = self.rotation_gain * math.remainder(a1 - a0, 2 * math.pi)
        C = np.eye(4)
        C[:3, :3] = rotation_about_axis(np.array([0.0, 0.0, 1.0]), dth)
        rotated = C[:3, :3] @ observed.center
        C[:2, 3] = stored.center[:2] - rotated[:2]
        self.T_map_believed = C @ self.T_map_believed
        self.updates += 1
        return C


class _CorrectedRobot:
    """A Robot whose commands and frames are in the map frame (through a DriftCorrection)."""

    def __init__(self, robot: Robot, drift: DriftCorrection) -> None:
        self.robot, self.drift = robot, drift

    def capture(self, camera: str) -> RGBDFrame:
        f = self.robot.capture(camera)
        T = Transform(self.drift.to_map(f.T_world_camera.matrix), "world", HAND_CAMERA)
        return RGBDFrame(f.rgb, f.depth, f.intrinsics, T, timestamp=f.timestamp)

    def move_base(self, pose: SE2Pose, *, timeout_s: float = 30.0) -> InteractionOutcome:
        T = self.drift.to_believed(pose.to_transform().matrix)
        b = SE2Pose(float(T[0, 3]), float(T[1, 3]), math.atan2(T[1, 0], T[0, 0]))
        return self.robot.move_base(b, timeout_s=timeout_s)

    def move_camera(self, T_world_camera: Any, *, timeout_s: float = 10.0) -> InteractionOutcome:
        T = Transform(
            self.drift.to_believed(as_transform(T_world_camera, "T_world_camera").matrix),
            "world",
            HAND_CAMERA,
        )
        return self.robot.move_camera(T, timeout_s=timeout_s)

    def execute(
        self, primitive: MotionPrimitive, *, at: Any, timeout_s: float = 15.0
    ) -> InteractionOutcome:
        M = np.linalg.inv(self.drift.T_map_believed)
        R, t = M[:3, :3], M[:3, 3]
        prim = MotionPrimitive(
            primitive.type, R @ primitive.axis, R @ primitive.origin + t, primitive.label
        )
        if isinstance(at, ElementPose):
            at = ElementPose(R @ at.center + t, R @ at.normal)
        return self.robot.execute(prim, at=at, timeout_s=timeout_s)

    def stow(self) -> InteractionOutcome:
        return self.robot.stow()
