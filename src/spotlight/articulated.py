"""Swing doors and drawers: handle matching, handle axis, hinge, lever and opening trajectory.

The paper's extension (Sec. "Extension to Swing Doors"): a handle placed eccentrically in its
front's box means a revolute door hinged at the far edge of the box; a centred handle means a
prismatic drawer pulled along the front's normal. The handle's major axis (PCA) sets the
gripper roll, and a door's trajectory is the handle's circle about the hinge,
``τ(α) = −l·[sin α, ±(1 − cos α), 0]`` in the initial handle frame, for ``α ∈ [0, π/2]``.

Differences from the authors' code, on purpose:

- the motion type is decided here (door vs drawer) by a measured eccentricity threshold;
  a handle exactly at the centre is a drawer, never a dropped detection;
- the hinge axis and the lever are 3D, from the front's fitted plane, not from pixel columns;
- a ``ROTATION`` primitive's ``origin`` lies **on the hinge axis** (DESIGN.md: a turn rotates
  about ``axis`` through ``origin``); the handle centre is kept in ``Articulation.handle_center``;
- the trajectory is composed as rotations about the hinge (no mixed Euler conventions).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from scipy.optimize import linear_sum_assignment

from spotlight._checks import (
    as_array,
    as_unit_vector,
    check_finite_number,
    check_in_range,
    check_positive,
    check_positive_int,
)
from spotlight._typing import Vec3
from spotlight.errors import InvalidInputError, PoseError, PoseFailure
from spotlight.geometry import (
    Transform,
    intersect_ray_plane,
    orthonormal_basis,
    rotation_about_axis,
)
from spotlight.pose import fit_plane_ransac
from spotlight.types import BBox, Detection, ElementPose, MotionPrimitive, MotionType, RGBDFrame

__all__ = [
    "Articulation",
    "ArticulationKind",
    "apply_opening",
    "estimate_articulation",
    "locate_handle",
    "match_handles",
    "opening_trajectory",
]

MIN_IOA = 0.9
ECCENTRICITY_THRESHOLD = 0.2
ROUND_HANDLE_RATIO = 2.0
MIN_HANDLE_POINTS = 10
_VERTICAL_FRONT_COS = 0.7  # |normal·up| below this: a vertical front


class ArticulationKind(str, enum.Enum):
    """What kind of articulated front a handle belongs to."""

    DOOR = "door"
    DRAWER = "drawer"


def _box_of(item: BBox | Detection) -> BBox:
    if isinstance(item, Detection):
        return item.bbox
    if isinstance(item, BBox):
        return item
    raise InvalidInputError(
        f"expected a BBox or Detection, got {type(item).__name__}", argument="fronts/handles"
    )


def _ioa(front: BBox, handle: BBox) -> float:
    """Intersection area over the handle's area."""
    return front.intersection_area(handle) / handle.area


def match_handles(
    fronts: Sequence[BBox | Detection],
    handles: Sequence[BBox | Detection],
    *,
    min_ioa: float = MIN_IOA,
) -> list[tuple[BBox | Detection, BBox | Detection]]:
    """Pair each handle with the front (door or drawer) that contains it.

    Score = 10·IoA + the front's confidence (1 for a plain ``BBox``), IoA = intersection
    area / handle area; the Hungarian algorithm (``scipy.optimize.linear_sum_assignment``)
    maximises the total score, and pairs with ``IoA ≤ min_ioa`` are dropped (the authors'
    threshold: 0.9, i.e. the handle lies almost entirely inside the front).

    Returns:
        ``(front, handle)`` pairs sorted by the handle's top-left corner (y, then x).

    Raises:
        InvalidInputError: If an item is not a BBox/Detection or ``min_ioa`` is outside [0, 1].
    """
    threshold = check_in_range("min_ioa", min_ioa, 0.0, 1.0)
    if not fronts or not handles:
        return []
    front_boxes = [_box_of(f) for f in fronts]
    handle_boxes = [_box_of(h) for h in handles]
    ioa = np.array([[_ioa(f, h) for h in handle_boxes] for f in front_boxes])
    conf = np.array([f.score if isinstance(f, Detection) else 1.0 for f in fronts])
    rows, cols = linear_sum_assignment(-(10.0 * ioa + conf[:, None]))
    pairs = [
        (fronts[r], handles[c]) for r, c in zip(rows, cols, strict=True) if ioa[r, c] > threshold
    ]
    return sorted(pairs, key=lambda p: (_box_of(p[1]).y1, _box_of(p[1]).x1))


