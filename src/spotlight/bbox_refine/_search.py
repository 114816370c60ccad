"""Searches over the four box sides, the casing test and the slant snap."""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from spotlight._typing import BoolArray, FloatArray

__all__: list[str] = []

_CASING = "mode"
_GRID_STEP = 1.0  # working pixels between candidate side positions
_SIDE_OF = (2, 0, 3, 1)  # box coordinate (x1, y1, x2, y2) -> side (top, bottom, left, right)


def _plate_test(gray: npt.NDArray[Any], b0: FloatArray, tol: float) -> Any:
    """A check that the strip just inside a candidate side looks like the casing.

    The casing's grey level is the median of the frame between 8 % and 20 % inside the
    detector box. A side on the casing's outline has casing just inside it; a side on a
    screen, a rocker or a cast shadow has something darker or brighter there.
    """
    h, w = gray.shape
    ii = cv2.integral(gray).astype(np.float64)
    bw, bh = b0[2] - b0[0], b0[3] - b0[1]

    def region(f: float) -> tuple[int, int, int, int]:
        return (
            min(max(round(b0[0] + f * bw), 0), w),
            min(max(round(b0[1] + f * bh), 0), h),
            min(max(round(b0[2] - f * bw), 0), w),
            min(max(round(b0[3] - f * bh), 0), h),
        )

    if _CASING == "mode":
        ox0, oy0, ox1, oy1 = region(0.05)
        vals = gray[oy0:oy1, ox0:ox1].ravel()
        if vals.size:
            hist = np.bincount(vals.astype(np.intp) // 8, minlength=32)
            peak = int(np.argmax(hist))
            sel = vals[(vals // 8 >= peak - 1) & (vals // 8 <= peak + 1)]
            casing = float(np.median(sel))
        else:
            casing = float(np.median(gray))
    else:
        ox0, oy0, ox1, oy1 = region(0.08)
        ix0, iy0, ix1, iy1 = region(0.2)
        frame = np.ones((max(oy1 - oy0, 0), max(ox1 - ox0, 0)), bool)
        frame[max(iy0 - oy0, 0) : max(iy1 - oy0, 0), max(ix0 - ox0, 0) : max(ix1 - ox0, 0)] = False
        vals = gray[oy0:oy1, ox0:ox1][frame]
        casing = float(np.median(vals)) if vals.size else float(np.median(gray))
    t = max(2, round(0.04 * max(bw, bh)))

    def rect_mean(r0: Any, r1: Any, c0: Any, c1: Any) -> FloatArray:
        r0 = np.minimum(np.maximum(r0, 0), h)
        r1 = np.minimum(np.maximum(r1, 0), h)
        c0 = np.minimum(np.maximum(c0, 0), w)
        c1 = np.minimum(np.maximum(c1, 0), w)
        area = np.maximum((r1 - r0) * (c1 - c0), 1)
        total = ii[r1, c1] - ii[r0, c1] - ii[r1, c0] + ii[r0, c0]
        out: FloatArray = np.where((r1 > r0) & (c1 > c0), total / area, casing)
        return out

    def accept(k: int, boxes: FloatArray) -> BoolArray:
        x1, y1, x2, y2 = (boxes[:, i] for i in range(4))
        if k in (1, 3):
            c0 = np.rint(x1 + 0.2 * (x2 - x1)).astype(np.intp)
            c1 = np.rint(x2 - 0.2 * (x2 - x1)).astype(np.intp)
            p = np.rint(boxes[:, k]).astype(np.intp)
            r0, r1 = (p + 1, p + 1 + t) if k == 1 else (p - t, p)
            m = rect_mean(r0, r1, c0, c1)
        else:
            r0 = np.rint(y1 + 0.2 * (y2 - y1)).astype(np.intp)
            r1 = np.rint(y2 - 0.2 * (y2 - y1)).astype(np.intp)
            p = np.rint(boxes[:, k]).astype(np.intp)
            c0, c1 = (p + 1, p + 1 + t) if k == 0 else (p - t, p)
            m = rect_mean(r0, r1, c0, c1)
        out: BoolArray = np.abs(m - casing) <= tol
        return out

    return accept


def _outermost_search(
    evaluate: Any,
    b0: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    side_tol: float,
    *,
    outermost: bool = True,
    accept: Any = None,
    rounds: int = 3,
) -> tuple[FloatArray, int]:
    """Move each side to the outermost local minimum of the loss where that side is supported.

    A side position is *supported* when the mean ``D`` along it is below ``side_tol`` (a line
    covers most of it). Among the supported local minima of the loss along a side's search
    interval the outermost wins, so inner structure (rockers, screens, bevels) cannot pull
    the box inwards while the casing's outline is visible; a side with no supported position
    keeps its input coordinate. All four sides are scanned in one vectorised call per round.
    """
    b = b0.copy()
    grids = [
        np.unique(np.append(np.arange(lo[k], hi[k], _GRID_STEP), [hi[k], b0[k]])) for k in range(4)
    ]
    sizes = [g.size for g in grids]
    owner = np.repeat(np.arange(4), sizes)
    values = np.concatenate(grids)
    rows = np.arange(values.size)
    it = 0
    for _ in range(rounds):
        it += 1
        cand = np.repeat(b[None, :], values.size, axis=0)
        cand[rows, owner] = values
        total, em = evaluate(cand)
        ok = (cand[:, 2] - cand[:, 0] > 1.0) & (cand[:, 3] - cand[:, 1] > 1.0)
        new = b0.copy()
        start = 0
        for k in range(4):
            sl = slice(start, start + sizes[k])
            start += sizes[k]
            f = total[sl]
            sup = (em[sl, _SIDE_OF[k]] < side_tol) & ok[sl]
            if accept is not None:
                sup &= accept(k, cand[sl])
            minima = sup.copy()
            minima[1:] &= f[1:] <= f[:-1]
            minima[:-1] &= f[:-1] <= f[1:]
            idx = np.flatnonzero(minima)
            if not idx.size:
                continue
            outer = idx[0] if k < 2 else idx[-1]
            j = outer if outermost else idx[int(np.argmin(f[idx]))]
            new[k] = grids[k][j]
        if np.array_equal(new, b):
            break
        b = new
    return b, it


def _line_fit(x: FloatArray, y: FloatArray) -> tuple[float, float]:
    """Least-squares ``y = slope * x + intercept`` (slope 0 for a single x value)."""
    mx, my = float(x.mean()), float(y.mean())
    dx = x - mx
    var = float(dx @ dx)
    slope = float(dx @ (y - my)) / var if var > 1e-12 else 0.0
    return slope, my - slope * mx


def _snap_to_mask(
    b: FloatArray, mask: BoolArray, lo: FloatArray, hi: FloatArray, band: float
) -> FloatArray:
    """Move each side to the extreme of a line fitted to the outermost mask pixels near it.

    For the top side: in every column of the side's central 80 %, the topmost mask pixel
    within ``band`` of the side; a least-squares line through them (one outlier pass),
    evaluated at both ends of the side, gives the side's new (smallest) coordinate. This puts
    the side at the extreme end of a slanted casing edge (perspective, rotated plates) rather
    than through its middle. Sides with too little support are left alone.
    """
    out = b.copy()
    h, w = mask.shape
    x1, y1, x2, y2 = b
    for k in range(4):
        horizontal = k in (1, 3)
        a_lo, a_hi = (x1, x2) if horizontal else (y1, y2)
        span = a_hi - a_lo
        c0 = max(math.ceil(a_lo + 0.1 * span), 0)
        c1 = min(math.floor(a_hi - 0.1 * span) + 1, w if horizontal else h)
        r0 = max(math.floor(b[k] - band), 0)
        r1 = min(math.ceil(b[k] + band) + 1, h if horizontal else w)
        if c1 - c0 < 3 or r1 - r0 < 1:
            continue
        sub = mask[r0:r1, c0:c1] if horizontal else mask[c0:c1, r0:r1].T
        has = sub.any(axis=0)
        if has.mean() < 0.5:
            continue
        outer_first = k in (0, 1)  # top / left: the smallest coordinate is outermost
        if outer_first:
            idx = np.argmax(sub, axis=0)
        else:
            idx = sub.shape[0] - 1 - np.argmax(sub[::-1], axis=0)
        pos = (idx + r0).astype(np.float64)[has]
        along = np.arange(c0, c1, dtype=np.float64)[has]
        slope, icpt = _line_fit(along, pos)
        resid = np.abs(slope * along + icpt - pos)
        keep = resid <= max(2.0, 2.0 * float(np.median(resid)))
        n_keep = int(keep.sum())
        if 3 <= n_keep < keep.size:
            slope, icpt = _line_fit(along[keep], pos[keep])
        e1, e2 = slope * a_lo + icpt, slope * a_hi + icpt
        ext = min(e1, e2) if outer_first else max(e1, e2)
        out[k] = min(max(ext, float(lo[k])), float(hi[k]))
    return out


def _coordinate_search(
    objective: Any, b0: FloatArray, lo: FloatArray, hi: FloatArray, *, rounds: int = 4
) -> tuple[FloatArray, int]:
    """Minimise one coordinate at a time on a half-pixel grid within ``[lo, hi]``.

    All four sides are scanned in one vectorised call per round (each with the other three
    held at the previous round's values); a round's moves are kept only if the joint loss
    does not increase, otherwise the single best side move is taken.
    """
    b = b0.copy()
    grids = [
        np.unique(np.append(np.arange(lo[k], hi[k], _GRID_STEP), [hi[k], b0[k]])) for k in range(4)
    ]
    sizes = [g.size for g in grids]
    owner = np.repeat(np.arange(4), sizes)
    values = np.concatenate(grids)
    it = 0
    current = float(objective(b[None, :])[0])
    for _ in range(rounds):
        it += 1
        cand = np.repeat(b[None, :], values.size, axis=0)
        cand[np.arange(values.size), owner] = values
        ok = (cand[:, 2] - cand[:, 0] > 1.0) & (cand[:, 3] - cand[:, 1] > 1.0)
        vals = np.where(ok, objective(cand), np.inf)
        new = b.copy()
        gains = np.zeros(4)
        start = 0
        for k in range(4):
            seg = vals[start : start + sizes[k]]
            j = int(np.argmin(seg))
            new[k] = values[start + j]
            gains[k] = current - float(seg[j])
            start += sizes[k]
        if np.array_equal(new, b):
            break
        joint = float(objective(new[None, :])[0])
        if joint <= current and (new[2] - new[0] > 1.0) and (new[3] - new[1] > 1.0):
            b, current = new, joint
        else:
            k = int(np.argmax(gains))
            if gains[k] <= 0:
                break
            b[k] = new[k]
            current = float(objective(b[None, :])[0])
    return b, it


def _nelder_mead(
    objective: Any, b0: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, int]:
    from scipy.optimize import Bounds, minimize

    res = minimize(
        lambda x: float(objective(np.asarray(x, np.float64)[None, :])[0]),
        b0,
        method="nelder-mead",
        bounds=Bounds(lo, hi),
        options={"xatol": 1e-2, "fatol": 1e-5, "maxiter": 400},
    )
    return np.asarray(res.x, np.float64), int(res.nit)
