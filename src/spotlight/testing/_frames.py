"""RGB-D frames and point clouds of a switch plate on a wall, ray-cast analytically, with truth.

The scene: a wall through the world origin facing +x, and a rectangular plate (or a round knob)
centred on it that stands ``protrusion_m`` proud. The camera looks at the plate's face from
``distance_m`` at ``angle_deg`` off the wall normal (a yaw about world +z). The true pose is the
centre of the plate's face and the wall's outward normal, in the world frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from spotlight._checks import check_finite_number, check_in_range, check_positive
from spotlight._typing import ImageU8
from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics, Transform, look_at, orthonormal_basis
from spotlight.types import BBox, ElementPose, RGBDFrame

__all__ = ["DepthModel", "plane_points", "plate_points", "rgbd_frame"]

#: ``ideal``: exact depth; ``noisy``: a structured-light-like sensor (σ = 1 mm + 2.5 mm·z²,
#: 1 % dropouts); ``spot``: Spot's hand time-of-flight camera — 224 × 171 depth pixels, range
#: noise σ = 3 mm + 0.5 % of z, mixed ("flying") pixels at depth edges, registered into the
#: colour frame from 2 cm beside it (so the colour image's depth is sparse and shadowed).
DepthModel = Literal["ideal", "noisy", "spot"]

WALL_NORMAL = np.array([1.0, 0.0, 0.0])
#: Where the plate's base sits on the wall (world frame, metres).
PLATE_BASE = np.array([0.0, 0.0, 1.2])
_TOF_SIZE = (224, 171)
_TOF_BASELINE_M = 0.02
_WALL_RGB = (196, 188, 172)
_FACE_RGB = (238, 236, 230)
_SIDE_RGB = (170, 168, 160)


@dataclass(frozen=True, slots=True)
class _Plate:
    """A box on the wall: half extents (lateral, vertical) and height along the wall normal."""

    half_w: float
    half_h: float
    protrusion: float
    round: bool

    def hit(self, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each ray's first hit on the plate: ray parameter (inf: none) and surface (1 face, 2 side).

        ``origins``/``dirs`` are (N, 3) in the plate frame (x lateral, y vertical, z along the
        wall normal, base at z = 0).
        """
        n = len(dirs)
        t_face = np.full(n, np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self.protrusion - origins[:, 2]) / dirs[:, 2]
            p = origins + t[:, None] * dirs
        inside = self._inside(p[:, 0], p[:, 1]) & (t > 0)
        t_face[inside] = t[inside]
        t_side = self._side_hit(origins, dirs) if self.protrusion > 0 else np.full(n, np.inf)
        first = np.minimum(t_face, t_side)
        surface = np.where(np.isfinite(first), np.where(t_face <= t_side, 1, 2), 0)
        return first, surface

    def _inside(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        inside: np.ndarray = (
            np.hypot(x, y) <= self.half_w
            if self.round
            else (np.abs(x) <= self.half_w) & (np.abs(y) <= self.half_h)
        )
        return inside

    def _side_hit(self, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """First hit on the plate's sides (between z = 0 and the face)."""
        best = np.full(len(dirs), np.inf)
        if self.round:
            a = dirs[:, 0] ** 2 + dirs[:, 1] ** 2
            b = 2 * (origins[:, 0] * dirs[:, 0] + origins[:, 1] * dirs[:, 1])
            c = origins[:, 0] ** 2 + origins[:, 1] ** 2 - self.half_w**2
            disc = b * b - 4 * a * c
            with np.errstate(divide="ignore", invalid="ignore"):
                candidates = [(-b - np.sqrt(disc)) / (2 * a), (-b + np.sqrt(disc)) / (2 * a)]
            for t in candidates:
                with np.errstate(invalid="ignore"):
                    z = origins[:, 2] + t * dirs[:, 2]
                ok = (disc >= 0) & (t > 0) & (z >= 0) & (z <= self.protrusion)
                best = np.where(ok & (t < best), t, best)
            return best
        for axis, half in ((0, self.half_w), (1, self.half_h)):
            other, other_half = (1, self.half_h) if axis == 0 else (0, self.half_w)
            for sign in (-1.0, 1.0):
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (sign * half - origins[:, axis]) / dirs[:, axis]
                    p = origins + t[:, None] * dirs
                ok = (
                    (t > 0)
                    & (np.abs(p[:, other]) <= other_half)
                    & (p[:, 2] >= 0)
                    & (p[:, 2] <= self.protrusion)
                )
                best = np.where(ok & (t < best), t, best)
        return best

    def corners(self) -> np.ndarray:
        """(8, 3) corners of the plate's bounding box in the plate frame."""
        return np.array(
            [
                [sx * self.half_w, sy * self.half_h, z]
                for sx in (-1, 1)
                for sy in (-1, 1)
                for z in (0.0, self.protrusion)
            ]
        )


def _plate_frame() -> Transform:
    """``T_world_plate``: x lateral, y vertical (world −z … +z), z the wall normal."""
    lateral, vertical, normal = orthonormal_basis(WALL_NORMAL)
    return Transform.from_rt(
        np.stack([lateral, vertical, normal], axis=1), PLATE_BASE, "world", "plate"
    )


def _check_size(name: str, value: tuple[int, int]) -> tuple[int, int]:
    if (
        not isinstance(value, tuple)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 16 for v in value)
    ):
        raise InvalidInputError(
            f"{name}: expected (width, height) integers >= 16, got {value!r}", argument=name
        )
    return value


def _plate(plate_size_m: tuple[float, float], protrusion_m: float, shape: str) -> _Plate:
    if shape not in ("plate", "knob"):
        raise InvalidInputError(
            f"shape: expected 'plate' or 'knob', got {shape!r}", argument="shape"
        )
    if not isinstance(plate_size_m, tuple) or len(plate_size_m) != 2:
        raise InvalidInputError(
            f"plate_size_m: expected (width, height) in metres, got {plate_size_m!r}",
            argument="plate_size_m",
        )
    w, h = (check_in_range("plate_size_m", v, 0.005, 1.0) for v in plate_size_m)
    protrusion = check_in_range("protrusion_m", protrusion_m, 0.0, 0.2)
    return _Plate(w / 2, h / 2, protrusion, round=shape == "knob")


def _camera_pose(distance_m: float, angle_deg: float, target: np.ndarray) -> Transform:
    distance = check_in_range("distance_m", distance_m, 0.05, 20.0)
    angle = np.deg2rad(check_in_range("angle_deg", angle_deg, -80.0, 80.0))
    lateral, _, normal = orthonormal_basis(WALL_NORMAL)
    eye = target + distance * (np.cos(angle) * normal + np.sin(angle) * lateral)
    return look_at(eye, target)


def _cast(
    plate: _Plate, T_world_camera: Transform, K: CameraIntrinsics
) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel depth (z in the camera, metres) and surface id (0 wall, 1 face, 2 side)."""
    v, u = np.mgrid[0 : K.height, 0 : K.width].astype(np.float64)
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    dirs_c = np.stack(
        [(uv[:, 0] - K.cx) / K.fx, (uv[:, 1] - K.cy) / K.fy, np.ones(len(uv))], axis=1
    )  # z = 1: the ray parameter is the depth
    T_plate_camera = _plate_frame().inverse() @ T_world_camera
    origin = T_plate_camera.translation
    dirs = dirs_c @ T_plate_camera.rotation.T
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = -origin[2] / dirs[:, 2]
    depth = np.where(depth > 0, depth, 0.0)
    surface = np.zeros(len(uv), np.int64)
    near = _near_plate(plate, T_world_camera, K, uv)  # only these rays can hit the plate
    t_plate, hit = plate.hit(np.broadcast_to(origin, (int(near.sum()), 3)), dirs[near])
    depth[near] = np.where(hit > 0, t_plate, depth[near])
    surface[near] = hit
    return depth.reshape(K.height, K.width), surface.reshape(K.height, K.width)


def _near_plate(
    plate: _Plate, T_world_camera: Transform, K: CameraIntrinsics, uv: np.ndarray
) -> np.ndarray:
    """Pixels within the projection of the plate's bounding box (all pixels if it is behind)."""
    corners = (T_world_camera.inverse() @ _plate_frame()).apply(plate.corners())
    if np.any(corners[:, 2] <= 0):
        return np.ones(len(uv), bool)
    pix = K.project(corners)
    lo, hi = pix.min(axis=0) - 2, pix.max(axis=0) + 2
    near: np.ndarray = np.all((uv >= lo) & (uv <= hi), axis=1)
    return near


def _colour(surface: np.ndarray, rng: np.random.Generator) -> ImageU8:
    palette = np.array([_WALL_RGB, _FACE_RGB, _SIDE_RGB], np.float64)
    rgb = palette[surface] + rng.normal(0.0, 3.0, (*surface.shape, 3))
    out: ImageU8 = np.clip(rgb, 0, 255).astype(np.uint8)
    return out


def _noisy(depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    sigma = 0.001 + 0.0025 * depth**2
    out = depth + rng.normal(0.0, 1.0, depth.shape) * sigma
    return np.where(rng.random(depth.shape) < 0.01, 0.0, out)


def _flying_pixels(depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Mix foreground and background at depth edges (> 1 cm jumps), as a ToF pixel does."""
    out = depth.copy()
    pad = np.pad(depth, 1, mode="edge")
    neighbours = np.stack([pad[1:-1, :-2], pad[1:-1, 2:], pad[:-2, 1:-1], pad[2:, 1:-1]], axis=0)
    far = neighbours.max(axis=0)
    edge = (far - depth > 0.01) & (rng.random(depth.shape) < 0.5)
    mix = rng.random(depth.shape)
    out[edge] = (mix * depth + (1 - mix) * far)[edge]
    return out


def _spot_depth(
    plate: _Plate, T_world_camera: Transform, K: CameraIntrinsics, rng: np.random.Generator
) -> np.ndarray:
    """Spot-like depth in the colour frame: a 224 × 171 ToF image beside it, registered (sparse)."""
    tof_K = CameraIntrinsics.from_fov(*_TOF_SIZE, hfov_deg=np.rad2deg(2 * np.arctan(K.cx / K.fx)))
    T_camera_tof = Transform.from_rt(np.eye(3), [_TOF_BASELINE_M, 0.0, 0.0], "camera", "tof")
    tof_depth, _ = _cast(plate, T_world_camera @ T_camera_tof, tof_K)
    tof_depth = _flying_pixels(tof_depth, rng)
    tof_depth = tof_depth + rng.normal(0.0, 1.0, tof_depth.shape) * (0.003 + 0.005 * tof_depth)
    v, u = np.mgrid[0 : tof_K.height, 0 : tof_K.width].astype(np.float64)
    pts_tof = tof_K.unproject(np.stack([u.ravel(), v.ravel()], axis=1), tof_depth.ravel())
    pts = T_camera_tof.apply(pts_tof)
    uv = np.round(K.project(pts)).astype(np.int64)
    ok = (uv[:, 0] >= 0) & (uv[:, 0] < K.width) & (uv[:, 1] >= 0) & (uv[:, 1] < K.height)
    ok &= pts[:, 2] > 0
    out = np.full(K.height * K.width, np.inf)
    np.minimum.at(out, uv[ok, 1] * K.width + uv[ok, 0], pts[ok, 2])  # z-buffer
    return np.where(np.isfinite(out), out, 0.0).reshape(K.height, K.width)


def _plate_box(plate: _Plate, T_world_camera: Transform, K: CameraIntrinsics) -> BBox:
    corners = (T_world_camera.inverse() @ _plate_frame()).apply(plate.corners())
    if np.any(corners[:, 2] <= 0):
        raise InvalidInputError("distance_m: the plate is behind the camera", argument="distance_m")
    uv = K.project(corners)
    x1, y1 = np.clip(uv.min(axis=0), 0, [K.width, K.height])
    x2, y2 = np.clip(uv.max(axis=0), 0, [K.width, K.height])
    if x2 - x1 < 1 or y2 - y1 < 1:
        raise InvalidInputError(
            "distance_m: the plate is outside the image at this distance and angle",
            argument="distance_m",
        )
    return BBox(float(x1), float(y1), float(x2), float(y2))


def rgbd_frame(
    *,
    distance_m: float = 0.5,
    angle_deg: float = 0.0,
    protrusion_m: float = 0.01,
    plate_size_m: tuple[float, float] = (0.08, 0.12),
    shape: Literal["plate", "knob"] = "plate",
    depth: DepthModel = "noisy",
    image_size: tuple[int, int] = (640, 480),
    hfov_deg: float = 60.0,
    seed: int = 0,
) -> tuple[RGBDFrame, ElementPose, BBox]:
    """A registered RGB-D frame of a switch plate on a wall, its true pose and its image box.

    Args:
        distance_m: Camera to the plate's face centre, metres (0.05–20).
        angle_deg: View angle off the wall normal, degrees (−80–80; a yaw about world +z).
        protrusion_m: How far the plate stands proud of the wall, metres (0–0.2).
        plate_size_m: (width, height) of the plate, metres; a knob's diameter is the width.
        shape: ``"plate"`` (a box) or ``"knob"`` (a cylinder).
        depth: The depth sensor: see :data:`DepthModel`.
        image_size: (width, height) of the colour image, pixels.
        hfov_deg: Horizontal field of view, degrees.
        seed: Seeds the image and depth noise; the same arguments give the same bytes.

    Returns:
        ``(frame, pose, box)``: the frame (depth in metres, 0 = missing; ``T_world_camera`` set),
        the true :class:`~spotlight.types.ElementPose` (face centre, outward normal; world
        frame) and the plate's tight :class:`~spotlight.types.BBox` in pixels.

    Raises:
        InvalidInputError: Naming the argument for impossible values (negative sizes, an unknown
            depth model, a plate outside the image).

    Examples:
        >>> frame, pose, box = rgbd_frame(distance_m=0.4, angle_deg=30, depth="spot")
        >>> frame.depth.shape
        (480, 640)
    """
    if depth not in get_args(DepthModel):
        raise InvalidInputError(
            f"depth: expected one of {list(get_args(DepthModel))}, got {depth!r}", argument="depth"
        )
    width, height = _check_size("image_size", image_size)
    K = CameraIntrinsics.from_fov(width, height, hfov_deg=hfov_deg)
    plate = _plate(plate_size_m, protrusion_m, shape)
    face_centre = PLATE_BASE + plate.protrusion * WALL_NORMAL
    T_world_camera = _camera_pose(distance_m, angle_deg, face_centre)
    box = _plate_box(plate, T_world_camera, K)
    rng = np.random.default_rng(_seed(seed))
    z, surface = _cast(plate, T_world_camera, K)
    if depth == "noisy":
        z = _noisy(z, rng)
    elif depth == "spot":
        z = _spot_depth(plate, T_world_camera, K, rng)
    frame = RGBDFrame(_colour(surface, rng), z.astype(np.float32), K, T_world_camera)
    return frame, ElementPose(face_centre, WALL_NORMAL.copy()), box


def _seed(seed: int) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError(f"seed: expected an integer >= 0, got {seed!r}", argument="seed")
    return int(seed)


def plane_points(
    n: int = 1000,
    *,
    extent_m: float = 0.2,
    noise_m: float = 0.001,
    outlier_fraction: float = 0.0,
    seed: int = 0,
) -> tuple[np.ndarray, ElementPose]:
    """(n, 3) points on a square patch of the wall (world frame, metres) and the plane's truth.

    ``outlier_fraction`` of the points are spread uniformly in a cube of side ``extent_m`` in
    front of the wall; the rest have Gaussian noise ``noise_m`` along the normal.
    """
    return _patch_points(n, extent_m, noise_m, outlier_fraction, seed, plate=None)


def plate_points(
    n: int = 1000,
    *,
    protrusion_m: float = 0.01,
    plate_size_m: tuple[float, float] = (0.08, 0.12),
    extent_m: float = 0.2,
    noise_m: float = 0.001,
    outlier_fraction: float = 0.0,
    seed: int = 0,
) -> tuple[np.ndarray, ElementPose]:
    """Like :func:`plane_points` with a plate standing ``protrusion_m`` proud in the middle.

    Points inside the plate's outline lie on its face. The truth is the face centre and the
    wall normal.
    """
    plate = _plate(plate_size_m, protrusion_m, "plate")
    return _patch_points(n, extent_m, noise_m, outlier_fraction, seed, plate=plate)


def _patch_points(
    n: int,
    extent_m: float,
    noise_m: float,
    outlier_fraction: float,
    seed: int,
    *,
    plate: _Plate | None,
) -> tuple[np.ndarray, ElementPose]:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 3:
        raise InvalidInputError(f"n: expected an integer >= 3, got {n!r}", argument="n")
    extent = check_positive("extent_m", extent_m)
    noise = check_positive("noise_m", noise_m, allow_zero=True)
    outliers = check_in_range("outlier_fraction", outlier_fraction, 0.0, 1.0)
    rng = np.random.default_rng(_seed(seed))
    local = rng.uniform(-extent / 2, extent / 2, (n, 3))
    local[:, 2] = rng.normal(0.0, 1.0, n) * check_finite_number("noise_m", noise)
    height = 0.0
    if plate is not None:
        height = plate.protrusion
        local[plate._inside(local[:, 0], local[:, 1]), 2] += height
    n_out = round(outliers * n)
    local[:n_out] = rng.uniform([-extent / 2] * 2 + [0.0], [extent / 2] * 3, (n_out, 3))
    points = _plate_frame().apply(local)
    return points, ElementPose(PLATE_BASE + height * WALL_NORMAL, WALL_NORMAL.copy())