class HandleAxis(NamedTuple):
    """The major axis of a handle's points (PCA)."""

    axis: (
        Vec3  # (3,) unit, world frame; sign chosen so that axis·up >= 0 (or +x/+y for a level bar)
    )
    extent: float  # length of the points along the axis, m (5th to 95th percentile)
    width: float  # the same across the axis, in the front plane, m
    is_round: bool  # extent / width below the threshold: a knob, the axis is meaningless


def handle_axis(
    points: Any, *, round_ratio: float = ROUND_HANDLE_RATIO, up: Any = (0.0, 0.0, 1.0)
) -> HandleAxis:
    """Major axis of a handle from its 3D points by PCA.

    Args:
        points: (N, 3) world points of the handle, N ≥ ``MIN_HANDLE_POINTS``; non-finite rows are
            an error (filter them first).
        round_ratio: A handle whose extent is less than ``round_ratio`` × its width is reported as
            round (a knob): ``is_round=True``.
        up: World up, used only to fix the sign of the axis.

    Raises:
        InvalidInputError: Non-finite points or a wrong shape.
        PoseError: Fewer than ``MIN_HANDLE_POINTS`` points.
    """
    pts = as_array("points", points, (None, 3))
    if len(pts) < MIN_HANDLE_POINTS:
        raise PoseError(
            f"handle_axis: too few handle points ({len(pts)} < {MIN_HANDLE_POINTS})",
            failure=PoseFailure.TOO_FEW_POINTS,
        )
    centred = pts - pts.mean(axis=0)
    _, vecs = np.linalg.eigh(centred.T @ centred / len(pts))
    axis, second = vecs[:, 2], vecs[:, 1]
    u = as_unit_vector("up", up)
    ref = (
        u
        if abs(axis @ u) > 1e-6
        else np.array([1.0, 0.0, 0.0])
        if abs(axis[0]) > 1e-6
        else np.array([0.0, 1.0, 0.0])
    )
    if axis @ ref < 0:
        axis = -axis
    along, across = centred @ axis, centred @ second
    extent = float(np.percentile(along, 95) - np.percentile(along, 5))
    width = float(np.percentile(across, 95) - np.percentile(across, 5))
    return HandleAxis(
        axis, extent, width, extent < check_positive("round_ratio", round_ratio) * max(width, 1e-9)
    )


def gripper_roll(axis: Any, up: Any = (0.0, 0.0, 1.0)) -> float:
    """Gripper roll about the approach axis that aligns the fingers with a bar handle, radians.

    ``roll = π/2 − angle(axis, up)`` with the angle between lines in [0, π/2] (the authors'
    rule): 0 for a horizontal bar, π/2 for a vertical one.
    """
    a = as_unit_vector("axis", axis)
    u = as_unit_vector("up", up)
    return math.pi / 2 - math.acos(min(1.0, abs(float(a @ u))))


@dataclass(frozen=True, slots=True)
class ArticulationQuality:
    """How much evidence an articulation estimate rests on."""

    front_inlier_ratio: float  # RANSAC inliers among the front points (handle box removed)
    front_points: int
    handle_points: int
    eccentricity: float  # signed lateral handle offset from the front centre / front width


@dataclass(frozen=True, slots=True)
class Articulation:
    """A door or drawer: its motion, in the world frame.

    Attributes:
        kind: ``DOOR`` (revolute) or ``DRAWER`` (prismatic).
        primitive: The motion primitive. Door: ``ROTATION`` about the hinge ``axis`` through a point
            on the hinge; a positive angle (right-hand rule) opens it. Drawer: ``TRANSLATION`` with
            ``axis`` = the front's outward normal; opening pulls along ``+axis``.
        handle_center: (3,) centre of the handle, m.
        normal: (3,) outward unit normal of the front (towards the robot).
        lever: Door: orthogonal distance handle → hinge axis, m; drawer: 0.
        direction: Door: +1 if the hinge axis (oriented to open) points up, −1 if down — the ``±``
            of the paper's ``τ(α)``; drawer: +1.
        handle: The handle's PCA axis.
        roll: Gripper roll for the handle, radians (:func:`gripper_roll`).
        quality: The evidence.
    """

    kind: ArticulationKind
    primitive: MotionPrimitive
    handle_center: Vec3
    normal: Vec3
    lever: float
    direction: int
    handle: HandleAxis
    roll: float
    quality: ArticulationQuality

    @property
    def axis(self) -> Vec3:
        """The motion axis (hinge for doors, pull direction for drawers)."""
        return self.primitive.axis

    @property
    def origin(self) -> Vec3:
        """A point on the hinge (doors) or the handle centre (drawers)."""
        return self.primitive.origin

    @property
    def handle_pose(self) -> ElementPose:
        """The handle centre with the front's outward normal."""
        return ElementPose(self.handle_center, self.normal)


