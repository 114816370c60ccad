"""The ray caster behind spotlight.testing's frames: boxes on a wall, a pinhole, depth sensors.

The wall passes through :data:`WALL_ORIGIN` facing :data:`WALL_NORMAL` (world +x). Everything is
analytic (no mesh, no simulator), so the truth is exact.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from spotlight._checks import check_in_range
from spotlight._typing import ImageU8
from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics, Transform, look_at, orthonormal_basis
from spotlight.types import BBox, RGBDFrame

__all__: list[str] = []

#: ``ideal``: exact depth; ``noisy``: a structured-light-like sensor (σ = 1 mm + 2.5 mm·z²,
#: 1 % dropouts); ``spot``: Spot's hand time-of-flight camera — 224 × 171 depth pixels, range
#: noise σ = 3 mm + 0.5 % of z, mixed ("flying") pixels at depth edges, registered into the
#: colour frame from 2 cm beside it (so the colour image's depth is sparse and shadowed).
DepthModel = Literal["ideal", "noisy", "spot"]

WALL_NORMAL = np.array([1.0, 0.0, 0.0])
#: The wall frame's origin, world frame (metres): 1.2 m up, a switch's height.
WALL_ORIGIN = np.array([0.0, 0.0, 1.2])
_TOF_SIZE = (224, 171)
_TOF_BASELINE_M = 0.02
_WALL_RGB = (196, 188, 172)
#: (face, side) colours of the boxes, in order; the last repeats.
_BOX_RGB = (((238, 236, 230), (170, 168, 160)), ((90, 90, 96), (60, 60, 64)))


@dataclass(frozen=True, slots=True)
class Box:
    """A box (or a cylinder) standing on the wall, in the wall frame (metres).

    ``half_w``/``half_h``: half extents along the wall's lateral and vertical axes (a cylinder's
    radius is ``half_w``); ``protrusion``: height along the wall normal above its base;
    ``x``/``y``: its centre on the wall; ``z0``: its base above the wall (on another box's face).
    """

    half_w: float
    half_h: float
    protrusion: float
    round: bool = False
    x: float = 0.0
    y: float = 0.0
    z0: float = 0.0

    @property
    def face_centre(self) -> np.ndarray:
        """(3,) centre of the face, wall frame."""
        return np.array([self.x, self.y, self.z0 + self.protrusion])

    def hit(self, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each ray's first hit on the box: ray parameter (inf: none) and surface (1 face, 2 side).

        ``origins``/``dirs`` are (N, 3) in the wall frame.
        """
        origins = origins - np.array([self.x, self.y, self.z0])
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
        """(8, 3) corners of the box, wall frame."""
        return np.array(
            [
                [self.x + sx * self.half_w, self.y + sy * self.half_h, self.z0 + z]
                for sx in (-1, 1)
                for sy in (-1, 1)
                for z in (0.0, self.protrusion)
            ]
        )


def wall_frame() -> Transform:
    """``T_world_wall``: x lateral, y vertical, z the wall's outward normal; origin at WALL_ORIGIN."""
    lateral, vertical, normal = orthonormal_basis(WALL_NORMAL)
    return Transform.from_rt(
        np.stack([lateral, vertical, normal], axis=1), WALL_ORIGIN, "world", "wall"
    )


def to_world(points_wall: np.ndarray) -> np.ndarray:
    """Wall-frame points (N, 3) or (3,) in the world frame."""
    out: np.ndarray = wall_frame().apply(np.atleast_2d(points_wall)).reshape(np.shape(points_wall))
    return out


def check_image_size(value: tuple[int, int]) -> tuple[int, int]:
    """``image_size`` as (width, height), each an int ≥ 16."""
    if (
        not isinstance(value, tuple)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 16 for v in value)
    ):
        raise InvalidInputError(
            f"image_size: expected (width, height) integers >= 16, got {value!r}",
            argument="image_size",
        )
    return value


