"""Ray-cast RGB-D rendering with procedural materials, simple lighting and sensor effects."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics, Transform, as_transform
from spotlight.sim._models import SwitchElement, World
from spotlight.sim._scene import Scene, build_scene
from spotlight.types import BBox, ElementPose, RGBDFrame

__all__ = ["ElementTruth", "RenderedFrame", "SensorModel", "default_intrinsics", "render"]


@dataclass(frozen=True, slots=True)
class SensorModel:
    """Noise and exposure of the simulated hand RGB-D camera (defaults ≈ a commodity sensor).

    Depth: ``z + N(0, σ(z))`` with ``σ(z) = depth_sigma_a + depth_sigma_b · z²`` (metres),
    quantised to ``depth_quantum``; 0 (invalid) outside ``[min_range, max_range]``, where
    nothing is hit, on back faces (camera inside geometry), at grazing angles, with
    probability ``edge_dropout`` on depth edges and ``dark_dropout`` on dark surfaces.
    RGB: exposure gain ``exposure · exp(N(0, exposure_jitter))``, sRGB gamma, Gaussian blur
    of ``blur_sigma`` pixels and additive noise of ``rgb_noise`` (8-bit units).
    """

    depth_sigma_a: float = 0.001
    depth_sigma_b: float = 0.0025
    depth_quantum: float = 0.001
    min_range: float = 0.12
    max_range: float = 4.0
    edge_dropout: float = 0.5
    edge_threshold: float = 0.03
    dark_dropout: float = 0.5
    dark_threshold: float = 0.04
    grazing_cos: float = 0.1
    exposure: float = 1.0
    exposure_jitter: float = 0.12
    rgb_noise: float = 2.0
    blur_sigma: float = 0.6

    def depth_sigma(self, z: Any) -> Any:
        """σ(z) in metres for depth ``z`` (metres; scalar or array)."""
        return self.depth_sigma_a + self.depth_sigma_b * np.asarray(z) ** 2

    @classmethod
    def ideal(cls) -> SensorModel:
        """No noise, no dropout, no exposure variation, no blur (for tests and templates)."""
        return cls(
            depth_sigma_a=0.0,
            depth_sigma_b=0.0,
            depth_quantum=0.0,
            edge_dropout=0.0,
            dark_dropout=0.0,
            grazing_cos=0.0,
            exposure_jitter=0.0,
            rgb_noise=0.0,
            blur_sigma=0.0,
        )


@dataclass(frozen=True, slots=True)
class ElementTruth:
    """Ground truth of one element visible in a rendered frame.

    Attributes:
        element_id: Id in ``world.elements``.
        kind: ``"switch"``, ``"door_handle"`` or ``"drawer_handle"``.
        bbox: Occlusion-aware box of the element's visible pixels (casing plus protruding
            parts), continuous pixel coordinates: the outer borders of the extreme pixels.
        pose: World-frame :class:`ElementPose` (casing front centre, outward normal).
        pixels: Number of visible pixels.
        model: Switch model name (``None`` for handles).
        truncated: Whether the box touches the image border.
    """

    element_id: str
    kind: str
    bbox: BBox
    pose: ElementPose
    pixels: int
    model: str | None = None
    truncated: bool = False


@dataclass(frozen=True, slots=True)
class RenderedFrame:
    """A rendered RGB-D frame with its ground truth.

    Attributes:
        frame: The :class:`~spotlight.types.RGBDFrame` (true ``T_world_camera``).
        truth: Visible elements, ordered as in ``world.elements``.
        instance: (H, W) int32 index into ``world.elements`` of the element hit by each
            pixel's ray, -1 elsewhere.
        labels: (H, W) int8: 0 background, 1 switch, 2 handle, 3 distractor.
        exposure: The exposure gain used.
    """

    frame: RGBDFrame
    truth: list[ElementTruth]
    instance: np.ndarray = field(repr=False)
    labels: np.ndarray = field(repr=False)
    exposure: float = 1.0


def default_intrinsics(width: int = 640, height: int = 480) -> CameraIntrinsics:
    """The simulated hand camera: 60° horizontal field of view, square pixels, centred.

    At 640×480 this is fx = fy ≈ 554 px, close to a commodity gripper RGB-D camera.

    Raises:
        InvalidInputError: For a non-positive size or one above 4096 px.
    """
    for name, val in (("width", width), ("height", height)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or not 0 < val <= 4096:
            raise InvalidInputError(
                f"{name}: must be an integer in [1, 4096], got {val!r}", argument=name
            )
    f = 0.5 * 640 / np.tan(np.deg2rad(30.0)) * (width / 640)
    return CameraIntrinsics(f, f, (width - 1) / 2, (height - 1) / 2, int(width), int(height))


def _rays(world: World, K: CameraIntrinsics) -> np.ndarray:
    key = ("rays", K.fx, K.fy, K.cx, K.cy, K.width, K.height)
    cache = world._cache.setdefault("rays", {})
    if key not in cache:
        u, v = np.meshgrid(
            np.arange(K.width, dtype=np.float32), np.arange(K.height, dtype=np.float32)
        )
        d = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], axis=-1).reshape(
            -1, 3
        )
        if len(cache) > 8:
            cache.clear()
        cache[key] = d
    out: np.ndarray = cache[key]
    return out


def _inv_norms(world: World, K: CameraIntrinsics, d_cam: np.ndarray) -> np.ndarray:
    key = ("inv", K.fx, K.fy, K.cx, K.cy, K.width, K.height)
    cache = world._cache.setdefault("rays", {})
    if key not in cache:
        cache[key] = (1.0 / np.linalg.norm(d_cam, axis=1)).astype(np.float32)
    out: np.ndarray = cache[key]
    return out


def _noise_bank(world: World, shape: tuple[int, ...]) -> np.ndarray:
    """A cached float32 N(0, 1) bank larger than ``shape``; frames crop it at random offsets."""
    cache = world._cache.setdefault("noise", {})
    if shape not in cache:
        r = np.random.default_rng(12345 + len(shape))
        cache[shape] = r.standard_normal(
            (shape[0] + 97, shape[1] + 89, *shape[2:]), dtype=np.float32
        )
    bank: np.ndarray = cache[shape]
    return bank


def _crop_noise(bank: np.ndarray, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    y = int(rng.integers(0, bank.shape[0] - shape[0] + 1))
    x = int(rng.integers(0, bank.shape[1] - shape[1] + 1))
    n = bank[y : y + shape[0], x : x + shape[1]]
    if rng.random() < 0.5:
        n = n[::-1]
    if rng.random() < 0.5:
        n = n[:, ::-1]
    return n


def _shade(
    scene: Scene, attr: np.ndarray, px: tuple[np.ndarray, np.ndarray, np.ndarray], nrm: np.ndarray
) -> np.ndarray:
    """(M, 3) float32 reflected radiance (albedo × irradiance) of hit points.

    ``px`` holds the (M,) x, y, z world coordinates of the points (1-D arrays: the hot path
    avoids (M, 3) broadcasts, which are slow in numpy), ``nrm`` the (M, 3) unit normals.
    """
    p0, p1, p2 = px
    # procedural materials: tri-planar metric coordinates on the dominant normal axis
    ax = attr[:, 12]  # dominant axis of the face normal
    c1 = np.where(ax == 0, p1, p0)
    c2 = np.where(ax == 2, p1, p2)
    sc = attr[:, 8]
    ti = (c1 * sc).astype(np.int32) & 255
    tj = (c2 * sc).astype(np.int32) & 255
    mult = 1.0 + attr[:, 7] * (scene.tiles[attr[:, 6].astype(np.int32), tj, ti] - 1.0)
    n_z = nrm[:, 2]
    base = scene.ambient * (0.8 + 0.2 * n_z) + scene.key_strength * np.maximum(
        cv2.transform(nrm.reshape(-1, 1, 3), scene.key_dir[None, :]).reshape(-1), 0.0
    )
    # lamps: coloured irradiance per channel
    lamp_irr: list[np.ndarray] | None = None
    if len(scene.lamp_pos):
        n_x, n_y = nrm[:, 0], nrm[:, 1]
        lamp_irr = [base.copy(), base.copy(), base.copy()]
        for lp, rgb in zip(scene.lamp_pos.astype(np.float32), scene.lamp_rgb, strict=True):
            lx, ly, lz = lp[0] - p0, lp[1] - p1, lp[2] - p2
            d2 = lx * lx + ly * ly + lz * lz
            cos = (lx * n_x + ly * n_y + lz * n_z) / np.sqrt(d2 + 1e-9)
            w = np.maximum(cos, 0.0) * (0.9 / (1.0 + 2.0 * d2))
            for k in range(3):
                lamp_irr[k] += w * rgb[k]
    out = np.empty((len(base), 3), np.float32)
    if lamp_irr is None:
        s = mult * base
        for k in range(3):
            out[:, k] = attr[:, k] * s
    else:
        for k in range(3):
            out[:, k] = attr[:, k] * mult * lamp_irr[k]
    # textured faces (switch fronts, decor): exact face coordinates on the few pixels concerned
    sel = np.flatnonzero(attr[:, 11] >= 0)
    if len(sel):
        f = attr[sel, 11].astype(np.int64)
        d = np.stack([p0[sel], p1[sel], p2[sel]], axis=1) - scene.origin[f]
        s_ = np.einsum("ij,ij->i", d, scene.u[f])
        t_ = np.einsum("ij,ij->i", d, scene.v[f])
        rect = scene.tex_rect[f]
        ext = scene.extent[f]
        col = rect[:, 0] + np.clip(s_ / np.maximum(ext[:, 0], 1e-6), 0, 1) * (rect[:, 2] - 1)
        row = rect[:, 1] + np.clip(t_ / np.maximum(ext[:, 1], 1e-6), 0, 1) * (rect[:, 3] - 1)
        tex = scene.atlas[row.astype(np.int32), col.astype(np.int32)]
        if lamp_irr is None:
            out[sel] = tex * base[sel, None]
        else:
            out[sel] = tex * np.stack([lamp_irr[k][sel] for k in range(3)], axis=1)
    return out


def render(
    world: World,
    T_world_camera: Transform | Any,
    intrinsics: CameraIntrinsics,
    *,
    rng: np.random.Generator,
    sensor: SensorModel | None = None,
    min_pixels: int = 12,
    timestamp: float | None = None,
    with_depth: bool = True,
) -> RenderedFrame:
    """Render an RGB-D frame of ``world`` seen from ``T_world_camera``.

    Args:
        world: The world (its current state: switch, lamp, door and drawer states).
        T_world_camera: Camera pose, OpenCV camera frame (x right, y down, z forward), a
            :class:`~spotlight.geometry.Transform` or (4, 4) array.
        intrinsics: Pinhole camera; the images are ``intrinsics.height × intrinsics.width``.
        rng: Random generator for the sensor noise.
        sensor: Noise model; default :class:`SensorModel` ``()``.
        min_pixels: An element needs at least this many visible pixels to appear in ``truth``.
        timestamp: Stored in the frame.
        with_depth: ``False`` skips the depth sensor model (the frame's depth is all 0), for
            RGB-only uses such as detector datasets.

    Returns:
        :class:`RenderedFrame`: the frame (rgb (H, W, 3) uint8, depth (H, W) float32 metres,
        0 = invalid) and the ground truth of the visible elements.

    Raises:
        InvalidInputError: For a non-rigid ``T_world_camera``, wrong argument types.
    """
    T = as_transform(T_world_camera, "T_world_camera")
    if not isinstance(world, World):
        raise InvalidInputError(
            f"world: expected a World, got {type(world).__name__}", argument="world"
        )
    if not isinstance(intrinsics, CameraIntrinsics):
        raise InvalidInputError("intrinsics: expected a CameraIntrinsics", argument="intrinsics")
    if not isinstance(rng, np.random.Generator):
        raise InvalidInputError("rng: expected a numpy.random.Generator", argument="rng")
    sensor = SensorModel() if sensor is None else sensor
    if not isinstance(sensor, SensorModel):
        raise InvalidInputError("sensor: expected a SensorModel", argument="sensor")
    H, W = intrinsics.height, intrinsics.width
    scene = build_scene(world)
    R = T.matrix[:3, :3].astype(np.float32)
    origin = T.matrix[:3, 3].astype(np.float32)
    d_cam = _rays(world, intrinsics)
    d_world = cv2.transform(d_cam.reshape(-1, 1, 3), R).reshape(-1, 3)
    rays = np.empty((H * W, 6), np.float32)
    rays[:, :3] = origin
    rays[:, 3:] = d_world
    o3d = _o3d()
    ans = scene.raycaster.cast_rays(o3d.core.Tensor.from_numpy(rays))
    t_hit = ans["t_hit"].numpy()
    nrm = ans["primitive_normals"].numpy()
    tri = ans["primitive_ids"].numpy().astype(np.int64)
    n_tri = len(scene.tri_face)
    miss = ~np.isfinite(t_hit)
    tri[miss] = n_tri
    inv_len = _inv_norms(world, intrinsics, d_cam)
    cos = -np.einsum("ij,ij->i", d_world, nrm) * inv_len
    back = (cos <= 0) & ~miss
    tri[back] = n_tri + 1
    z = np.where(miss | back, np.float32(0.0), t_hit)
    px = (
        origin[0] + d_world[:, 0] * z,
        origin[1] + d_world[:, 1] * z,
        origin[2] + d_world[:, 2] * z,
    )
    attr = np.take(scene.tri_attr, tri, axis=0)
    lin = _shade(scene, attr, px, nrm)
    gain = (
        float(sensor.exposure * np.exp(rng.normal(0.0, sensor.exposure_jitter)))
        if sensor.exposure_jitter > 0
        else sensor.exposure
    )
    if scene.has_emission:
        lin += attr[:, 3:6]
    x = cv2.min(cv2.max(lin * np.float32(gain), 0.0), 1.0)
    rgb: np.ndarray = cv2.convertScaleAbs(cv2.pow(x, 1 / 2.2), alpha=255.0).reshape(H, W, 3)
    if sensor.blur_sigma > 0:
        rgb = cv2.GaussianBlur(rgb, (0, 0), sensor.blur_sigma)
    if sensor.rgb_noise > 0:
        noise = _crop_noise(_noise_bank(world, (H, W, 3)), (H, W, 3), rng)
        rgb = cv2.add(rgb, noise * np.float32(sensor.rgb_noise), dtype=cv2.CV_8U)
    # depth
    if not with_depth:
        dimg = np.zeros((H, W), np.float32)
    else:
        dimg = z.reshape(H, W)
        valid = (dimg >= sensor.min_range) & (dimg <= sensor.max_range)
        drop = np.zeros(H * W, bool)
        if sensor.grazing_cos > 0:
            drop |= cos < sensor.grazing_cos
        if sensor.dark_dropout > 0:
            dark = np.flatnonzero(
                (lin[:, 0] + lin[:, 1] + lin[:, 2]) * np.float32(gain / 3) < sensor.dark_threshold
            )
            drop[dark[rng.random(len(dark)) < sensor.dark_dropout]] = True
        drop2 = drop.reshape(H, W)
        if sensor.edge_dropout > 0:
            k = np.ones((3, 3), np.uint8)
            spread = cv2.dilate(dimg, k) - cv2.erode(dimg, k)
            edge = spread > sensor.edge_threshold * (1 + dimg)
            ey, ex = np.nonzero(edge & valid)
            keep = rng.random(len(ey)) < sensor.edge_dropout
            drop2[ey[keep], ex[keep]] = True
        if sensor.depth_sigma_a > 0 or sensor.depth_sigma_b > 0:
            nz = _crop_noise(_noise_bank(world, (H, W)), (H, W), rng)
            dimg = (
                dimg
                + (
                    np.float32(sensor.depth_sigma_a)
                    + np.float32(sensor.depth_sigma_b) * dimg * dimg
                )
                * nz
            )
        if sensor.depth_quantum > 0:
            dimg = np.round(dimg * np.float32(1 / sensor.depth_quantum)) * np.float32(
                sensor.depth_quantum
            )
        dimg = np.where(valid & ~drop2, dimg, np.float32(0.0)).astype(np.float32)
    # ground truth
    inst = attr[:, 9].astype(np.int32)
    labels = attr[:, 10].astype(np.int8)
    inst2 = inst.reshape(H, W)
    truth = _truth(world, inst, W, H, min_pixels)
    frame = RGBDFrame(rgb, dimg, intrinsics, T, timestamp=timestamp)
    return RenderedFrame(frame, truth, inst2, labels.reshape(H, W), gain)


def _truth(world: World, inst: np.ndarray, W: int, H: int, min_pixels: int) -> list[ElementTruth]:
    px = np.flatnonzero(inst >= 0)
    if len(px) == 0:
        return []
    own = inst[px]
    order = np.argsort(own, kind="stable")
    own, px = own[order], px[order]
    ids, start, counts = np.unique(own, return_index=True, return_counts=True)
    out = []
    for k, s0, c in zip(ids, start, counts, strict=True):
        if c < min_pixels:
            continue
        sel = px[s0 : s0 + c]
        u = sel % W
        v = sel // W
        u0, u1, v0, v1 = int(u.min()), int(u.max()), int(v.min()), int(v.max())
        e = world.elements[int(k)]
        out.append(
            ElementTruth(
                element_id=e.element_id,
                kind=e.kind,
                bbox=BBox(u0 - 0.5, v0 - 0.5, u1 + 0.5, v1 + 0.5),
                pose=e.pose,
                pixels=int(c),
                model=e.model if isinstance(e, SwitchElement) else None,
                truncated=u0 == 0 or v0 == 0 or u1 == W - 1 or v1 == H - 1,
            )
        )
    return out


def _o3d() -> Any:
    from spotlight._deps import require

    return require("open3d", extra="core")