def _edge_point(frame: RGBDFrame, u: float, v: float, normal: Vec3, offset: float) -> Vec3:
    """World point where the camera ray through pixel (u, v) meets the front plane."""
    T = frame.T_world_camera
    ray = T.rotate(frame.intrinsics.rays([[u, v]])[0])
    hit = intersect_ray_plane(T.translation, ray, normal, offset)
    if hit is None:
        raise PoseError(
            f"estimate_articulation: the ray through pixel ({u:.0f}, {v:.0f}) misses the front plane",
            failure=PoseFailure.MISSES_PLANE,
        )
    return hit


def _front_plane(
    frame: RGBDFrame, front: BBox, handle: BBox, rng: np.random.Generator, threshold: float
) -> tuple[Vec3, float, float, int, float]:
    """Plane of the front's points outside the handle box, normal towards the camera.

    Returns (normal, offset, inlier ratio, points, depth noise σ around the handle in m).
    """
    fp = frame.points(bbox=front)
    keep = ~(
        (fp.uv[:, 0] >= handle.x1)
        & (fp.uv[:, 0] <= handle.x2)
        & (fp.uv[:, 1] >= handle.y1)
        & (fp.uv[:, 1] <= handle.y2)
    )
    pts = fp.points_world[keep]
    if len(pts) < 3:
        raise PoseError(
            f"only {len(pts)} valid front points outside the handle box",
            failure=PoseFailure.TOO_FEW_POINTS,
        )
    fit = fit_plane_ransac(pts, threshold=threshold, iterations=300, rng=rng)
    if not fit.success:
        raise PoseError(f"no front plane ({fit.reason})", failure=PoseFailure.DEGENERATE)
    n = fit.normal
    if n @ (frame.T_world_camera.translation - pts.mean(axis=0)) < 0:
        n = -n
    d = float(-n @ pts[fit.inlier_mask].mean(axis=0))
    # robust noise of the front around the handle (the box grown by its own size)
    gw, gh = handle.x2 - handle.x1, handle.y2 - handle.y1
    uv = fp.uv[keep]
    near = (
        (uv[:, 0] >= handle.x1 - gw)
        & (uv[:, 0] <= handle.x2 + gw)
        & (uv[:, 1] >= handle.y1 - gh)
        & (uv[:, 1] <= handle.y2 + gh)
    )
    res = pts[near] @ n + d if near.sum() >= 20 else pts[fit.inlier_mask] @ n + d
    sigma = float(1.4826 * np.median(np.abs(res - np.median(res))))
    return n, d, fit.inlier_ratio, len(pts), sigma


def _bar_points(
    pts: np.ndarray, height: np.ndarray, sigma: float, plane_threshold: float
) -> tuple[np.ndarray, float]:
    """The handle's bar points and its protrusion (m) from the heights of the box's points.

    The heights are a mixture of the front (mean 0) and the bar (mean ``H``), both with the
    depth noise ``sigma``: ``H`` and the mixing weight by EM (a plain cut would bias ``H`` towards
    the camera by selecting the points with positive noise). Points more likely bar than front
    are the bar; with too few, the points above ``plane_threshold / 2``, else all.
    """
    s = max(sigma, 1e-3)
    above = height[height > max(2.5 * s, 0.5 * plane_threshold)]
    if len(above) < MIN_HANDLE_POINTS:
        return _above(pts, height, 0.5 * plane_threshold)
    H, w = float(np.median(above)), 0.5
    for _ in range(30):
        lb = w * np.exp(-0.5 * ((height - H) / s) ** 2)
        lf = (1 - w) * np.exp(-0.5 * (height / s) ** 2)
        r = lb / np.maximum(lb + lf, 1e-300)
        if r.sum() < 1e-9:
            break
        H_new, w = float(r @ height / r.sum()), float(np.clip(r.mean(), 1e-3, 1 - 1e-3))
        if abs(H_new - H) < 1e-5:
            H = H_new
            break
        H = H_new
    keep = r > 0.5
    if keep.sum() < MIN_HANDLE_POINTS:
        return _above(pts, height, 0.5 * plane_threshold)
    return pts[keep], H