def check_seed(seed: int) -> int:
    """``seed`` as an int ≥ 0."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError(f"seed: expected an integer >= 0, got {seed!r}", argument="seed")
    return int(seed)


def check_depth_model(depth: str) -> DepthModel:
    """``depth`` as one of :data:`DepthModel`."""
    if depth not in get_args(DepthModel):
        raise InvalidInputError(
            f"depth: expected one of {list(get_args(DepthModel))}, got {depth!r}", argument="depth"
        )
    return depth  # type: ignore[return-value]


def camera_facing(distance_m: float, angle_deg: float, target_world: np.ndarray) -> Transform:
    """``T_world_camera`` looking at ``target_world`` from ``distance_m``, ``angle_deg`` off-normal.

    The angle is a yaw about world +z.
    """
    distance = check_in_range("distance_m", distance_m, 0.05, 20.0)
    angle = np.deg2rad(check_in_range("angle_deg", angle_deg, -80.0, 80.0))
    lateral, _, normal = orthonormal_basis(WALL_NORMAL)
    eye = target_world + distance * (np.cos(angle) * normal + np.sin(angle) * lateral)
    return look_at(eye, target_world)


def cast(
    boxes: Sequence[Box], T_world_camera: Transform, K: CameraIntrinsics
) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel depth (camera z, metres) and surface id.

    Surface ids: 0 the wall, ``2i + 1`` the face and ``2i + 2`` a side of ``boxes[i]``.
    """
    v, u = np.mgrid[0 : K.height, 0 : K.width].astype(np.float64)
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    dirs_c = np.stack(
        [(uv[:, 0] - K.cx) / K.fx, (uv[:, 1] - K.cy) / K.fy, np.ones(len(uv))], axis=1
    )  # z = 1: the ray parameter is the depth
    T_wall_camera = wall_frame().inverse() @ T_world_camera
    origin = T_wall_camera.translation
    dirs = dirs_c @ T_wall_camera.rotation.T
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = -origin[2] / dirs[:, 2]
    depth = np.where(depth > 0, depth, 0.0)
    surface = np.zeros(len(uv), np.int64)
    for i, box in enumerate(boxes):
        near = _near(box, T_world_camera, K, uv)  # only these rays can hit the box
        t_box, hit = box.hit(np.broadcast_to(origin, (int(near.sum()), 3)), dirs[near])
        closer = (hit > 0) & ((surface[near] == 0) | (t_box < depth[near]))
        depth[near] = np.where(closer, t_box, depth[near])
        surface[near] = np.where(closer, hit + 2 * i, surface[near])
    return depth.reshape(K.height, K.width), surface.reshape(K.height, K.width)


def _near(box: Box, T_world_camera: Transform, K: CameraIntrinsics, uv: np.ndarray) -> np.ndarray:
    """Pixels within the projection of the box's corners (all pixels if a corner is behind)."""
    corners = (T_world_camera.inverse() @ wall_frame()).apply(box.corners())
    if np.any(corners[:, 2] <= 0):
        return np.ones(len(uv), bool)
    pix = K.project(corners)
    lo, hi = pix.min(axis=0) - 2, pix.max(axis=0) + 2
    near: np.ndarray = np.all((uv >= lo) & (uv <= hi), axis=1)
    return near


def colour(surface: np.ndarray, rng: np.random.Generator) -> ImageU8:
    """Flat colours per surface id with a little sensor noise, (H, W, 3) uint8."""
    n_boxes = (int(surface.max()) + 1) // 2
    faces = [_BOX_RGB[min(i, len(_BOX_RGB) - 1)] for i in range(n_boxes)]
    palette = np.array([_WALL_RGB] + [c for pair in faces for c in pair], np.float64)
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
    boxes: Sequence[Box], T_world_camera: Transform, K: CameraIntrinsics, rng: np.random.Generator
) -> np.ndarray:
    """Spot-like depth in the colour frame: a 224 × 171 ToF image beside it, registered (sparse)."""
    tof_K = CameraIntrinsics.from_fov(*_TOF_SIZE, hfov_deg=np.rad2deg(2 * np.arctan(K.cx / K.fx)))
    T_camera_tof = Transform.from_rt(np.eye(3), [_TOF_BASELINE_M, 0.0, 0.0], "camera", "tof")
    tof_depth, _ = cast(boxes, T_world_camera @ T_camera_tof, tof_K)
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


def render(
    boxes: Sequence[Box],
    T_world_camera: Transform,
    K: CameraIntrinsics,
    depth: DepthModel,
    rng: np.random.Generator,
) -> RGBDFrame:
    """The registered RGB-D frame of ``boxes`` on the wall through ``depth``'s sensor model."""
    z, surface = cast(boxes, T_world_camera, K)
    if depth == "noisy":
        z = _noisy(z, rng)
    elif depth == "spot":
        z = _spot_depth(boxes, T_world_camera, K, rng)
    return RGBDFrame(colour(surface, rng), z.astype(np.float32), K, T_world_camera)


def image_box(box: Box, T_world_camera: Transform, K: CameraIntrinsics) -> BBox:
    """The tight pixel box of ``box`` as seen (its corners' projection, clipped to the image).

    Raises:
        InvalidInputError: Naming ``distance_m`` when it is behind the camera or out of view.
    """
    corners = (T_world_camera.inverse() @ wall_frame()).apply(box.corners())
    if np.any(corners[:, 2] <= 0):
        raise InvalidInputError(
            "distance_m: the target is behind the camera", argument="distance_m"
        )
    uv = K.project(corners)
    x1, y1 = np.clip(uv.min(axis=0), 0, [K.width, K.height])
    x2, y2 = np.clip(uv.max(axis=0), 0, [K.width, K.height])
    if x2 - x1 < 1 or y2 - y1 < 1:
        raise InvalidInputError(
            "distance_m: the target is outside the image at this distance and angle",
            argument="distance_m",
        )
    return BBox(float(x1), float(y1), float(x2), float(y2))
