"""An independent RGB-D generator: switch plates and knobs standing proud of a wall.

Written for ``benchmarks/pose_protruding.py`` (the pose fit was tuned and reported on it) without
any code of ``spotlight.sim`` or ``spotlight.testing``:
the scene is ray-cast analytically (wall plane, the plate as a box with its side faces, an
optional knob cylinder or rocker box on the plate) and the depth image gets a sensor model:

* axial noise growing with range and incidence angle (Nguyen et al. 2012's Kinect model,
  ``sigma = k (1.2 mm + 1.9 mm/m² (z - 0.4 m)²) + 0.1 mm/√z · θ² / (π/2 - θ)²``, with a
  per-frame sensor factor ``k``), plus a smooth low-frequency wobble and 1 mm quantisation;
* dropouts: scattered pixels, a few blobs, grazing-angle loss and a stereo-shadow band on the
  far side of depth edges;
* flying pixels: at depth edges, some pixels take a depth between the two sides.

Truth follows the project's convention: the centre of the plate's front face and the wall's
outward normal (the plate face is parallel to the wall). Frames: world z-up; OpenCV camera.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from spotlight.geometry import CameraIntrinsics, Transform, look_at, orthonormal_basis
from spotlight.types import BBox, ElementPose, RGBDFrame

F = npt.NDArray[np.float64]

KINDS = ("plate", "knob", "rocker")


@dataclass(frozen=True)
class Plate:
    """One element on a wall (metres, world frame).

    ``wall_point`` is the plate's centre on the wall; its front face is ``protrusion`` in front
    along ``normal``. ``knob_*`` (a cylinder) and ``rocker_*`` (a box) sit on the front face.
    """

    kind: str
    wall_point: F
    normal: F
    width: float
    height: float
    protrusion: float
    knob_radius: float = 0.0
    knob_height: float = 0.0
    rocker_size: tuple[float, float] = (0.0, 0.0)
    rocker_height: float = 0.0

    @property
    def truth(self) -> ElementPose:
        """Front-face centre and outward wall normal."""
        return ElementPose(self.wall_point + self.protrusion * self.normal, self.normal)


@dataclass(frozen=True)
class Noise:
    """Depth sensor model (see the module docstring); ``scale=0`` gives exact depth."""

    scale: float = 1.0
    wobble: float = 0.0004  # smooth error amplitude at 1 m, metres (grows with z)
    quantum: float = 0.001
    dropout: float = 0.02
    blobs: int = 2
    grazing_deg: float = 75.0
    shadow_px: int = 2
    flying: float = 0.5  # share of edge pixels that fly
    edge_jump: float = 0.004


EXACT = Noise(0.0, 0.0, 0.0, 0.0, 0, 90.0, 0, 0.0)


def sample_plate(rng: np.random.Generator, *, kind: str | None = None) -> Plate:
    """A random element: plate 5–15 cm, 0–20 mm proud; a knob 10–30 mm or a rocker 2–8 mm."""
    k = kind if kind is not None else str(rng.choice(KINDS, p=[0.6, 0.25, 0.15]))
    yaw = rng.uniform(-np.pi, np.pi)
    normal = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    wall_point = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.8, 1.5)])
    w = rng.uniform(0.05, 0.15)
    h = float(np.clip(w * rng.uniform(0.7, 1.5), 0.05, 0.15))
    p = rng.uniform(0.0, 0.02)
    plate = Plate(k, wall_point, normal, float(w), h, float(p))
    if k == "knob":
        r = rng.uniform(0.15, 0.3) * min(w, h)
        return replace(plate, knob_radius=float(r), knob_height=float(rng.uniform(0.01, 0.03)))
    if k == "rocker":
        size = (float(rng.uniform(0.4, 0.7) * w), float(rng.uniform(0.4, 0.7) * h))
        return replace(plate, rocker_size=size, rocker_height=float(rng.uniform(0.002, 0.008)))
    return plate


def sample_camera(
    plate: Plate,
    rng: np.random.Generator,
    *,
    distance: tuple[float, float] = (0.3, 1.5),
    max_angle_deg: float = 60.0,
) -> Transform:
    """``T_world_camera`` 0.3–1.5 m from the plate, up to 60° off its normal, aimed near it."""
    lat, ver, n = orthonormal_basis(plate.normal)
    theta = np.deg2rad(max_angle_deg) * np.sqrt(rng.uniform())  # uniform over the cone's area
    phi = rng.uniform(0, 2 * np.pi)
    d = rng.uniform(*distance)
    c = plate.truth.center
    eye = c + d * (np.cos(theta) * n + np.sin(theta) * (np.cos(phi) * lat + np.sin(phi) * ver))
    aim = (
        c + rng.uniform(-0.3, 0.3) * plate.width * lat + rng.uniform(-0.3, 0.3) * plate.height * ver
    )
    return look_at(eye, aim)


def _box_hit(o: F, d: F, lo: F, hi: F) -> tuple[F, npt.NDArray[np.int64]]:
    """Ray/axis-aligned-box entry distance (inf on a miss) and the entry face's axis (0, 1, 2)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - o) / d
        t2 = (hi - o) / d
    tn = np.minimum(t1, t2)
    tf = np.maximum(t1, t2)
    tn = np.where(np.isnan(tn), -np.inf, tn)
    tf = np.where(np.isnan(tf), np.inf, tf)
    axis = np.argmax(tn, axis=-1)
    t_in = tn.max(axis=-1)
    t_out = tf.min(axis=-1)
    hit = (t_in <= t_out) & (t_in > 0)
    return np.where(hit, t_in, np.inf), axis


