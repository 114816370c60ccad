"""Edge lines near each box side: per-row gradient peaks voted into (offset, slope) lines.

For one side, the *band* is the strip of candidate positions around it (``±band`` of the box
size along the side's normal) over the central part of the side's extent. Every row of the
band (a line across the side) contributes its gradient peaks; a straight edge is a set of
peaks that line up across most rows, at any small slant. Arrays are in working-image pixels,
pixel centres at integers; a side position is the boundary between pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spotlight._typing import FloatArray

__all__: list[str] = []

_SLOPE_STEPS = 15  # slopes tried on each side of 0


@dataclass(frozen=True, slots=True)
class SideLine:
    """A straight edge found near one side: ``t = offset + slope * (s - s_mid)``.

    ``t`` is the coordinate across the side (x for left/right, y for top/bottom), ``s`` the
    coordinate along it; ``support`` is the share of band rows with a peak on the line,
    ``strength`` the sum of those peaks' gradients over the number of band rows (the mean
    gradient along the line, grey levels per pixel).
    """

    offset: float
    slope: float
    s_mid: float
    support: float
    strength: float

    def at(self, s: float) -> float:
        """The edge's ``t`` at ``s``."""
        return self.offset + self.slope * (s - self.s_mid)


def _peaks(G: FloatArray, t0: float, thr: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Local maxima along axis 1 of ``G`` (rows × positions) above ``thr``, sub-pixel.

    Returns (row index, position ``t`` (boundary coordinate), value) of every peak. Column
    ``j`` of ``G`` holds the central-difference gradient at pixel ``t0 + j`` (the step between
    pixels ``t0 + j - 1`` and ``t0 + j + 1``), so a step between pixels ``i`` and ``i + 1``
    peaks at ``i + 0.5``.
    """
    c = G[:, 1:-1]
    left, right = G[:, :-2], G[:, 2:]
    mask = (c >= left) & (c > right) & (c >= thr)
    r, j = np.nonzero(mask)
    lv, cv, rv = left[r, j], c[r, j], right[r, j]
    den = lv - 2 * cv + rv
    sub = np.where(np.abs(den) > 1e-9, 0.5 * (lv - rv) / np.where(den == 0, 1, den), 0.0)
    return r.astype(np.float64), t0 + j + 1 + np.clip(sub, -0.5, 0.5), cv.astype(np.float64)


def find_lines(
    G: FloatArray,
    t0: float,
    s0: float,
    thr: float,
    max_slope: float,
    min_support: float,
    rel: float = 0.0,
) -> list[SideLine]:
    """Straight edges in the band ``G`` (rows along the side × positions across it).

    ``t0`` is the position of column 0, ``s0`` the along-side coordinate of row 0. Lines are
    voted over ``2 * _SLOPE_STEPS + 1`` slopes in ``[-max_slope, max_slope]`` on a 1-px grid
    of offsets (±1 px tolerance); every local maximum with support ≥ ``min_support`` is
    refitted by least squares to its peaks and returned, ordered by ``t``.
    """
    n_rows, n_pos = G.shape
    if n_rows < 3 or n_pos < 3:
        return []
    r, t, v = _peaks(G, t0, max(thr, rel * float(G.max())))
    if r.size < 3:
        return []
    mid = (n_rows - 1) / 2
    slopes = np.linspace(-max_slope, max_slope, 2 * _SLOPE_STEPS + 1)
    shifted = t[None, :] - slopes[:, None] * (r[None, :] - mid)  # (n_slopes, n_peaks)
    lo = t0 - 1.0
    n_bins = n_pos + 3
    bins = np.clip(np.rint(shifted - lo).astype(np.intp), 0, n_bins - 1)
    flat = (bins + n_bins * np.arange(slopes.size)[:, None]).ravel()
    hist = np.bincount(flat, minlength=slopes.size * n_bins).reshape(slopes.size, n_bins)
    # ±1 px tolerance; peaks of one row are ≥ 2 px apart, so a row adds at most 2 (capped)
    hist = np.minimum(hist[:, :-2] + hist[:, 1:-1] + hist[:, 2:], n_rows)
    best = hist.max(axis=0) / n_rows
    which = hist.argmax(axis=0)
    is_max = np.ones(best.size, bool)
    is_max[1:] &= best[1:] >= best[:-1]
    is_max[:-1] &= best[:-1] > best[1:]
    out = []
    for b in np.flatnonzero(is_max & (best >= min_support)):
        slope = float(slopes[which[b]])
        centre = lo + b + 1
        near = np.abs(t - slope * (r - mid) - centre) <= 1.5
        if near.sum() < 3:
            continue
        rr, tt = r[near] - mid, t[near]
        A = np.c_[np.ones(rr.size), rr]
        sol, *_ = np.linalg.lstsq(A, tt, rcond=None)
        fitted = float(np.clip(sol[1], -max_slope, max_slope))
        rows, first = np.unique(r[near], return_index=True)
        out.append(
            SideLine(
                offset=float(sol[0]),
                slope=fitted,
                s_mid=s0 + mid,
                support=rows.size / n_rows,
                strength=float(v[near][first].sum()) / n_rows,
            )
        )
    out.sort(key=lambda ln: ln.offset)
    return out
