"""Single-view pose of a functional element from an RGB-D frame and its bounding box."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from pydantic import ConfigDict, Field

from spotlight._checks import check_config
from spotlight._config import FrozenConfig
from spotlight._typing import PointsF64, Vec3
from spotlight.errors import InvalidInputError, PoseError, PoseFailure
from spotlight.geometry import intersect_ray_plane
from spotlight.pose._face import box_center_on_plane, choose_face, plate_center
from spotlight.pose._layers import LayerFit, fit_layers, layer_plane, normal_sigma_deg
from spotlight.pose._ransac import PlaneFit, fit_plane_ransac
from spotlight.types import BBox, ElementPose, RGBDFrame

__all__ = [
    "EstimateQuality",
    "PoseConfig",
    "PoseEstimate",
    "estimate_pose",
]

logger = logging.getLogger(__name__)

CenterMode = Literal["depth", "plane", "surface", "face"]

_UP: Vec3 = np.array([0.0, 0.0, 1.0])  # world z-up (DESIGN)

#: Default valid depth range ``(0, MAX_DEPTH]`` in metres (:attr:`PoseConfig.max_depth`): RGB-D
#: sensors measure a few metres; a larger value (e.g. a corrupt 3e38) is no measurement.
MAX_DEPTH = 100.0


class PoseConfig(FrozenConfig):
    """Settings of :func:`estimate_pose` (pydantic, frozen; an impossible value names its field).

    Use as ``estimate_pose(frame, box, config=PoseConfig(center_mode="plane"))``.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    ransac_threshold: float = Field(
        0.004, gt=0, description="Plane (and layer) inlier distance, metres."
    )
    ransac_iterations: int = Field(300, ge=1, description="Most RANSAC hypotheses.")
    ransac_sample_size: int = Field(3, ge=3, description="Points per RANSAC hypothesis.")
    ransac_confidence: float | None = Field(
        0.999, gt=0, lt=1, description="Early-stop confidence; None runs every iteration."
    )
    plane_bbox_scale: float = Field(
        1.5,
        gt=0,
        le=100,
        description="The plane is fitted on the box scaled by this about its centre.",
    )
    stride: int = Field(1, ge=1, description="Use every stride-th pixel for the plane fit.")
    max_points: int = Field(
        8000,
        ge=3,
        description="Raise the stride until the plane fit uses at most this many pixels.",
    )
    center_window: int = Field(
        2, ge=0, description="Half-size (px) of the window whose median depth gives the centre."
    )
    center_mode: CenterMode = Field(
        "face",
        description="'face': the middle of the region standing out of the wall, on the plate's "
        "face layer (the box-centre ray's hit on the wall for a flush plate); "
        "'depth': window median depth at the box centre (plane ray hit when empty); "
        "'plane': the box-centre ray's hit on the fitted plane; 'surface': its hit on the "
        "back-most well-supported surface parallel to that plane (the casing face, not a knob).",
    )
    max_layers: int = Field(
        3,
        ge=0,
        le=8,
        description="Parallel layers (wall, plate face, knob face) fitted with one shared "
        "normal; 0 fits a single RANSAC plane (the pre-0.2 behaviour).",
    )
    face_min_span: float = Field(
        0.6,
        gt=0,
        le=1,
        description="'face' mode: a layer in front of the wall is the plate's face if what "
        "stands out beyond halfway to it spans this share of the box in both axes (a knob on "
        "a flush plate spans less).",
    )
    surface_bbox_scale: float = Field(
        0.8,
        gt=0,
        le=100,
        description="'surface' mode looks at the box scaled by this (avoids the wall).",
    )
    surface_min_support: float = Field(
        0.15, gt=0, le=1, description="'surface' mode: least share of points a surface needs."
    )
    min_inlier_ratio: float = Field(
        0.0, ge=0, le=1, description="Raise PoseError below this plane inlier share."
    )
    seed: int = Field(0, ge=0, description="RANSAC seed (the estimate is deterministic).")
    max_depth: float = Field(
        MAX_DEPTH,
        gt=0,
        le=1e4,
        description="Depths beyond this many metres are no measurement (counted in n_far), and "
        "a centre farther than this from the camera raises PoseError.",
    )