def _cylinder_hit(o: F, d: F, r: float, z0: float, z1: float) -> tuple[F, npt.NDArray[np.bool_]]:
    """Ray/capped-cylinder (axis z, radius r, z in [z0, z1]) entry distance and whether it is the cap."""
    a = d[..., 0] ** 2 + d[..., 1] ** 2
    b = 2 * (o[..., 0] * d[..., 0] + o[..., 1] * d[..., 1])
    c = o[..., 0] ** 2 + o[..., 1] ** 2 - r * r
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        ts = (-b - np.sqrt(disc)) / (2 * a)
        zs = o[..., 2] + ts * d[..., 2]
        side = np.where((disc >= 0) & (ts > 0) & (zs >= z0) & (zs <= z1), ts, np.inf)
        tc = (z1 - o[..., 2]) / d[..., 2]
        px = o[..., 0] + tc * d[..., 0]
        py = o[..., 1] + tc * d[..., 1]
        cap = np.where((tc > 0) & (px**2 + py**2 <= r * r), tc, np.inf)
    return np.minimum(side, cap), cap <= side


def raycast(
    plate: Plate,
    T_world_camera: Transform,
    K: CameraIntrinsics,
    roi: tuple[int, int, int, int] | None = None,
) -> tuple[F, F]:
    """Exact depth (h, w) metres (z along the camera axis; inf where nothing is hit) and the
    incidence angle (h, w) radians of the surface hit, over pixels ``roi = (u0, v0, u1, v1)``
    (the whole image by default)."""
    u0, v0, u1, v1 = roi if roi is not None else (0, 0, K.width, K.height)
    v, u = np.mgrid[v0:v1, u0:u1].astype(np.float64)
    rays_cam = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], axis=-1)
    lat, ver, n = orthonormal_basis(plate.normal)
    R_sw = np.stack([lat, ver, n])  # surface <- world
    o = R_sw @ (T_world_camera.translation - plate.wall_point)
    d = rays_cam @ (R_sw @ T_world_camera.rotation).T  # (H, W, 3) in the surface frame
    o_b = np.broadcast_to(o, d.shape)
    normals = np.eye(3)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_wall = np.where(d[..., 2] < 0, -o[2] / d[..., 2], np.inf)
    t = np.where(t_wall > 0, t_wall, np.inf)
    face = np.full(t.shape, 2)
    hw, hh, p = plate.width / 2, plate.height / 2, plate.protrusion
    parts: list[tuple[F, F]] = []
    if p > 0:
        parts.append((np.array([-hw, -hh, -0.01]), np.array([hw, hh, p])))
    if plate.rocker_height > 0:
        rw, rh = plate.rocker_size[0] / 2, plate.rocker_size[1] / 2
        parts.append((np.array([-rw, -rh, p - 1e-6]), np.array([rw, rh, p + plate.rocker_height])))
    for lo, hi in parts:
        tb, ax = _box_hit(o_b, d, lo, hi)
        closer = tb < t
        t = np.where(closer, tb, t)
        face = np.where(closer, ax, face)
    radial = np.zeros(d.shape)
    cyl = np.zeros(t.shape, dtype=bool)
    if plate.knob_height > 0:
        tk, is_cap = _cylinder_hit(o_b, d, plate.knob_radius, p - 1e-6, p + plate.knob_height)
        closer = tk < t
        t = np.where(closer, tk, t)
        face = np.where(closer & is_cap, 2, face)
        cyl = closer & ~is_cap
        hit = o_b + np.where(np.isfinite(t), t, 0.0)[..., None] * d
        radial[..., :2] = hit[..., :2]
        radial /= np.maximum(np.linalg.norm(radial, axis=-1, keepdims=True), 1e-12)
    nrm = np.where(cyl[..., None], radial, normals[face])
    cos_inc = np.abs(np.einsum("hwi,hwi->hw", nrm, d)) / np.linalg.norm(d, axis=-1)
    return t, np.arccos(np.clip(cos_inc, 0.0, 1.0))


