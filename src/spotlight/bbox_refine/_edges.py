"""The edge-line method: each side goes to the outermost straight edge found near it.

On a crop around the box (downscaled so the box is at most ``work_size`` px), the colour
gradient across each side is searched for straight edges (:func:`._lines.find_lines`):
gradient peaks that line up over most of the side, at a slant of up to ``max_slope``.
Each side takes the outermost such edge; the four edge lines are intersected and the
axis-aligned box of the resulting quadrilateral is the answer, so a plate that is rotated or
seen in perspective gets the box of its corners. A side with no edge keeps its input position;
with fewer than ``min_sides`` sides found the input box is returned (``fell_back``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from spotlight._typing import BoolArray, FloatArray, ImageU8
from spotlight.bbox_refine._config import RefineConfig, RefinementResult
from spotlight.bbox_refine._lines import SideLine, find_lines
from spotlight.bbox_refine._maps import _Integrals, distance_map
from spotlight.types import BBox

__all__: list[str] = []


def _gradients(patch: ImageU8, s: float, blur: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The working image (h, w, c) and its |∂/∂x|, |∂/∂y| (max over colour channels)."""
    img: Any = patch.astype(np.float32)
    if abs(s - 1.0) > 1e-3:
        interp = cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR
        img = cv2.resize(img, None, fx=s, fy=s, interpolation=interp)
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    if img.ndim == 2:
        img = img[..., None]
    gx = np.abs(cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)).reshape(*img.shape[:2], -1)
    gy = np.abs(cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)).reshape(*img.shape[:2], -1)
    f64 = np.float64
    return img.astype(f64), gx.max(axis=2).astype(f64), gy.max(axis=2).astype(f64)


def _band(
    gx: FloatArray, gy: FloatArray, b0: FloatArray, k: int, cfg: RefineConfig
) -> tuple[FloatArray, float, float]:
    """The band of side ``k``: (rows along × positions across, t of column 0, s of row 0)."""
    h, w = gx.shape
    vertical = k in (0, 2)  # left / right: positions are x, rows are y
    a_lo, a_hi = (b0[1], b0[3]) if vertical else (b0[0], b0[2])
    size = b0[2] - b0[0] if vertical else b0[3] - b0[1]
    span = a_hi - a_lo
    r0 = max(math.ceil(a_lo + cfg.trim * span), 0)
    r1 = min(math.floor(a_hi - cfg.trim * span) + 1, h if vertical else w)
    c0 = max(math.floor(b0[k] - cfg.band * size) - 1, 0)
    c1 = min(math.ceil(b0[k] + cfg.band * size) + 2, w if vertical else h)
    if r1 - r0 < 3 or c1 - c0 < 3:
        return np.zeros((0, 0)), 0.0, 0.0
    G = gx[r0:r1, c0:c1] if vertical else gy[c0:c1, r0:r1].T
    return G, float(c0), float(r0)