@dataclass(frozen=True, slots=True)
class EstimateQuality:
    """How much evidence a single-view pose rests on; use it to reject weak estimates.

    Attributes:
        n_pixels: Pixels of the plane-fit region (after clipping and stride).
        n_valid: Of those, pixels with a finite, positive depth.
        n_nan: Pixels with NaN depth (ignored).
        n_inf: Pixels with ±inf depth (ignored).
        n_nonpositive: Pixels with depth 0 or below (ignored).
        valid_fraction: ``n_valid / n_pixels`` in [0, 1].
        n_inliers: Plane inliers.
        inlier_ratio: ``n_inliers / n_valid``.
        rms: Inlier RMS distance to the plane, metres.
        center_source: ``"face"`` (on the plate's face layer: the middle of what stands out
            of the wall, or the box's edges cast onto a flush plate), ``"depth"`` (window
            median), ``"plane"`` (ray hit on the fitted plane) or ``"surface"`` (ray hit on the
            back-most supported parallel surface).
        center_depth: Depth of the centre along the camera z axis, metres.
        n_far: Pixels with a finite depth beyond ``max_depth`` (ignored).
        normal_sigma_deg: Predicted standard error of the normal, degrees: the least-squares
            plane's ``rms / sqrt(Σ in-plane spread²)`` over its inliers (the weakest in-plane
            direction), what :func:`~spotlight.pose.average_poses` weights by.
        view_angle_deg: Angle between the normal and the direction to the camera, degrees.
    """

    n_pixels: int
    n_valid: int
    n_nan: int
    n_inf: int
    n_nonpositive: int
    valid_fraction: float
    n_inliers: int
    inlier_ratio: float
    rms: float
    center_source: CenterMode
    center_depth: float
    n_far: int = 0
    normal_sigma_deg: float = float("nan")
    view_angle_deg: float = float("nan")

    @property
    def n_invalid(self) -> int:
        """Ignored pixels (NaN, inf, non-positive or beyond ``max_depth``)."""
        return self.n_nan + self.n_inf + self.n_nonpositive + self.n_far


@dataclass(frozen=True, slots=True)
class PoseEstimate:
    """:func:`estimate_pose` output: the pose, its quality and the plane fit (world frame)."""

    pose: ElementPose
    quality: EstimateQuality
    plane: PlaneFit


_DEFAULT = PoseConfig()


def _crop_bounds(bbox: BBox, width: int, height: int) -> tuple[int, int, int, int]:
    """Integer pixel range [u0, u1) × [v0, v1) whose centres lie in ``bbox`` (as RGBDFrame.points)."""
    b = bbox.clip(width, height)
    u0, v0 = math.ceil(b.x1), math.ceil(b.y1)
    u1, v1 = min(width, math.floor(b.x2) + 1), min(height, math.floor(b.y2) + 1)
    return u0, v0, u1, v1


def _window_depth(frame: RGBDFrame, u: float, v: float, half: int, max_depth: float) -> float:
    """Median valid depth in the (2·half+1)² window around pixel (u, v); NaN when none is valid."""
    H, W = frame.shape
    i, j = round(u), round(v)
    if not (0 <= i < W and 0 <= j < H):
        return float("nan")
    win = frame.depth[max(0, j - half) : j + half + 1, max(0, i - half) : i + half + 1]
    z = win[np.isfinite(win) & (win > 0) & (win <= max_depth)]
    return float(np.median(z)) if z.size else float("nan")


def _scaled(bbox: BBox, scale: float, field: str) -> BBox:
    """``bbox`` scaled about its centre, an error naming the user's ``bbox`` and ``field``."""
    if scale == 1.0:
        return bbox
    try:
        return bbox.expand(scale)
    except InvalidInputError as exc:
        raise InvalidInputError(
            f"bbox: {bbox} scaled by config.{field} = {scale:g} is not a usable box: {exc}",
            argument="bbox",
        ) from exc


