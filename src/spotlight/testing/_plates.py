"""Switch plates drawn face-on for :func:`~spotlight.testing.switch_image` (its own drawing).

A plate is drawn in its own frame (pixels, x right, y down) from signed distance fields, so
every outline is anti-aliased; :func:`draw_plate` returns its colour, its coverage (the
outline the truth box is measured on) and its opacity (below 1 for see-through plates).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["KINDS", "MATERIALS", "Plate", "PlateSpec", "draw_plate"]

F32 = npt.NDArray[np.float32]
_Rng = np.random.Generator

#: Switch kinds accepted by :func:`~spotlight.testing.switch_image`.
KINDS: tuple[str, ...] = ("rocker", "push", "toggle", "knob", "dimmer")
#: Plate materials.
MATERIALS: tuple[str, ...] = ("white", "cream", "black", "metal", "clear", "grey")

_COLOURS = {
    "white": (238.0, 238.0, 234.0),
    "cream": (232.0, 222.0, 196.0),
    "black": (34.0, 34.0, 36.0),
    "metal": (172.0, 172.0, 168.0),
    "clear": (225.0, 230.0, 232.0),
    "grey": (120.0, 122.0, 125.0),
}


@dataclass(frozen=True, slots=True)
class PlateSpec:
    """What to draw: kind, gangs (1–3), stacked or in a row, material, symbols, size in px."""

    kind: str
    gangs: int
    stacked: bool
    material: str
    symbols: bool
    width: int
    height: int


@dataclass(frozen=True, slots=True)
class Plate:
    """A drawn plate: ``rgb`` (h, w, 3), ``coverage`` and ``opacity`` (h, w), float32."""

    rgb: F32
    coverage: F32
    opacity: F32


def _sdf_box(xx: F32, yy: F32, c: tuple[float, float], half: tuple[float, float], r: float) -> F32:
    """Signed distance (px, negative inside) to a rounded rectangle."""
    qx = np.abs(xx - c[0]) - (half[0] - r)
    qy = np.abs(yy - c[1]) - (half[1] - r)
    outside = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0))
    out: F32 = (outside + np.minimum(np.maximum(qx, qy), 0) - r).astype(np.float32)
    return out


def _sdf_circle(xx: F32, yy: F32, c: tuple[float, float], r: float) -> F32:
    out: F32 = (np.hypot(xx - c[0], yy - c[1]) - r).astype(np.float32)
    return out


def _cover(d: F32) -> F32:
    out: F32 = np.clip(0.5 - d, 0.0, 1.0).astype(np.float32)
    return out


def _paint(img: F32, d: F32, colour: F32 | float | np.float32) -> None:
    """Alpha-blend ``colour`` into ``img`` where the SDF ``d`` is inside."""
    a = _cover(d)[..., None]
    img *= 1 - a
    img += a * colour


def _bevel(d: F32, width: float) -> tuple[F32, F32]:
    """Edge band weight and a light term (+ on the top-left, − on the bottom-right)."""
    gy, gx = np.gradient(d)
    band = np.clip(1.0 + d / max(width, 0.5), 0.0, 1.0) * (d <= 0.5)
    light = -(gx + gy) / np.sqrt(2.0)
    return band.astype(np.float32), light.astype(np.float32)


def _surface(rng: _Rng, spec: PlateSpec, xx: F32, yy: F32) -> F32:
    base = np.asarray(_COLOURS[spec.material], np.float32) + rng.normal(0, 4, 3).astype(np.float32)
    h, w = xx.shape
    shade = 1.0 - 0.05 * (yy / h) - 0.03 * (xx / w) + rng.uniform(-0.02, 0.02)
    if spec.material == "metal":
        streak = rng.standard_normal((h, 1)).astype(np.float32) * 0.04
        shade = shade + streak + rng.standard_normal((h, w)).astype(np.float32) * 0.015
    out: F32 = base[None, None, :] * shade[..., None]
    return out


def _arrow(img: F32, xx: F32, yy: F32, c: tuple[float, float], s: float, up: bool) -> None:
    tip = c[1] - s if up else c[1] + s
    base = c[1] + s if up else c[1] - s
    frac = np.clip((yy - tip) / (base - tip), 0, 1)
    inside = (np.abs(xx - c[0]) <= frac * s) & (frac > 0) & (frac < 1)
    img[inside] = img[inside] * 0.4


def _gang(
    rng: _Rng, img: F32, xx: F32, yy: F32, spec: PlateSpec, cell: tuple[float, float, float, float]
) -> None:
    """Draw one gang's operating part into ``img`` inside ``cell = (cx, cy, half_w, half_h)``."""
    cx, cy, hw, hh = cell
    s = min(hw, hh)
    dark = spec.material in ("black", "grey")
    gap_col = np.float32(90.0 if not dark else 10.0)
    part_col = (
        np.asarray(_COLOURS[spec.material], np.float32) * rng.uniform(0.97, 1.04)
        if rng.random() < 0.7
        else np.asarray(_COLOURS[str(rng.choice(["white", "black", "grey"]))], np.float32)
    )
    if spec.kind == "rocker":
        ph, pw = hh * rng.uniform(0.55, 0.8), hw * rng.uniform(0.5, 0.8)
        d = _sdf_box(xx, yy, (cx, cy), (pw, ph), 0.1 * s)
        _paint(img, d - 1.5, gap_col)
        _paint(img, d, part_col)
        tilt = np.where(yy < cy, 1.05, 0.93).astype(np.float32)
        inside = d < 0
        img[inside] *= tilt[inside][:, None]
        if spec.symbols:
            _arrow(img, xx, yy, (cx, cy - 0.55 * ph), 0.12 * s, True)
            _arrow(img, xx, yy, (cx, cy + 0.55 * ph), 0.12 * s, False)
    elif spec.kind == "push":
        r = s * rng.uniform(0.35, 0.6)
        if rng.random() < 0.5:
            d = _sdf_circle(xx, yy, (cx, cy), r)
        else:
            d = _sdf_box(xx, yy, (cx, cy), (r, r), 0.2 * r)
        _paint(img, d - 1.5, gap_col)
        _paint(img, d, part_col)
        if spec.symbols:
            _paint(img, _sdf_circle(xx, yy, (cx, cy), 0.18 * r), np.float32(200.0))
    elif spec.kind == "toggle":
        d = _sdf_box(xx, yy, (cx, cy), (0.25 * s, 0.4 * s), 0.08 * s)
        _paint(img, d, np.float32(150.0))
        up = rng.random() < 0.5
        lev = _sdf_box(
            xx, yy, (cx, cy + (-0.25 if up else 0.25) * s), (0.09 * s, 0.3 * s), 0.09 * s
        )
        _paint(img, lev + 1.0, np.float32(40.0))
        _paint(img, lev, np.float32(rng.uniform(60, 200)))
    else:
        r = s * rng.uniform(0.45, 0.7)
        if spec.kind == "dimmer":
            for t in np.linspace(-2.4, 2.4, 9):
                tx, ty = cx + 1.2 * r * np.sin(t), cy - 1.2 * r * np.cos(t)
                _paint(img, _sdf_circle(xx, yy, (tx, ty), 0.05 * r), gap_col)
        d = _sdf_circle(xx, yy, (cx, cy), r)
        _paint(img, d - 2.0, np.float32(50.0))
        knob = np.float32(rng.uniform(30, 230))
        _paint(img, d, knob)
        rad = np.clip(-d / r, 0, 1)
        inside = d < 0
        img[inside] *= (0.85 + 0.2 * rad[inside])[:, None]
        ang = rng.uniform(0, 2 * np.pi)
        px, py = cx + 0.6 * r * np.sin(ang), cy - 0.6 * r * np.cos(ang)
        _paint(img, _sdf_circle(xx, yy, (px, py), 0.1 * r), np.float32(255.0 - knob))