def _above(pts: np.ndarray, height: np.ndarray, cut: float) -> tuple[np.ndarray, float]:
    sel = height > cut
    if sel.sum() < MIN_HANDLE_POINTS:
        sel = np.ones(len(pts), dtype=bool)
    return pts[sel], float(np.median(height[sel]))


class _HandleGeometry(NamedTuple):
    """The front plane (``normal·x + offset = 0``) and the handle's bar, world frame, m."""

    normal: Vec3
    offset: float
    inlier_ratio: float
    n_front: int
    bar: np.ndarray  # (N, 3) bar points
    center: Vec3  # the bar's centre: its median on the plane, lifted by the protrusion


def _handle_geometry(
    frame: RGBDFrame, front: BBox, handle: BBox, rng: np.random.Generator, plane_threshold: float
) -> _HandleGeometry:
    check_positive("plane_threshold", plane_threshold)
    handle_pts = frame.points(bbox=handle).points_world
    if len(handle_pts) < MIN_HANDLE_POINTS:
        raise PoseError(
            f"too few handle points ({len(handle_pts)} < {MIN_HANDLE_POINTS})",
            failure=PoseFailure.TOO_FEW_POINTS,
        )
    normal, offset, inlier_ratio, n_front, sigma = _front_plane(
        frame, front, handle, rng, plane_threshold
    )
    # the handle protrudes: separate bar from front points in height above the plane
    height = handle_pts @ normal + offset
    bar, protrusion = _bar_points(handle_pts, height, sigma, plane_threshold)
    center = np.median(bar - np.outer(bar @ normal + offset, normal), axis=0) + protrusion * normal
    return _HandleGeometry(normal, offset, inlier_ratio, n_front, bar, center)


def _check_boxes(front_bbox: object, handle_bbox: object) -> None:
    if not isinstance(front_bbox, BBox) or not isinstance(handle_bbox, BBox):
        raise InvalidInputError(
            "front_bbox/handle_bbox: expected BBox values", argument="handle_bbox"
        )
    if _ioa(front_bbox, handle_bbox) < 0.5:
        raise InvalidInputError(
            f"handle_bbox: {handle_bbox} is not inside the front box {front_bbox} (IoA {_ioa(front_bbox, handle_bbox):.2f})",
            argument="handle_bbox",
        )


def locate_handle(
    frame: RGBDFrame,
    front_bbox: BBox,
    handle_bbox: BBox,
    *,
    plane_threshold: float = 0.01,
    rng: np.random.Generator | int | None = 0,
) -> ElementPose:
    """The handle's centre and its front's outward normal from one RGB-D view.

    The same centre as :attr:`Articulation.handle_center` (the bar's median on the front plane,
    lifted by its protrusion), without the hinge: ``front_bbox`` need only hold enough of the
    front around the handle (a close-up's handle box grown threefold will do), so a close look
    after a drive re-locates a handle estimated from afar.

    Args:
        frame: Posed RGB-D frame.
        front_bbox: Pixels of the front around the handle (the plane is fitted outside
            ``handle_bbox``).
        handle_bbox: The handle's box, pixels; must lie inside ``front_bbox``.
        plane_threshold: RANSAC inlier distance of the front plane, m.
        rng: Seed or generator of the RANSAC.

    Returns:
        World-frame centre (m) and the front's outward unit normal (towards the camera).

    Raises:
        InvalidInputError: The handle box is not inside the front box, or ``plane_threshold <= 0``.
        PoseError: Too few valid handle or front points, or no plane.
    """
    _check_boxes(front_bbox, handle_bbox)
    gen = np.random.default_rng(rng)  # a Generator passes through
    g = _handle_geometry(frame, front_bbox, handle_bbox, gen, plane_threshold)
    return ElementPose(g.center, g.normal)