def estimate_pose(frame: RGBDFrame, bbox: BBox, *, config: PoseConfig = _DEFAULT) -> PoseEstimate:
    """Estimate an element's world-frame centre and interaction normal from one RGB-D frame.

    The normal comes from parallel planes (``max_layers``: the wall, a plate's face, a knob's
    face) fitted with one shared normal to the valid depth points of the box scaled by
    ``plane_bbox_scale`` — never a plane slicing across plate and wall — and is the
    least-squares plane of the best-supported layer, oriented out of the surface (towards the
    camera); ``max_layers=0`` fits one RANSAC plane instead. The centre (``center_mode``):

    * ``"face"`` (default): on the plate's face layer, at the middle of the region standing out
      of the wall (for a flush plate: the box's edges cast onto the wall);
    * ``"surface"``: the box centre's ray hit on the back-most surface parallel to the plane
      that holds at least ``surface_min_support`` of the points in the box scaled by
      ``surface_bbox_scale`` — the casing's face, not a protruding knob, lever or button;
    * ``"plane"``: the box centre's ray hit on the fitted plane itself;
    * ``"depth"``: the median valid depth of a small window at the box centre (the authors'
      approach, without their slow cubic interpolation over the whole image).

    When the chosen source has no data (no valid depth in the window, too few points) the
    fitted plane is used.
    Pixels with NaN, inf, 0 or negative depth, or a depth beyond ``config.max_depth`` (100 m by
    default), are ignored and counted in the quality; a centre farther than ``max_depth`` from
    the camera (a ray that grazes the plane, a box centre far outside the image) raises.

    Args:
        frame: The posed RGB-D frame (its ``T_world_camera`` gives the world frame).
        bbox: The element's box, full-image pixels (clipped to the image).
        config: The settings (see :class:`PoseConfig`).

    Returns:
        :class:`PoseEstimate`: ``.pose`` is the :class:`~spotlight.types.ElementPose` (world
        frame), with its :class:`EstimateQuality` and the :class:`PlaneFit`.

    Raises:
        PoseError: If the box has no valid depth, fewer than 3 valid points, only collinear
            points, a plane with too little support, or a centre beyond ``max_depth``.
        InvalidInputError: For a bad argument (e.g. a box outside the image, a ``config`` that
            is not a :class:`PoseConfig`).

    Examples:
        >>> from spotlight.geometry import CameraIntrinsics
        >>> K = CameraIntrinsics.from_fov(64, 48, hfov_deg=60)
        >>> frame = RGBDFrame(np.zeros((48, 64, 3), np.uint8), np.full((48, 64), 0.5, np.float32),
        ...                   K, np.eye(4))
        >>> pose = estimate_pose(frame, BBox(20, 14, 44, 34)).pose
        >>> (pose.normal.round(6) + 0.0).tolist(), round(float(pose.center[2]), 6)
        ([0.0, 0.0, -1.0], 0.5)
    """
    if not isinstance(frame, RGBDFrame):
        raise InvalidInputError(
            f"frame: expected an RGBDFrame, got {type(frame).__name__}", argument="frame"
        )
    if not isinstance(bbox, BBox):
        raise InvalidInputError(
            f"bbox: expected a BBox, got {type(bbox).__name__}", argument="bbox"
        )
    cfg = check_config(config, PoseConfig)
    stride = cfg.stride
    max_points = cfg.max_points
    H, W = frame.shape
    fit_box = _scaled(bbox, cfg.plane_bbox_scale, "plane_bbox_scale")
    u0, v0, u1, v1 = _crop_bounds(fit_box, W, H)
    w_px, h_px = max(u1 - u0, 0), max(v1 - v0, 0)
    if w_px * h_px > max_points:
        stride = max(stride, math.ceil(math.sqrt(w_px * h_px / max_points)))
        while math.ceil(w_px / stride) * math.ceil(h_px / stride) > max_points:
            stride += 1
    raw = frame.depth[v0:v1:stride, u0:u1:stride]
    n_pixels = int(raw.size)
    n_nan = int(np.count_nonzero(np.isnan(raw)))
    n_inf = int(np.count_nonzero(np.isinf(raw)))
    n_nonpos = int(np.count_nonzero(raw <= 0))
    n_far = int(np.count_nonzero(np.isfinite(raw) & (raw > cfg.max_depth)))
    fp = frame.points(bbox=fit_box, stride=stride)
    T = frame.T_world_camera
    near = T.inverse().apply(fp.points_world)[:, 2] <= cfg.max_depth
    pts = fp.points_world[near]
    uv_pts = fp.uv[near]
    n_valid = len(pts)
    where = f"bbox {bbox}"
    if n_valid == 0:
        raise PoseError(
            f"no valid depth in {where}: all {n_pixels} pixels are NaN ({n_nan}), inf ({n_inf}), "
            f"<= 0 ({n_nonpos}) or beyond max_depth = {cfg.max_depth:g} m ({n_far})",
            failure=PoseFailure.NO_DEPTH,
        )
    if n_valid < 3:
        raise PoseError(
            f"fewer than 3 valid depth points in {where}: got {n_valid}",
            failure=PoseFailure.TOO_FEW_POINTS,
        )
    plane, layers = _fit(pts, cfg, where)
    cam = T.translation
    normal: Vec3 = np.array(layers.normal if layers is not None else plane.normal, np.float64)
    # orient out of the surface, towards the camera that sees it
    c_mean = pts[plane.inlier_mask].mean(axis=0)
    if normal @ (cam - c_mean) < 0:
        normal = -normal
    offset = plane.offset if normal @ plane.normal > 0 else -plane.offset
    u, v = bbox.center
    K = frame.intrinsics
    ray_cam = np.array([(u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0])
    source: CenterMode = cfg.center_mode
    center_pt: Vec3 | None = None
    z = (
        _window_depth(frame, u, v, cfg.center_window, cfg.max_depth)
        if cfg.center_mode == "depth"
        else float("nan")
    )
    if cfg.center_mode == "face" and layers is not None:
        sign = 1.0 if normal @ layers.normal > 0 else -1.0
        offs = sign * layers.offsets  # along the outward normal
        order = np.argsort(offs)
        s_out = pts @ normal
        choice = choose_face(offs[order], s_out, uv_pts, bbox, cfg.face_min_span)
        wall_s, face_s = float(offs[order][choice.wall]), float(offs[order][choice.face])
        # the face's offset: the back-most well-supported surface among the box's inner points
        # beyond halfway from the wall (buttons on the face, or merged layers, do not pull it)
        inner_s = s_out[
            _inside(uv_pts, _scaled(bbox, cfg.surface_bbox_scale, "surface_bbox_scale"))
        ]
        if choice.face != choice.wall:
            inner_s = inner_s[inner_s > 0.5 * (wall_s + face_s)]
        s_off = _surface_offset(inner_s, cfg.ransac_threshold, cfg.surface_min_support)
        face_s = face_s if s_off is None else s_off
        offset = -face_s
        if len(offs) > 1:  # a proud face, or a knob on a flush plate: the middle of what stands out
            front_s = float(offs[order][max(choice.face, 1)])
            rows = ((uv_pts[:, 1] - v0) // stride).astype(np.int64)
            cols = ((uv_pts[:, 0] - u0) // stride).astype(np.int64)
            grid = (rows, cols, (int(raw.shape[0]), int(raw.shape[1])))
            center_pt = plate_center(pts, grid, normal, wall_s, front_s, face_s, _UP)
        if center_pt is None:
            center_pt = box_center_on_plane(bbox, K, T, normal, offset, _UP)
        if center_pt is None:
            source = "plane"
    elif cfg.center_mode in ("surface", "face"):
        source = "surface"
        inner = _scaled(bbox, cfg.surface_bbox_scale, "surface_bbox_scale")
        uv = uv_pts
        sel = (
            (uv[:, 0] >= inner.x1)
            & (uv[:, 0] <= inner.x2)
            & (uv[:, 1] >= inner.y1)
            & (uv[:, 1] <= inner.y2)
        )
        q = pts[sel]
        s_pts = q[:, 0] * normal[0] + q[:, 1] * normal[1] + q[:, 2] * normal[2]
        s_off = _surface_offset(s_pts, cfg.ransac_threshold, cfg.surface_min_support)
        if s_off is None:
            source = "plane"
        else:
            offset = -s_off
    # a box centre far outside the image or a grazing ray can overflow: checked below, not warned
    with np.errstate(over="ignore", invalid="ignore"):
        if center_pt is not None:
            center = center_pt
            z = float(T.inverse().apply(center)[2])
        elif math.isfinite(z):
            center = T.apply(ray_cam * z)
        else:
            if source == "depth":
                source = "plane"
            hit = intersect_ray_plane(cam, T.rotate(ray_cam), normal, offset)
            if hit is None:
                raise PoseError(
                    f"the centre ray of {where} does not meet the fitted plane",
                    failure=PoseFailure.MISSES_PLANE,
                )
            center = hit
            z = float((T.inverse().apply(hit))[2])
        distance = float(np.linalg.norm(center - cam))
    if not (math.isfinite(distance) and distance <= cfg.max_depth):
        raise PoseError(
            f"the centre of {where} would be {distance:.3g} m from the camera, beyond "
            f"max_depth = {cfg.max_depth:g} m (a ray grazing the plane or a box centre far "
            "outside the image)",
            failure=PoseFailure.MISSES_PLANE,
        )
    quality = EstimateQuality(
        n_pixels=n_pixels,
        n_valid=n_valid,
        n_nan=n_nan,
        n_inf=n_inf,
        n_nonpositive=n_nonpos,
        valid_fraction=n_valid / n_pixels if n_pixels else 0.0,
        n_inliers=plane.n_inliers,
        inlier_ratio=plane.inlier_ratio,
        rms=plane.rms,
        center_source=source,
        center_depth=z,
        n_far=n_far,
        normal_sigma_deg=normal_sigma_deg(pts[plane.inlier_mask], normal, plane.rms),
        view_angle_deg=float(
            np.degrees(np.arccos(np.clip(normal @ (cam - center) / max(distance, 1e-12), -1, 1)))
        ),
    )
    logger.debug(
        "pose from %s: %d/%d valid, inliers %.2f, centre from %s",
        where,
        n_valid,
        n_pixels,
        plane.inlier_ratio,
        source,
    )
    return PoseEstimate(ElementPose(center, normal), quality, plane)


def _inside(uv: npt.NDArray[np.float64], box: BBox) -> npt.NDArray[np.bool_]:
    """Which pixels ``uv`` (N, 2) lie in ``box``."""
    out: npt.NDArray[np.bool_] = (
        (uv[:, 0] >= box.x1) & (uv[:, 0] <= box.x2) & (uv[:, 1] >= box.y1) & (uv[:, 1] <= box.y2)
    )
    return out


def _fit(pts: PointsF64, cfg: PoseConfig, where: str) -> tuple[PlaneFit, LayerFit | None]:
    """The plane fit of :func:`estimate_pose`: parallel layers (``cfg.layers``) or one RANSAC plane.

    With layers, the returned :class:`PlaneFit` is the best-supported layer (the wall or the
    plate's face) with the shared normal; its inliers are the points on any layer.
    """
    rng = np.random.default_rng(cfg.seed)
    layers = None
    if cfg.max_layers > 0:
        layers = fit_layers(
            pts,
            threshold=cfg.ransac_threshold,
            rng=rng,
            max_layers=cfg.max_layers,
            hypotheses=min(cfg.ransac_iterations, 128),
        )
    if layers is not None and len(layers.offsets):
        plane = layer_plane(pts, layers, cfg.ransac_threshold)
        if plane.success and plane.inlier_ratio >= cfg.min_inlier_ratio:
            return plane, layers
        if plane.success:
            raise PoseError(
                f"plane fit failed in {where}: no plane with enough support: "
                f"{plane.inlier_ratio:.2f} of the points, need {cfg.min_inlier_ratio:.2f}",
                failure=PoseFailure.DEGENERATE,
            )
    plane = fit_plane_ransac(
        pts,
        threshold=cfg.ransac_threshold,
        iterations=cfg.ransac_iterations,
        sample_size=cfg.ransac_sample_size,
        rng=np.random.default_rng(cfg.seed),
        confidence=cfg.ransac_confidence,
        min_inlier_ratio=cfg.min_inlier_ratio,
    )
    if not plane.success:
        if "collinear" in plane.reason or "identical" in plane.reason:
            raise PoseError(
                f"all valid points in {where} are collinear: {plane.reason}",
                failure=PoseFailure.DEGENERATE,
            )
        raise PoseError(
            f"plane fit failed in {where}: {plane.reason}", failure=PoseFailure.DEGENERATE
        )
    return plane, None


def _surface_offset(s: npt.NDArray[np.float64], thr: float, min_support: float) -> float | None:
    """Offset (along the outward normal) of the back-most surface with enough support, or None.

    ``s`` holds the points' signed offsets ``normal · p`` (larger = nearer the camera). The
    support of an offset is the number of points within ``± thr/2`` of it; the first offset
    (from the back) whose support reaches ``min_support · len(s)`` starts the surface, its mode
    is the best-supported offset within ``thr/2`` in front of it, and the result is the median of
    the points within ``± thr/2`` of that mode.
    """
    if len(s) < 3:
        return None
    h = thr / 2
    ss = np.sort(s)
    support = np.searchsorted(ss, ss + h, "right") - np.searchsorted(ss, ss - h, "left")
    need = max(3.0, min_support * len(ss))
    first = np.flatnonzero(support >= need)
    if not len(first):
        return None
    i = int(first[0])
    j_end = int(np.searchsorted(ss, ss[i] + h, "right"))
    j = i + int(np.argmax(support[i:j_end]))
    lo, hi = np.searchsorted(ss, [ss[j] - h, ss[j] + h])
    return float(np.median(ss[lo:hi])) if hi > lo else float(ss[j])