def _casing(img: FloatArray, b0: FloatArray, inner: float) -> FloatArray:
    """The casing's colour: per-channel median of the modal grey bin of a ring in the box.

    The ring lies between 5 % and ``inner`` of the box size inside the box: the frame, not
    the screen or the rocker.
    """
    h, w = img.shape[:2]
    bw, bh = b0[2] - b0[0], b0[3] - b0[1]

    def rect(f: float) -> tuple[int, int, int, int]:
        return (
            int(np.clip(round(b0[0] + f * bw), 0, w)),
            int(np.clip(round(b0[1] + f * bh), 0, h)),
            int(np.clip(round(b0[2] - f * bw), 0, w)),
            int(np.clip(round(b0[3] - f * bh), 0, h)),
        )

    xa, ya, xb, yb = rect(0.05)
    ia, ja, ib, jb = rect(inner)
    keep = np.ones((max(yb - ya, 0), max(xb - xa, 0)), bool)
    keep[max(ja - ya, 0) : max(jb - ya, 0), max(ia - xa, 0) : max(ib - xa, 0)] = False
    vals = img[ya:yb, xa:xb][keep]
    if not vals.size:
        out: FloatArray = np.median(img.reshape(-1, img.shape[2]), axis=0)
        return out
    grey = vals.mean(axis=1)
    hist = np.bincount(np.clip(grey // 8, 0, 31).astype(np.intp), minlength=32)
    peak = int(np.argmax(hist))
    sel = vals[np.abs(grey // 8 - peak) <= 1]
    out = np.median(sel, axis=0)
    return out


def _strip(img: FloatArray, ln: SideLine, k: int, rows: FloatArray, d: float) -> FloatArray:
    """Mean colour on the line shifted by ``d`` px outward (d > 0) or inward (d < 0)."""
    h, w = img.shape[:2]
    sign = -1.0 if k < 2 else 1.0
    t = ln.offset + ln.slope * (rows - ln.s_mid) + sign * d
    if k in (0, 2):
        x = np.clip(np.rint(t - 0.5 + 0.5 * sign), 0, w - 1).astype(np.intp)
        y = np.clip(rows, 0, h - 1).astype(np.intp)
    else:
        y = np.clip(np.rint(t - 0.5 + 0.5 * sign), 0, h - 1).astype(np.intp)
        x = np.clip(rows, 0, w - 1).astype(np.intp)
    out: FloatArray = img[y, x].mean(axis=0)
    return out


def _choose(lines: list[SideLine], k: int, cfg: RefineConfig, test: Any = None) -> SideLine | None:
    """The outermost line with enough support and strength (None: the side found no edge)."""
    if test is not None:
        lines = [ln for ln in lines if test(ln, k)]
    if not lines:
        return None
    top = max(ln.strength for ln in lines)
    ok = [ln for ln in lines if ln.strength >= cfg.min_strength * top]
    if not ok:
        return None
    pick = ok[0] if k < 2 else ok[-1]
    rivals = [ln for ln in lines if ln is not pick and ln.strength >= cfg.ambiguity * pick.strength]
    if cfg.ambiguity > 0 and rivals:
        return None
    return pick


def _corners(lines: list[SideLine]) -> FloatArray:
    """Intersections of (left, top), (right, top), (right, bottom), (left, bottom): (4, 2) x, y."""
    left, top, right, bottom = lines
    out = []
    for v, hz in ((left, top), (right, top), (right, bottom), (left, bottom)):
        # x = v.o + v.s (y - v.m);  y = h.o + h.s (x - h.m)
        den = 1.0 - v.slope * hz.slope
        x = (v.offset + v.slope * (hz.offset - hz.slope * hz.s_mid - v.s_mid)) / den
        y = hz.offset + hz.slope * (x - hz.s_mid)
        out.append((x, y))
    return np.asarray(out, np.float64)


def _refine_edges(rgb: ImageU8, box: BBox, cfg: RefineConfig) -> RefinementResult:
    H, W = rgb.shape[:2]
    longer = max(box.width, box.height)
    m = cfg.margin * longer + 3.0
    x0, y0 = max(math.floor(box.x1 - m), 0), max(math.floor(box.y1 - m), 0)
    x1, y1 = min(math.ceil(box.x2 + m) + 1, W), min(math.ceil(box.y2 + m) + 1, H)
    s = min(cfg.work_size / longer, 1.0) if cfg.work_size > 0 else 1.0
    img, gx, gy = _gradients(rgb[y0:y1, x0:x1], s, cfg.blur)
    off = np.array([x0, y0, x0, y0], np.float64)
    b0 = (box.xyxy() - off + 0.5) * s - 0.5
    sizes = np.array([b0[2] - b0[0], b0[3] - b0[1]] * 2)
    mag = np.maximum(gx, gy)
    thr = max(cfg.grad_thr, cfg.grad_rel * float(np.percentile(mag, 99)))
    mask = mag >= thr
    D = distance_map(mask, scale=cfg.truncate * float(sizes.max()))
    field = _Integrals(D)
    before = float(field.edge_means(b0[None, :], "bilinear").mean())

    def result(b: FloatArray | None, it: int, reason: str) -> RefinementResult:
        out = box
        if b is not None:
            f = (b + 0.5) / s - 0.5 + off
            out = BBox(*(float(v) for v in f))
        after = before if b is None else float(field.edge_means(b[None, :], "bilinear").mean())
        return RefinementResult(
            box=out,
            input_box=box,
            loss_before=before,
            loss_after=after,
            iterations=it,
            fell_back=b is None,
            reason=reason,
            method="edges",
            line_mask=mask,
            distance_map=D,
            lines=np.zeros((0, 4)),
            offset=(x0, y0),
            scale=s,
        )

    if not mask.any():
        return result(None, 0, "no edges")
    casing = _casing(img, b0, cfg.ring) if cfg.casing_tol > 0 else None
    ctx = _Context(img, gx, gy, thr, b0, sizes, cfg, casing)
    b, found = _search(ctx, b0)
    if (
        cfg.agree > 0 and found.sum() >= cfg.edge_sides
    ):  # the same edges must be found from a grown and a shrunk start
        g = cfg.start_shift * sizes * np.array([-1.0, -1.0, 1.0, 1.0])
        for start in (b0 + g, b0 - g):
            other, other_found = _search(ctx, start)
            same = np.abs(other - b) <= cfg.agree * sizes
            found = found & other_found & same
        b = np.where(found, b, b0)
    n_found = int(found.sum())
    if n_found < cfg.edge_sides:
        return result(None, cfg.passes, f"only {n_found} sides found an edge")
    if not (b[2] - b[0] > 1.0 and b[3] - b[1] > 1.0):
        return result(None, cfg.passes, "degenerate result")
    return result(b, cfg.passes, "")


@dataclass(frozen=True, slots=True)
class _Context:
    """What every search from one input box shares (working image, gradients, casing)."""

    img: FloatArray
    gx: FloatArray
    gy: FloatArray
    thr: float
    b0: FloatArray
    sizes: FloatArray
    cfg: RefineConfig
    casing: FloatArray | None


def _casing_test(ctx: _Context, b: FloatArray, ln: SideLine, k: int) -> bool:
    """Casing colour just inside the line and a colour step across it."""
    if ctx.casing is None:
        return True
    lo, hi = (b[1], b[3]) if k in (0, 2) else (b[0], b[2])
    span = hi - lo
    rows = np.arange(math.ceil(lo + 0.2 * span), math.floor(hi - 0.2 * span) + 1, dtype=np.float64)
    if rows.size < 2:
        return True
    d = max(1.0, ctx.cfg.strip * float(ctx.sizes.max()))
    inside = _strip(ctx.img, ln, k, rows, -d)
    outside = _strip(ctx.img, ln, k, rows, d)
    return bool(
        np.abs(inside - ctx.casing).max() <= ctx.cfg.casing_tol
        and np.abs(outside - inside).max() >= ctx.cfg.contrast
    )


def _search(ctx: _Context, start: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Sides from ``start``: the box of the four chosen edge lines, and which sides found one.

    A side that found no edge keeps the detector's position ``ctx.b0``; every side stays within
    ``band`` of ``ctx.b0``.
    """
    cfg, b0 = ctx.cfg, ctx.b0
    b = start.copy()
    found = np.zeros(4, bool)
    for _ in range(cfg.passes):
        chosen = []
        for k in range(4):
            G, t0, s0 = _band(ctx.gx, ctx.gy, b, k, cfg)
            lines = find_lines(G, t0, s0, ctx.thr, cfg.max_slope, cfg.min_support, cfg.peak_rel)
            cur = b

            def test(ln: SideLine, kk: int, cur: FloatArray = cur) -> bool:
                return _casing_test(ctx, cur, ln, kk)

            ln = _choose(lines, k, cfg, test if ctx.casing is not None else None)
            found[k] = ln is not None
            mid = (b[1] + b[3]) / 2 if k in (0, 2) else (b[0] + b[2]) / 2
            chosen.append(ln if ln is not None else SideLine(float(b0[k]), 0.0, mid, 0.0, 0.0))
        c = _corners(chosen)
        nb = np.array([c[:, 0].min(), c[:, 1].min(), c[:, 0].max(), c[:, 1].max()])
        nb = np.clip(nb, b0 - cfg.band * ctx.sizes, b0 + cfg.band * ctx.sizes)
        nb = np.where(found, nb, b0)
        done = np.allclose(nb, b, atol=0.05)
        b = nb
        if done:
            break
    return b, found