def _smooth_field(rng: np.random.Generator, shape: tuple[int, int], cells: int = 6) -> F:
    """A smooth random field of unit amplitude: bilinear upsampling of a coarse normal grid."""
    H, W = shape
    g = rng.normal(size=(cells + 1, cells + 1))
    y = np.linspace(0, cells, H)
    x = np.linspace(0, cells, W)
    y0 = np.minimum(y.astype(int), cells - 1)
    x0 = np.minimum(x.astype(int), cells - 1)
    fy, fx = (y - y0)[:, None], (x - x0)[None, :]
    a = g[y0][:, x0]
    b = g[y0][:, x0 + 1]
    c = g[y0 + 1][:, x0]
    e = g[y0 + 1][:, x0 + 1]
    out: F = (1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * c + fx * e)
    return out


def apply_noise(z: F, incidence: F, rng: np.random.Generator, noise: Noise) -> F:
    """The sensor model on an exact depth image (inf = no hit); returns 0 where no measurement."""
    z = z.copy()
    valid = np.isfinite(z)
    zz = np.where(valid, z, 1.0)
    H, W = z.shape
    if noise.scale > 0:
        th = np.minimum(incidence, np.deg2rad(85))
        sigma = (
            noise.scale * (0.0012 + 0.0019 * (zz - 0.4) ** 2)
            + 0.0001 / np.sqrt(zz) * th**2 / (np.pi / 2 - th) ** 2
        )
        z = z + rng.normal(size=z.shape) * sigma
    if noise.wobble > 0:
        z = z + noise.wobble * zz**2 * _smooth_field(rng, (H, W))
    if noise.flying > 0 or noise.shadow_px > 0:
        # depth edges: a neighbour (right or below) differs by more than edge_jump
        zf = np.where(valid, zz, 1e3)
        jump_x = np.abs(np.diff(zf, axis=1)) > noise.edge_jump
        jump_y = np.abs(np.diff(zf, axis=0)) > noise.edge_jump
        if noise.flying > 0:
            t = rng.uniform(size=z.shape)
            fx = np.zeros(z.shape, dtype=bool)
            fx[:, :-1] = jump_x & (rng.uniform(size=jump_x.shape) < noise.flying)
            z = np.where(fx, t * zf + (1 - t) * np.roll(zf, -1, axis=1), z)
            fy = np.zeros(z.shape, dtype=bool)
            fy[:-1] = jump_y & (rng.uniform(size=jump_y.shape) < noise.flying)
            z = np.where(fy & ~fx, t * zf + (1 - t) * np.roll(zf, -1, axis=0), z)
        if noise.shadow_px > 0:
            # the far side of a horizontal depth edge loses a band (the projector's shadow)
            far_right = np.zeros(z.shape, dtype=bool)
            far_right[:, 1:] = jump_x & (zf[:, 1:] > zf[:, :-1])
            band = far_right.copy()
            for k in range(1, noise.shadow_px):
                band[:, k:] |= far_right[:, :-k]
            z = np.where(band, 0.0, z)
    drop = np.zeros(z.shape, dtype=bool)
    if noise.dropout > 0:
        drop |= rng.uniform(size=z.shape) < noise.dropout * rng.uniform(0, 2)
    for _ in range(int(rng.integers(0, noise.blobs + 1))):
        cy, cx = rng.uniform(0, H), rng.uniform(0, W)
        r = rng.uniform(2.0, 20.0)  # pixels
        yy, xx = np.ogrid[0:H, 0:W]
        drop |= (yy - cy) ** 2 + (xx - cx) ** 2 < r * r
    drop |= incidence > np.deg2rad(noise.grazing_deg)
    if noise.quantum > 0:
        z = np.round(z / noise.quantum) * noise.quantum
    z = np.where(drop | ~np.isfinite(z) | (z <= 0), 0.0, z)
    return z


