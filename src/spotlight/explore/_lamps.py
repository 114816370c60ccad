"""Pure lamp-image geometry: crops, the glow centre, exposure, and whether a view shows a lamp.

Everything here is a function of frames, scene nodes and explicit parameters (pixels, metres in
the world frame); nothing moves a robot or asks a VLM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from spotlight._typing import ImageU8
from spotlight.scene_graph import OrientedBox, SceneNode
from spotlight.types import BBox, RGBDFrame

__all__ = [
    "CropGeometry",
    "LampShot",
    "crop_geometry",
    "cut_square",
    "exposure_gain",
    "glow_centre",
    "lamp_region",
    "match_exposure",
    "pair_crops",
    "shoot_lamp",
    "view_shows_lamp",
]

#: ``(u, v, half)``: crop centre and half its side, pixels.
CropGeometry = tuple[float, float, float]

_NEAR_Z = 0.05  # points closer to the camera than this (m) count as behind it
_GLOW = 240  # a pixel glows when all its channels are at least this
_CLIPPED = 235  # luminance at or above this carries no exposure information


@dataclass(frozen=True, slots=True)
class LampShot:
    """One hand-camera frame of one lamp, with the lamp's crop and where the lamp should be.

    Attributes:
        frame: The whole RGB-D frame (its pose in the frame the lamp node is in).
        crop: (h, w, 3) uint8 RGB square about the lamp's predicted place (the frame when the
            lamp is behind the camera).
        region: The lamp's box grown by the search margin, in ``frame`` pixels, or ``None``.
        geometry: The predicted crop ``(u, v, half)`` in ``frame`` pixels, or ``None``.
    """

    frame: RGBDFrame
    crop: ImageU8
    region: BBox | None
    geometry: CropGeometry | None


def crop_geometry(
    frame: RGBDFrame,
    lamp: SceneNode,
    *,
    crop_size_m: float | None,
    crop_scale: float,
    min_crop_px: int,
) -> CropGeometry | None:
    """Where to crop ``lamp`` in ``frame``: ``(u, v, half side)`` pixels, or None when behind.

    The side is ``crop_size_m`` metres at the lamp (default ``crop_scale`` × the largest side of
    the lamp's box, 0.8 m without a box), at least ``min_crop_px`` pixels.
    """
    K = frame.intrinsics
    p_cam = frame.T_world_camera.inverse().apply(lamp.position)
    if p_cam[2] <= _NEAR_Z:
        return None
    uv = K.project(p_cam[None, :])[0]
    side = crop_size_m
    if side is None:
        side = 0.8 if lamp.box is None else crop_scale * float(lamp.box.extent.max())
    half = max(min_crop_px / 2, K.fx * side / 2 / p_cam[2])
    return float(uv[0]), float(uv[1]), float(half)


def cut_square(rgb: ImageU8, u: float, v: float, half: float) -> ImageU8:
    """A square of side ``2 half + 1`` px about (u, v), shifted inside ``rgb`` (all of it below 8 px)."""
    H, W = rgb.shape[:2]
    side = min(int(2 * half) + 1, W, H)
    if side < 8:
        return rgb
    x0 = min(max(0, round(u - side / 2)), W - side)
    y0 = min(max(0, round(v - side / 2)), H - side)
    return np.ascontiguousarray(rgb[y0 : y0 + side, x0 : x0 + side])


def lamp_region(frame: RGBDFrame, lamp: SceneNode, *, search_margin: float) -> BBox | None:
    """The lamp's box grown by ``search_margin`` m (the residual drift), in ``frame`` pixels.

    ``None`` without a box, when a corner is behind the camera, or when it is under 2 px.
    """
    if lamp.box is None:
        return None
    b = lamp.box
    pts = OrientedBox(b.center, b.extent + 2 * search_margin, b.R_world_box).corners()
    p_cam = frame.T_world_camera.inverse().apply(pts)
    if np.any(p_cam[:, 2] <= _NEAR_Z):
        return None
    uv = frame.intrinsics.project(p_cam)
    H, W = frame.shape
    x1, y1 = max(0.0, float(uv[:, 0].min())), max(0.0, float(uv[:, 1].min()))
    x2, y2 = min(float(W), float(uv[:, 0].max())), min(float(H), float(uv[:, 1].max()))
    if x2 - x1 < 2 or y2 - y1 < 2:
        return None
    return BBox(x1, y1, x2, y2)


def shoot_lamp(
    frame: RGBDFrame,
    lamp: SceneNode,
    *,
    crop_size_m: float | None,
    crop_scale: float,
    min_crop_px: int,
    search_margin: float,
) -> LampShot:
    """The :class:`LampShot` of ``lamp`` in ``frame`` (crop, search region, crop geometry)."""
    geo = crop_geometry(
        frame, lamp, crop_size_m=crop_size_m, crop_scale=crop_scale, min_crop_px=min_crop_px
    )
    crop = frame.rgb if geo is None else cut_square(frame.rgb, *geo)
    return LampShot(frame, crop, lamp_region(frame, lamp, search_margin=search_margin), geo)


def glow_centre(
    shot: LampShot,
    lamp: SceneNode,
    *,
    search_margin: float,
    mask: np.ndarray | None = None,
) -> tuple[float, float] | None:
    """Where ``lamp`` glows in ``shot.frame``: ``(u, v)`` pixels, or ``None`` (not glowing).

    The map (and the drift estimate) can put the lamp some centimetres off, and two
    observations from the same planned view differ by the drift in between; so each crop is
    centred on its own frame's glow: the saturated pixels (or ``mask``, (H, W) bool) in the
    search region whose depth puts them at the lamp's height (± half its box and 8 cm) and
    within its radius plus ``search_margin`` plus 0.15 m of it horizontally (a drift is
    horizontal), the front-most of them (the shade, not the wall it lights up behind it).
    """
    f, r = shot.frame, shot.region
    if r is None:
        return None
    H, W = f.shape
    x0, y0 = max(0, int(r.x1)), max(0, int(r.y1))
    x1, y1 = min(W, int(np.ceil(r.x2))), min(H, int(np.ceil(r.y2)))
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    glow = (f.rgb[y0:y1, x0:x1].min(axis=2) >= _GLOW) if mask is None else mask[y0:y1, x0:x1]
    z = f.depth[y0:y1, x0:x1].astype(np.float64)
    ii, jj = np.nonzero(glow & np.isfinite(z) & (z > 0))
    if len(ii) < 4:
        return None
    K = f.intrinsics
    zz = z[ii, jj]
    u, v = jj + x0, ii + y0
    pc = np.stack([(u - K.cx) * zz / K.fx, (v - K.cy) * zz / K.fy, zz], axis=1)
    pw = f.T_world_camera.apply(pc)
    ext = np.array([0.3, 0.3, 0.2]) if lamp.box is None else lamp.box.extent
    rad = 0.5 * float(ext[:2].max())
    # a base drift moves things horizontally only: loose across, tight in height
    dxy = np.linalg.norm(pw[:, :2] - lamp.position[:2], axis=1)
    near = (dxy <= rad + search_margin + 0.15) & (
        np.abs(pw[:, 2] - lamp.position[2]) <= 0.5 * float(ext[2]) + 0.08
    )
    if near.sum() < 4:
        return None
    # the shade is in front of the wall it lights: keep the front-most glow
    zn = zz[near]
    front = zn <= np.percentile(zn, 5) + 2.4 * rad
    return float(u[near][front].mean()), float(v[near][front].mean())


def pair_crops(
    before: LampShot, after: LampShot, lamp: SceneNode, *, search_margin: float
) -> tuple[ImageU8, ImageU8]:
    """Crops of ``lamp`` before/after, each centred on its own glow (:func:`glow_centre`).

    When it glows in both, the frames are aligned (phase correlation of log-luminance edges)
    and the centre is taken from what glows in both (the shade; a wall saturates only at the
    brighter exposure). A crop whose frame shows no glow is centred on the lamp's predicted
    place; both crops have the same size (the after one's). Without a predicted place after,
    the shots' own crops.
    """
    if after.geometry is None:
        return before.crop, after.crop
    full_b, full_a = before.frame.rgb, after.frame.rgb
    half = after.geometry[2]
    cb = glow_centre(before, lamp, search_margin=search_margin)
    ca = glow_centre(after, lamp, search_margin=search_margin)
    if cb is not None and ca is not None and full_b.shape == full_a.shape:
        g0, g1 = _edges(full_b), _edges(full_a)
        win = cv2.createHanningWindow((g0.shape[1], g0.shape[0]), cv2.CV_32F)
        (dx, dy), response = cv2.phaseCorrelate(g0, g1, win)
        own = (ca[0] - cb[0], ca[1] - cb[1])
        agree = math.hypot(dx - own[0], dy - own[1]) < 0.3 * half
        if (agree or response > 0.2) and abs(dx) < half and abs(dy) < half:
            H, W = g0.shape
            M = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]], np.float32)
            gb = (full_b.min(axis=2) >= _GLOW).astype(np.uint8)
            moved = cv2.warpAffine(gb, M, (W, H), flags=cv2.INTER_NEAREST) > 0
            both = moved & (full_a.min(axis=2) >= _GLOW)
            c = glow_centre(after, lamp, search_margin=search_margin, mask=both)
            if c is not None:
                ca, cb = c, (c[0] - dx, c[1] - dy)
    out: list[ImageU8] = []
    for shot, c in ((before, cb), (after, ca)):
        if c is None and shot.geometry is not None:
            c = (shot.geometry[0], shot.geometry[1])
        out.append(shot.crop if c is None else cut_square(shot.frame.rgb, c[0], c[1], half))
    return out[0], out[1]


def exposure_gain(before: LampShot, after: LampShot) -> float | None:
    """Exposure ratio after/before of two frames, or None when it cannot be measured.

    The median luminance of the full frames outside the lamp's search region (unsaturated
    pixels), clipped to [0.6, 1.6] (what exposure jitter explains); a crop's own border is
    lit by the lamp and would compensate the change away.
    """
    lb, la = _outside(before), _outside(after)
    if lb.size < 16 or la.size < 16 or float(np.median(lb)) <= 1.0:
        return None
    return float(np.clip(np.median(la) / np.median(lb), 0.6, 1.6))


def match_exposure(
    before: ImageU8, after: ImageU8, *, gain: float | None = None
) -> tuple[ImageU8, ImageU8]:
    """Brighten the darker of two crops so that both have the same exposure.

    ``gain`` is the exposure ratio after/before (e.g. from the full frames); without it, the
    ratio of the median luminance of the crops' border rings (the lamp sits in the middle).
    Only the darker image is scaled up, so pixels that glow in either image keep glowing and
    nothing saturated is dimmed. Ratios beyond 1.6 (a real change of the room's light rather
    than exposure) are capped.
    """
    if gain is None:
        rb, ra = _ring(before), _ring(after)
        if rb.size < 16 or ra.size < 16:
            return before, after
        mb, ma = float(np.median(rb)), float(np.median(ra))
        if mb < 1.0 or ma < 1.0:
            return before, after
    else:
        mb, ma = 1.0, float(gain)
    if ma == mb:
        return before, after
    k = min(max(mb, ma) / min(mb, ma), 1.6)

    def up(img: ImageU8) -> ImageU8:
        out: ImageU8 = np.clip(img.astype(np.float32) * k + 0.5, 0, 255).astype(np.uint8)
        return out

    return (up(before), after) if mb < ma else (before, up(after))


def view_shows_lamp(frame: RGBDFrame, lamp: SceneNode) -> bool:
    """Whether ``lamp`` is in ``frame`` and nothing closer hides it (depth at its pixel).

    The view around the lamp must hold depth (else the camera is inside geometry or faces
    nothing); with no depth at the lamp itself (e.g. a bright shade) it counts as shown.
    """
    K = frame.intrinsics
    p_cam = frame.T_world_camera.inverse().apply(lamp.position)
    if p_cam[2] <= _NEAR_Z:
        return False
    u, v = K.project(p_cam[None, :])[0]
    H, W = frame.shape
    if not (0 <= u < W and 0 <= v < H):
        return False
    i, j = round(v), round(u)
    r = max(8, int(K.fx * 0.3 / p_cam[2]))
    around = frame.depth[max(0, i - r) : i + r + 1, max(0, j - r) : j + r + 1]
    if np.mean(np.isfinite(around) & (around > 0)) < 0.3:
        return False
    patch = frame.depth[max(0, i - 3) : i + 4, max(0, j - 3) : j + 4]
    good = patch[np.isfinite(patch) & (patch > 0)]
    if good.size == 0:
        return True
    return bool(np.median(good) > p_cam[2] - 0.35)


def _outside(shot: LampShot) -> np.ndarray:
    """Luminance of a frame outside the lamp's search region, unsaturated pixels only."""
    lum = shot.frame.rgb.astype(np.float32).mean(axis=2)
    mask = lum < _CLIPPED
    if shot.region is not None:
        r = shot.region
        mask[max(0, int(r.y1)) : int(np.ceil(r.y2)), max(0, int(r.x1)) : int(np.ceil(r.x2))] = False
    out: np.ndarray = lum[mask]
    return out


def _edges(image: ImageU8) -> np.ndarray:
    """Gradient magnitude of the log luminance (exposure changes cancel), float32."""
    g = np.log1p(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY).astype(np.float32))
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)
    out: np.ndarray = cv2.magnitude(gx, gy)
    return out


def _ring(image: ImageU8, width: float = 0.15) -> np.ndarray:
    """Luminance of the crop's border ring (the background around a centred lamp)."""
    lum = image.astype(np.float32).mean(axis=2)
    h, w = lum.shape
    bh, bw = max(1, int(h * width)), max(1, int(w * width))
    mask = np.ones((h, w), bool)
    mask[bh : h - bh, bw : w - bw] = False
    vals = lum[mask]
    out: np.ndarray = vals[vals < _CLIPPED]
    return out