def estimate_articulation(
    frame: RGBDFrame,
    front_bbox: BBox,
    handle_bbox: BBox,
    *,
    eccentricity_threshold: float = ECCENTRICITY_THRESHOLD,
    plane_threshold: float = 0.01,
    up: Any = (0.0, 0.0, 1.0),
    rng: np.random.Generator | int | None = 0,
) -> Articulation:
    """Estimate a door's hinge or a drawer's pull axis from one RGB-D view of front and handle.

    Args:
        frame: Posed RGB-D frame seeing the whole front.
        front_bbox: Box of the door leaf / drawer front, pixels.
        handle_bbox: Box of its handle, pixels; must lie inside ``front_bbox``.
        eccentricity_threshold: ``|lateral handle offset| / front width`` above which the front is
            a door hinged at the far edge; at or below, a drawer. Measured in the simulated
            apartment (``benchmarks/articulated.py``, 100 views, boxes ± 5 px): doors |e| ≥ 0.30,
            drawers |e| ≤ 0.12; 0.2 sits in the gap.
        plane_threshold: RANSAC inlier distance of the front plane, m.
        up: World up (hinge axes of doors are near it).
        rng: Seed or generator of the RANSAC.

    Raises:
        InvalidInputError: The handle box is not inside the front box, or a bad threshold.
        PoseError: Too few valid handle or front points, or no plane.
    """
    _check_boxes(front_bbox, handle_bbox)
    thr = check_in_range("eccentricity_threshold", eccentricity_threshold, 0.0, 0.5)
    gen = np.random.default_rng(rng)  # a Generator passes through
    u = as_unit_vector("up", up)
    normal, offset, inlier_ratio, n_front, bar, center = _handle_geometry(
        frame, front_bbox, handle_bbox, gen, plane_threshold
    )
    axis_info = handle_axis(bar, up=u)

    # the front's lateral edges, in the plane's (lateral, vertical) frame with vertical = up
    # projected onto the plane: the hinge of a door is vertical, not the image column
    lateral, vertical, _ = orthonormal_basis(normal, u)
    cx, cy = (front_bbox.x1 + front_bbox.x2) / 2, (front_bbox.y1 + front_bbox.y2) / 2
    ref = _edge_point(frame, cx, cy, normal, offset)
    img_left = _edge_point(frame, front_bbox.x1, cy, normal, offset)
    if (img_left - ref) @ lateral > 0:  # orient lateral from the image's left to its right
        lateral = -lateral
    left, right = (
        _inner_edge(frame, front_bbox, x, normal, offset, ref, lateral, inner)
        for x, inner in ((front_bbox.x1, max), (front_bbox.x2, min))
    )
    width = right - left
    if width <= 1e-6:
        raise PoseError(
            "estimate_articulation: the front box has no width on the front plane",
            failure=PoseFailure.MISSES_PLANE,
        )
    on_plane = center - (center @ normal + offset) * normal
    s_handle = float((on_plane - ref) @ lateral)
    ecc = (s_handle - (left + right) / 2) / width
    quality = ArticulationQuality(inlier_ratio, n_front, len(bar), ecc)
    roll = gripper_roll(axis_info.axis, u) if not axis_info.is_round else 0.0

    if abs(ecc) <= thr:
        pull = normal - (normal @ u) * u
        if abs(normal @ u) < _VERTICAL_FRONT_COS and np.linalg.norm(pull) > 1e-9:
            pull = pull / np.linalg.norm(pull)  # drawers slide horizontally
        else:
            pull = normal
        prim = MotionPrimitive(MotionType.TRANSLATION, pull, center, label="drawer pull")
        return Articulation(
            ArticulationKind.DRAWER, prim, center, normal, 0.0, 1, axis_info, roll, quality
        )

    # hinge on the edge opposite the handle, along the front's vertical
    hinge_point = ref + (left if ecc > 0 else right) * lateral
    hinge_dir = vertical.copy()
    foot = hinge_point + ((center - hinge_point) @ hinge_dir) * hinge_dir
    lever = float(np.linalg.norm(center - foot))
    if np.cross(hinge_dir, center - foot) @ normal < 0:
        hinge_dir = -hinge_dir  # orient so that a positive rotation pulls the handle out
    direction = 1 if hinge_dir @ u >= 0 else -1
    prim = MotionPrimitive(MotionType.ROTATION, hinge_dir, foot, label="door swing")
    return Articulation(
        ArticulationKind.DOOR, prim, center, normal, lever, direction, axis_info, roll, quality
    )


def _inner_edge(
    frame: RGBDFrame,
    box: BBox,
    x: float,
    normal: Vec3,
    offset: float,
    ref: Vec3,
    lateral: Vec3,
    inner: Any,
) -> float:
    """Lateral coordinate of one vertical side of the front.

    Under perspective a vertical edge is slanted in the image and the box's side touches it at
    one corner only: of the box's two corners on that side, the one nearer the front's centre
    (``inner``: ``max`` on the left side, ``min`` on the right) lies on the edge.
    """
    s = [
        float((_edge_point(frame, x, y, normal, offset) - ref) @ lateral) for y in (box.y1, box.y2)
    ]
    return float(inner(s))