def plate_box(plate: Plate, T_world_camera: Transform, K: CameraIntrinsics) -> BBox:
    """The exact box of the plate: its front face and base corners (and a knob's top) projected."""
    lat, ver, n = orthonormal_basis(plate.normal)
    hw, hh = plate.width / 2, plate.height / 2
    corners = [
        plate.wall_point + a * hw * lat + b * hh * ver + z * n
        for a in (-1, 1)
        for b in (-1, 1)
        for z in (0.0, plate.protrusion)
    ]
    if plate.knob_height > 0:
        top = plate.wall_point + (plate.protrusion + plate.knob_height) * n
        ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        r = plate.knob_radius
        corners += [top + r * (np.cos(t) * lat + np.sin(t) * ver) for t in ang]
    uv = K.project(T_world_camera.inverse().apply(np.array(corners)))
    return BBox(uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max())


def perturb_box(box: BBox, rng: np.random.Generator, max_frac: float = 0.15) -> BBox:
    """Each side moved outward or inward by U(-max_frac, max_frac) of the box's size (looser,
    tighter, shifted)."""
    w, h = box.width, box.height
    d = rng.uniform(-max_frac, max_frac, 4) * np.array([w, h, w, h])
    return BBox(box.x1 - d[0], box.y1 - d[1], box.x2 + d[2], box.y2 + d[3])


def loosen(box: BBox, frac: float) -> BBox:
    """The box with every side moved out by ``frac`` of its size."""
    w, h = box.width, box.height
    return BBox(box.x1 - frac * w, box.y1 - frac * h, box.x2 + frac * w, box.y2 + frac * h)


def render(
    plate: Plate,
    T_world_camera: Transform,
    K: CameraIntrinsics,
    rng: np.random.Generator,
    noise: Noise = Noise(),
    *,
    roi_scale: float = 3.0,
) -> tuple[RGBDFrame, BBox]:
    """A posed RGB-D frame of ``plate`` (grey shading as RGB) and the plate's exact box.

    Only the pixels within ``roi_scale`` × the plate's box are rendered (the rest has no
    depth): :func:`estimate_pose` looks at most at the box × 1.5 of a box 30 % loose.
    """
    box = plate_box(plate, T_world_camera, K)
    W, H = K.width, K.height
    r = box.expand(roi_scale)
    u0, v0 = max(0, int(r.x1)), max(0, int(r.y1))
    u1, v1 = min(W, int(np.ceil(r.x2)) + 1), min(H, int(np.ceil(r.y2)) + 1)
    depth = np.zeros((H, W), np.float32)
    rgb = np.zeros((H, W, 3), np.uint8)
    if u1 > u0 and v1 > v0:
        z, inc = raycast(plate, T_world_camera, K, (u0, v0, u1, v1))
        sensor = replace(noise, scale=noise.scale * float(rng.uniform(0.7, 1.5)))
        depth[v0:v1, u0:u1] = apply_noise(z, inc, rng, sensor)
        rgb[v0:v1, u0:u1] = np.clip(255 * np.cos(inc), 0, 255).astype(np.uint8)[..., None]
    return RGBDFrame(rgb, depth, K, T_world_camera), box


def intrinsics() -> CameraIntrinsics:
    """640 × 480, 60° horizontal field of view (fx ≈ 554 px)."""
    return CameraIntrinsics.from_fov(640, 480, hfov_deg=60)
