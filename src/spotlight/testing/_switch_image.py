"""``switch_image``: a photograph-like image of a switch plate on a wall, with its truth.

An image generator independent of :mod:`spotlight.sim` (no shared renderer, models or
textures): a procedural wall (:mod:`._walls`), a plate drawn face-on (:mod:`._plates`), a
random 3D tilt applied as a homography, a soft cast shadow, uneven light, a colour cast,
optional straight edges nearby (door frame, skirting), blur, sensor noise and JPEG.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from spotlight.errors import InvalidInputError
from spotlight.testing._plates import KINDS, MATERIALS, PlateSpec, draw_plate
from spotlight.testing._walls import BACKGROUNDS, wall
from spotlight.types import BBox

if TYPE_CHECKING:
    from spotlight.affordance import SwitchAffordance

__all__ = ["switch_image"]

F32 = npt.NDArray[np.float32]
_Rng = np.random.Generator
_SWITCH_TYPE = {
    "rocker": "rocker",
    "push": "push_button",
    "toggle": "toggle",
    "knob": "rotary",
    "dimmer": "rotary",
}
_MIN_SIDE, _MAX_SIDE = 48, 4096


def _cv2() -> Any:
    import cv2

    return cv2


def _choice(name: str, value: Any, allowed: tuple[str, ...], rng: _Rng) -> str:
    if value is None:
        return str(allowed[int(rng.integers(len(allowed)))])
    if not isinstance(value, str) or value not in allowed:
        raise InvalidInputError(
            f"{name}: expected one of {', '.join(allowed)} or None, got {value!r}",
            argument=name,
            expected=" | ".join(allowed),
            got=value,
        )
    return value


def _check_size(size: Any) -> tuple[int, int]:
    dims = (size, size) if isinstance(size, int | np.integer) else size
    ok = (
        isinstance(dims, tuple | list)
        and len(dims) == 2
        and all(isinstance(v, int | np.integer) and not isinstance(v, bool) for v in dims)
        and all(_MIN_SIDE <= int(v) <= _MAX_SIDE for v in dims)
    )
    if not ok:
        raise InvalidInputError(
            f"size: expected an int or (height, width) of ints in [{_MIN_SIDE}, {_MAX_SIDE}], "
            f"got {size!r}",
            argument="size",
            got=size,
        )
    return int(dims[0]), int(dims[1])


def _check_int(name: str, value: Any, low: int, high: int | None) -> int:
    if (
        not isinstance(value, int | np.integer)
        or isinstance(value, bool)
        or value < low
        or (high is not None and value > high)
    ):
        bound = f"[{low}, {high}]" if high is not None else f">= {low}"
        raise InvalidInputError(f"{name}: expected an int {bound}, got {value!r}", argument=name)
    return int(value)


def _homography(
    rng: _Rng, pw: float, ph: float, canvas: tuple[int, int], target: float
) -> npt.NDArray[np.float64]:
    """A plate-frame → canvas homography: a random 3D tilt seen by a pinhole, inside the canvas.

    The plate is turned by yaw (±40°), pitch (±20°) and roll (±5°) about its centre, placed
    so its projected longer side is about ``target`` px, then moved so all corners lie inside
    the canvas with a margin.
    """
    H, W = canvas
    f = rng.uniform(0.8, 2.0) * max(H, W)
    yaw, pitch, roll = (math.radians(rng.uniform(-a, a)) for a in (40.0, 20.0, 5.0))
    cy_, sy_ = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    R = (
        np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
        @ np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
        @ np.array([[cy_, 0, sy_], [0, 1, 0], [-sy_, 0, cy_]])
    )
    src = np.array([[0, 0], [pw, 0], [pw, ph], [0, ph]], np.float64)
    local = np.c_[src - [pw / 2, ph / 2], np.zeros(4)] @ R.T
    z = f * max(pw, ph) / target
    uv = f * local[:, :2] / (z + local[:, 2:3])
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    margin = 0.04 * min(H, W) + 4
    cx = rng.uniform(margin - lo[0], max(W - margin - hi[0], margin - lo[0] + 1))
    cy = rng.uniform(margin - lo[1], max(H - margin - hi[1], margin - lo[1] + 1))
    dst = (uv + np.array([cx, cy])).astype(np.float32)
    out: npt.NDArray[np.float64] = _cv2().getPerspectiveTransform(src.astype(np.float32), dst)
    return out


def _warp(img: F32, M: npt.NDArray[np.float64], canvas: tuple[int, int]) -> F32:
    cv2 = _cv2()
    out: F32 = cv2.warpPerspective(
        img, M, (canvas[1], canvas[0]), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT
    )
    return out


def _edges_nearby(rng: _Rng, img: F32, cover: F32) -> None:
    """Maybe add a straight architectural edge (door frame, skirting, corner) off the plate."""
    if rng.random() > 0.45:
        return
    H, W = cover.shape
    ys, xs = np.nonzero(cover > 0.01)
    vertical = rng.random() < 0.6
    lo, hi = (xs.min(), xs.max()) if vertical else (ys.min(), ys.max())
    extent = W if vertical else H
    gap = rng.uniform(0.1, 0.8) * (hi - lo)
    pos = lo - gap if rng.random() < 0.5 else hi + gap
    if not 0 < pos < extent:
        return
    coord = np.arange(extent, dtype=np.float32)
    side = np.clip(coord - pos, 0, 1) if rng.random() < 0.5 else np.clip(pos - coord, 0, 1)
    tone = rng.uniform(0.6, 1.3)
    gain = (1 + (tone - 1) * side).astype(np.float32)
    img *= gain[None, :, None] if vertical else gain[:, None, None]


def _light(rng: _Rng, img: F32) -> None:
    H, W = img.shape[:2]
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    a = rng.uniform(0, 2 * np.pi)
    ramp = (np.cos(a) * xx / W + np.sin(a) * yy / H).astype(np.float32)
    cx, cy = rng.uniform(0, W), rng.uniform(0, H)
    spot = np.exp(-(((xx - cx) ** 2 + (yy - cy) ** 2) / (rng.uniform(0.3, 1.2) * max(H, W)) ** 2))
    gain = rng.uniform(0.6, 1.05) * (
        1 + rng.uniform(-0.25, 0.25) * ramp + rng.uniform(0, 0.3) * spot
    )
    cast = np.asarray([rng.uniform(0.9, 1.1), 1.0, rng.uniform(0.85, 1.1)], np.float32)
    img *= gain[..., None] * cast


def _camera(rng: _Rng, img: F32) -> npt.NDArray[np.uint8]:
    """Optics and sensor at output resolution: blur, noise, quantisation, JPEG."""
    cv2 = _cv2()
    sigma = rng.uniform(0.0, 1.3)
    if sigma > 0.3:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    if rng.random() < 0.15:
        k = int(rng.integers(3, 8))
        kernel = np.zeros((k, k), np.float32)
        kernel[k // 2, :] = 1.0 / k
        M = cv2.getRotationMatrix2D((k / 2 - 0.5, k / 2 - 0.5), rng.uniform(0, 180), 1.0)
        kernel = cv2.warpAffine(kernel, M, (k, k))
        img = cv2.filter2D(img, -1, kernel / max(float(kernel.sum()), 1e-6))
    noise = rng.normal(0.0, rng.uniform(0.5, 6.0), img.shape).astype(np.float32)
    shot = np.sqrt(np.maximum(img, 0)) * rng.uniform(0.0, 0.4)
    out = np.clip(img + noise * (1 + shot / 10), 0, 255).astype(np.uint8)
    if rng.random() < 0.8:
        q = int(rng.integers(35, 96))
        ok, buf = cv2.imencode(".jpg", out[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, q])
        if ok:
            out = cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1]
    return np.ascontiguousarray(out)


def _affordance(kind: str, gangs: int, stacked: bool, symbols: bool) -> SwitchAffordance:
    from spotlight.affordance import SwitchAffordance

    hint = "none"
    if symbols and kind == "rocker":
        hint = "top_bottom"
    elif symbols and kind == "push":
        hint = "center"
    arrangement = "single" if gangs == 1 else ("stacked" if stacked else "side_by_side")
    return SwitchAffordance(
        switch_type=_SWITCH_TYPE[kind],
        button_count=gangs,
        arrangement=arrangement,
        symbol_hint=hint,
    )


def switch_image(
    kind: str | None = None,
    size: int | tuple[int, int] = (480, 640),
    background: str | None = None,
    seed: int = 0,
    *,
    gangs: int | None = None,
    material: str | None = None,
) -> tuple[npt.NDArray[np.uint8], BBox, SwitchAffordance]:
    """A photograph-like RGB image of one switch plate on a wall, its box and its affordance.

    The same arguments always give the same bytes. What is not given is drawn from ``seed``:
    the plate's proportions (single gangs 0.6–1.1 wide per unit height), size (its longer side
    18–60 % of the image's shorter side), tilt (yaw ±40°, pitch ±20°, roll ±5°), material,
    the symbols, shadow, light, blur, noise and JPEG quality.

    Args:
        kind: ``"rocker"``, ``"push"``, ``"toggle"``, ``"knob"`` or ``"dimmer"``; None: random.
        size: Image ``(height, width)`` in pixels, or one int for a square; each in 48–4096.
        background: Wall texture: ``"plaster"``, ``"paint"`` (roller marks), ``"wallpaper"``,
            ``"wood"``, ``"tiles"`` or ``"concrete"``; None: random.
        seed: Seed (int ≥ 0) of everything random.
        gangs: Number of switches on the plate, 1–3; None: random (1: 60 %, 2: 25 %, 3: 15 %).
        material: Plate finish: ``"white"``, ``"cream"``, ``"black"``, ``"metal"`` (brushed),
            ``"clear"`` (see-through) or ``"grey"``; None: random.

    Returns:
        ``(rgb, box, affordance)``: ``(H, W, 3)`` uint8 RGB; the plate's visible-pixel box in
        image pixels (pixel centres at integers, the box spans the outer borders of the
        extreme plate pixels, as the simulator's truth boxes do); the
        :class:`~spotlight.affordance.SwitchAffordance` a reader of the image should report.

    Raises:
        InvalidInputError: Naming ``kind``, ``size``, ``background``, ``seed``, ``gangs`` or
            ``material`` when it is not one of the allowed values.
    """
    h, w = _check_size(size)
    seed = _check_int("seed", seed, 0, None)
    rng = np.random.default_rng([seed, 25])
    kind = _choice("kind", kind, KINDS, rng)
    background = _choice("background", background, tuple(BACKGROUNDS), rng)
    material = _choice("material", material, MATERIALS, rng)
    if gangs is None:
        gangs = int(rng.choice([1, 2, 3], p=[0.6, 0.25, 0.15]))
    gangs = _check_int("gangs", gangs, 1, 3)
    return _render(rng, (h, w), kind, background, material, gangs)


def _render(
    rng: _Rng, size: tuple[int, int], kind: str, background: str, material: str, gangs: int
) -> tuple[npt.NDArray[np.uint8], BBox, SwitchAffordance]:
    cv2 = _cv2()
    h, w = size
    ss = 2 if max(h, w) <= 1024 else 1
    canvas = (h * ss, w * ss)
    stacked = gangs > 1 and rng.random() < 0.25
    unit = rng.uniform(0.6, 1.1)
    aspect = unit * (1 if stacked else gangs) / (gangs if stacked else 1) * rng.uniform(0.9, 1.0)
    target = rng.uniform(0.18, 0.6) * min(canvas)
    draw_long = min(max(target * 1.3, 48.0), 1600.0)
    pw, ph = (draw_long, draw_long / aspect) if aspect >= 1 else (draw_long * aspect, draw_long)
    spec = PlateSpec(kind, gangs, stacked, material, bool(rng.random() < 0.5), round(pw), round(ph))
    plate = draw_plate(rng, spec)
    M = _homography(rng, float(spec.width), float(spec.height), canvas, target)
    img = wall(background, rng, *canvas)
    cover = _warp(plate.coverage, M, canvas)
    opacity = _warp(plate.opacity, M, canvas)
    face = _warp(plate.rgb, M, canvas)
    _edges_nearby(rng, img, cover)
    shift = rng.normal(0, 0.03, 2) * target
    T = np.array([[1, 0, shift[0]], [0, 1, abs(shift[1])]], np.float32)
    shadow = cv2.warpAffine(cover, T, (canvas[1], canvas[0]))
    shadow = cv2.GaussianBlur(shadow, (0, 0), rng.uniform(0.005, 0.04) * target + 0.5)
    img *= (1 - rng.uniform(0.1, 0.55) * shadow)[..., None]
    a = opacity[..., None]
    img = img * (1 - a) + face * a
    _light(rng, img)
    if ss > 1:
        img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
        cover = cv2.resize(cover, (w, h), interpolation=cv2.INTER_AREA)
    rgb = _camera(rng, img)
    ys, xs = np.nonzero(cover >= 0.5)
    box = BBox(xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5, ys.max() + 0.5)
    return rgb, box, _affordance(kind, gangs, stacked, spec.symbols)