def gripper_frame(
    handle: ElementPose, *, roll: float = 0.0, up: Any = (0.0, 0.0, 1.0)
) -> Transform:
    """``T_world_gripper`` grasping a handle: x = approach (into the front, −normal), then ``roll`` about x.

    Before the roll, y is the front's lateral axis and z its vertical axis (``orthonormal_basis``).
    """
    lateral, vertical, normal = orthonormal_basis(handle.normal, up)
    R0 = np.stack([-normal, -lateral, vertical], axis=1)  # right-handed: (-n) × (-l) = v
    R = R0 @ rotation_about_axis([1.0, 0.0, 0.0], roll)
    return Transform.from_rt(R, handle.center, "world", "gripper")


def opening_trajectory(
    articulation: Articulation,
    *,
    angle: float = math.pi / 2,
    steps: int = 5,
    distance: float = 0.3,
    include_grasp: bool = False,
) -> list[Transform]:
    """Gripper waypoints ``T_world_gripper`` that open a door or a drawer from the grasp pose.

    Door: the grasp pose rotated about the hinge by ``α_k = k·angle/steps``, k = 1..steps. In the
    initial handle frame the positions are the paper's ``τ(α) = −l·[sin α, ±(1 − cos α), 0]``, and
    the orientation turns with the leaf (rotation composed about the hinge, no Euler angles).
    Drawer: ``steps`` equal pulls along the axis to ``distance`` metres. With ``include_grasp``
    the grasp pose itself (:func:`gripper_frame` at the handle, α = 0) comes first, as
    ``Robot.follow_trajectory`` (:class:`spotlight.robot.SupportsTrajectory`) expects.

    Raises:
        InvalidInputError: ``angle`` outside (0, π], ``steps`` < 1 or a non-positive ``distance``.
    """
    a = (
        float(angle)
        if isinstance(angle, (int, float)) and not isinstance(angle, bool)
        else math.nan
    )
    if not (0.0 < a <= math.pi):
        raise InvalidInputError(f"angle: must be in (0, π], got {angle!r}", argument="angle")
    steps = check_positive_int("steps", steps)
    d = check_positive("distance", distance)
    T0 = gripper_frame(articulation.handle_pose, roll=articulation.roll)
    out = [T0] if include_grasp else []
    for k in range(1, steps + 1):
        if articulation.kind is ArticulationKind.DOOR:
            R = rotation_about_axis(articulation.axis, a * k / steps)
            o = articulation.origin
            M = np.eye(4)
            M[:3, :3] = R
            M[:3, 3] = o - R @ o
            out.append(Transform(M, "world", "world") @ T0)
        else:
            shift = Transform.from_rt(
                np.eye(3), articulation.axis * d * k / steps, "world", "world"
            )
            out.append(shift @ T0)
    return out


def apply_opening(articulation: Articulation, opened: float) -> Articulation:
    """The articulation after the front moved by ``opened`` (door: radians, drawer: metres).

    Door: the handle (centre, normal, bar axis) turns about the hinge by ``opened`` (positive
    opens); the hinge primitive stays. Drawer: the handle and the primitive's origin slide
    ``opened`` metres along the pull axis. Use it to keep a scene-graph node's primitive and pose
    in step with the state after an opening.

    Raises:
        InvalidInputError: ``articulation`` is not an :class:`Articulation` or ``opened`` is not
            a finite number.
    """
    if not isinstance(articulation, Articulation):
        raise InvalidInputError(
            f"articulation: expected an Articulation, got {type(articulation).__name__}",
            argument="articulation",
        )
    amount = check_finite_number("opened", opened)
    a = articulation
    if a.kind is ArticulationKind.DOOR:
        R = rotation_about_axis(a.axis, amount)
        center = a.origin + R @ (a.handle_center - a.origin)
        handle = a.handle._replace(axis=R @ a.handle.axis)
        return dataclasses.replace(a, handle_center=center, normal=R @ a.normal, handle=handle)
    shift = amount * a.axis
    prim = MotionPrimitive(a.primitive.type, a.axis, a.origin + shift, label=a.primitive.label)
    return dataclasses.replace(a, primitive=prim, handle_center=a.handle_center + shift)


def shift_articulation(articulation: Articulation, shift: Any) -> Articulation:
    """The same articulation translated by ``shift`` (3,), m: a handle re-located after a drive."""
    d = as_array("shift", shift, (3,))
    p = articulation.primitive
    moved = MotionPrimitive(p.type, p.axis, p.origin + d, p.label)
    return dataclasses.replace(
        articulation, primitive=moved, handle_center=articulation.handle_center + d
    )