def draw_plate(rng: _Rng, spec: PlateSpec) -> Plate:
    """Draw the plate ``spec`` face-on: colour, coverage and opacity, ``(height, width)``."""
    h, w = spec.height, spec.width
    yy, xx = (a.astype(np.float32) + 0.5 for a in np.mgrid[0:h, 0:w])
    radius = min(h, w) * rng.uniform(0.0, 0.15)
    outline = _sdf_box(xx, yy, (w / 2, h / 2), (w / 2 - 0.5, h / 2 - 0.5), radius)
    img = _surface(rng, spec, xx, yy)
    band, light = _bevel(outline, rng.uniform(0.02, 0.06) * min(h, w))
    img *= (1.0 + 0.25 * band * light)[..., None]
    n = spec.gangs
    for i in range(n):
        if spec.stacked:
            cell = (w / 2, (i + 0.5) * h / n, w / 2 * 0.8, h / n / 2 * 0.8)
        else:
            cell = ((i + 0.5) * w / n, h / 2, w / n / 2 * 0.8, h / 2 * 0.8)
        _gang(rng, img, xx, yy, spec, cell)
    coverage = _cover(outline)
    opacity = coverage.copy()
    if spec.material == "clear":
        rim = (outline > -rng.uniform(1.0, 2.5)).astype(np.float32)
        parts = (np.abs(img.mean(axis=2) - _COLOURS["clear"][0]) > 20).astype(np.float32)
        opacity = coverage * np.maximum(rng.uniform(0.3, 0.55), np.maximum(rim, parts))
    return Plate(np.clip(img, 0, 255).astype(np.float32), coverage, opacity.astype(np.float32))
