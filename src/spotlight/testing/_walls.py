"""Procedural wall textures for :func:`~spotlight.testing.switch_image` (its own drawing).

Every function takes a seeded ``numpy.random.Generator`` and returns an ``(h, w, 3)`` float32
RGB image in [0, 255]. Nothing here shares code with the simulator's renderer or textures.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["BACKGROUNDS", "wall"]

F32 = npt.NDArray[np.float32]
_Rng = np.random.Generator


def _cv2() -> Any:
    import cv2

    return cv2


def _noise(rng: _Rng, h: int, w: int, cells: float) -> F32:
    """Smooth value noise, ``(h, w)``, zero mean, unit-ish std, feature size ``max(h,w)/cells``."""
    cv2 = _cv2()
    gh = max(2, round(h / max(h, w) * cells) + 2)
    gw = max(2, round(w / max(h, w) * cells) + 2)
    grid = rng.standard_normal((gh, gw)).astype(np.float32)
    out: F32 = cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC)
    return out


def _fractal(rng: _Rng, h: int, w: int, octaves: int = 5, base: float = 3.0) -> F32:
    """Multi-scale noise: octaves of value noise, each twice as fine and ~half as strong."""
    out = np.zeros((h, w), np.float32)
    amp, cells, total = 1.0, base, 0.0
    for _ in range(octaves):
        out += amp * _noise(rng, h, w, cells)
        total += amp
        amp *= rng.uniform(0.45, 0.65)
        cells *= 2.0
    return out / total


def _tint(rng: _Rng, base: tuple[float, float, float], spread: float) -> F32:
    return np.clip(np.asarray(base, np.float32) + rng.normal(0, spread, 3), 0, 255).astype(
        np.float32
    )


def _paint_colour(rng: _Rng) -> F32:
    palette = [
        (236, 234, 228),
        (225, 218, 200),
        (205, 212, 206),
        (190, 200, 215),
        (222, 200, 180),
        (170, 180, 160),
        (120, 130, 140),
        (200, 170, 150),
    ]
    weights = np.array([5, 3, 1, 1, 1, 1, 0.5, 0.5])
    pick = int(rng.choice(len(palette), p=weights / weights.sum()))
    return _tint(rng, palette[pick], 6.0)


def _plaster(rng: _Rng, h: int, w: int) -> F32:
    col = _paint_colour(rng)
    rough = _fractal(rng, h, w, octaves=6, base=rng.uniform(2, 6))
    grain = rng.standard_normal((h, w)).astype(np.float32)
    shade = 1.0 + rng.uniform(0.02, 0.06) * rough + rng.uniform(0.005, 0.02) * grain
    out: F32 = (col[None, None, :] * shade[..., None]).astype(np.float32)
    return out


def _paint(rng: _Rng, h: int, w: int) -> F32:
    """Paint with roller marks: vertical bands of slightly different sheen, plus fine grain."""
    col = _paint_colour(rng)
    roller_w = rng.uniform(0.08, 0.25) * w
    x = np.arange(w, dtype=np.float32)
    phase = rng.uniform(0, 2 * np.pi)
    bands = np.sin(2 * np.pi * x / roller_w + phase) * rng.uniform(0.006, 0.02)
    streak = _noise(rng, h, w, 3.0) * 0.01 + _noise(rng, max(h // 8, 2), w, 40)[
        np.minimum(np.arange(h) // 8, max(h // 8, 2) - 1)
    ] * rng.uniform(0.004, 0.012)
    stipple = _fractal(rng, h, w, octaves=3, base=60) * rng.uniform(0.01, 0.025)
    shade = 1.0 + bands[None, :] + streak + stipple
    return col[None, None, :] * shade[..., None]


def _wallpaper(rng: _Rng, h: int, w: int) -> F32:
    """A repeating print: stripes, a diamond lattice or dots, over a paper grain."""
    a, b = _paint_colour(rng), _paint_colour(rng)
    period = rng.uniform(0.04, 0.15) * max(h, w)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    style = int(rng.integers(3))
    if style == 0:
        ang = rng.choice([0.0, np.pi / 2, rng.uniform(0, np.pi)])
        t = np.sin(2 * np.pi * (xx * np.cos(ang) + yy * np.sin(ang)) / period)
        m = (t > rng.uniform(-0.3, 0.5)).astype(np.float32)
    elif style == 1:
        t = np.abs(np.sin(np.pi * (xx + yy) / period)) + np.abs(np.sin(np.pi * (xx - yy) / period))
        m = (t < rng.uniform(0.4, 0.9)).astype(np.float32)
    else:
        gx = np.mod(xx + 0.5 * period * (np.floor(yy / period) % 2), period) - period / 2
        gy = np.mod(yy, period) - period / 2
        m = (gx**2 + gy**2 < (rng.uniform(0.1, 0.3) * period) ** 2).astype(np.float32)
    m = _cv2().GaussianBlur(m, (0, 0), 0.8)
    mix = rng.uniform(0.15, 0.6)
    img = a[None, None, :] * (1 - mix * m[..., None]) + b[None, None, :] * (mix * m[..., None])
    grain = _fractal(rng, h, w, octaves=3, base=80) * 0.02
    out: F32 = img * (1.0 + grain[..., None])
    return out


def _wood(rng: _Rng, h: int, w: int) -> F32:
    """Wood panelling: growth rings warped by noise, planks with dark joints."""
    base = _tint(rng, (150, 105, 65), 25)
    dark = base * rng.uniform(0.55, 0.75)
    vertical = rng.random() < 0.7
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    along, across = (yy, xx) if vertical else (xx, yy)
    warp = _fractal(rng, h, w, octaves=4, base=3) * rng.uniform(6, 20)
    freq = rng.uniform(0.05, 0.2)
    rings = 0.5 + 0.5 * np.sin(freq * (across + warp) + 0.02 * along)
    rings = rings ** rng.uniform(2, 6)
    fine = _noise(rng, h, w, 200) * 0.05
    img = base[None, None, :] * (1 - rings[..., None]) + dark[None, None, :] * rings[..., None]
    img *= 1.0 + fine[..., None]
    plank = rng.uniform(0.15, 0.4) * max(h, w)
    joint = np.mod(across + rng.uniform(0, plank), plank) < rng.uniform(1.0, 3.0)
    img[joint] *= 0.45
    out: F32 = img.astype(np.float32)
    return out


def _tiles(rng: _Rng, h: int, w: int) -> F32:
    """Ceramic tiles: per-tile colour jitter, grout lines, a soft glossy highlight."""
    col = _paint_colour(rng) if rng.random() < 0.6 else _tint(rng, (90, 120, 150), 30)
    size = rng.uniform(0.08, 0.3) * max(h, w)
    aspect = rng.choice([1.0, 2.0, 0.5, 3.0])
    th, tw = size, size * aspect
    grout = rng.uniform(1.0, 3.5)
    off_x, off_y = rng.uniform(0, tw), rng.uniform(0, th)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    row = np.floor((yy + off_y) / th)
    shift = 0.5 * tw * (row % 2) if rng.random() < 0.4 else 0.0
    col_i = np.floor((xx + off_x + shift) / tw)
    ty = np.mod(yy + off_y, th)
    tx = np.mod(xx + off_x + shift, tw)
    tile_id = (row * 131 + col_i * 17).astype(np.int64) % 997
    jitter = np.random.default_rng(int(rng.integers(1 << 31))).normal(0, 0.03, 997)
    shade = (1.0 + jitter[tile_id]).astype(np.float32)
    shade += _noise(rng, h, w, 8) * 0.015
    img = col[None, None, :] * shade[..., None]
    is_grout = (tx < grout) | (ty < grout)
    grout_col = _tint(rng, (170, 165, 155), 25)
    img[is_grout] = grout_col
    gloss = np.exp(
        -(((xx - rng.uniform(0, w)) / (0.4 * w)) ** 2 + ((yy - 0.3 * h) / (0.4 * h)) ** 2)
    )
    img += (rng.uniform(0, 25) * gloss)[..., None]
    out: F32 = img.astype(np.float32)
    return out


def _concrete(rng: _Rng, h: int, w: int) -> F32:
    """Raw concrete / stone: strong multi-scale noise and small pits."""
    col = _tint(rng, (150, 148, 142), 20)
    n = _fractal(rng, h, w, octaves=7, base=rng.uniform(2, 5))
    pits = (rng.random((h, w)) < 0.002).astype(np.float32)
    pits = _cv2().GaussianBlur(pits, (0, 0), 1.0) * 4.0
    shade = 1.0 + 0.1 * n - 0.5 * np.clip(pits, 0, 1)
    out: F32 = (col[None, None, :] * shade[..., None]).astype(np.float32)
    return out


_Maker = Callable[[_Rng, int, int], F32]

#: Background names accepted by :func:`~spotlight.testing.switch_image`.
BACKGROUNDS: dict[str, _Maker] = {
    "plaster": _plaster,
    "paint": _paint,
    "wallpaper": _wallpaper,
    "wood": _wood,
    "tiles": _tiles,
    "concrete": _concrete,
}


def wall(name: str, rng: _Rng, h: int, w: int) -> F32:
    """The wall texture ``name`` (a key of :data:`BACKGROUNDS`), ``(h, w, 3)`` float32."""
    return BACKGROUNDS[name](rng, h, w)
