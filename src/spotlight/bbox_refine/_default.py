"""The default refinement method."""

from __future__ import annotations

import logging
import math

import cv2
import numpy as np

from spotlight._typing import FloatArray, ImageU8
from spotlight.bbox_refine._config import RefineConfig, RefinementResult
from spotlight.bbox_refine._maps import (
    _auto_canny,
    _Integrals,
    _lines_from_edges,
    _long_contours,
    _rect_loss,
    distance_map,
)
from spotlight.bbox_refine._search import (
    _SIDE_OF,
    _coordinate_search,
    _nelder_mead,
    _outermost_search,
    _plate_test,
    _snap_to_mask,
)
from spotlight.types import BBox

__all__: list[str] = []

logger = logging.getLogger(__name__)

# Edge pixels sit on a pixel centre next to the casing's border; boxes are pixel extents
# (outer borders of the extreme pixels), so each refined side moves out by half a pixel.
_EDGE_OFFSET = 0.5


def _refine_default(rgb: ImageU8, box: BBox, cfg: RefineConfig) -> RefinementResult:
    H, W = rgb.shape[:2]
    bw, bh = box.width, box.height
    longer = max(bw, bh)
    if cfg.crop:
        m = cfg.margin * longer + 2.0
        x0 = max(math.floor(box.x1 - m), 0)
        y0 = max(math.floor(box.y1 - m), 0)
        x1 = min(math.ceil(box.x2 + m) + 1, W)
        y1 = min(math.ceil(box.y2 + m) + 1, H)
    else:
        x0, y0, x1, y1 = 0, 0, W, H
    patch = rgb[y0:y1, x0:x1]
    gray = cv2.cvtColor(patch, cv2.COLOR_RGB2GRAY)
    s = min(cfg.work_size / longer, 1.0) if cfg.work_size > 0 else 1.0  # never upscale
    if abs(s - 1.0) > 1e-3:
        interp = cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR
        gray = cv2.resize(gray, None, fx=s, fy=s, interpolation=interp)
    gh, gw = gray.shape

    def to_work(b: FloatArray) -> FloatArray:
        off = np.array([x0, y0, x0, y0], np.float64)
        return (b - off + 0.5) * s - 0.5

    def to_full(b: FloatArray) -> FloatArray:
        off = np.array([x0, y0, x0, y0], np.float64)
        return (b + 0.5) / s - 0.5 + off

    b0 = to_work(box.xyxy())
    ww, wh = bw * s, bh * s
    short = min(ww, wh)
    if cfg.edges == "auto":
        gray = cv2.GaussianBlur(gray, (3, 3), 0)
        edges = _auto_canny(gray)
    else:
        edges = cv2.Canny(gray, 50, 150, apertureSize=3)
    if cfg.lines == "hough":
        if cfg.scaled_hough:
            thr = max(round(0.15 * short), 6)
            min_len = max(cfg.min_line * short, 4.0)
            gap = max(0.05 * short, 2.0)
        else:
            thr, min_len, gap = 30, 50.0, 10.0
        mask, segs = _lines_from_edges(edges, thr, min_len, gap, angle_tol=cfg.angle_tol)
    elif cfg.lines == "contours":
        mask, segs = _long_contours(edges, cfg.min_line * short), np.zeros((0, 4))
    else:
        mask, segs = edges > 0, np.zeros((0, 4))
    D = distance_map(mask, scale=cfg.truncate * max(ww, wh))

    lines_full = segs.copy()
    if segs.size:
        lines_full[:, [0, 2]] = (segs[:, [0, 2]] + 0.5) / s - 0.5 + x0
        lines_full[:, [1, 3]] = (segs[:, [1, 3]] + 0.5) / s - 0.5 + y0

    aspect0 = ww / wh
    sizes = np.array([ww, wh, ww, wh])

    field = _Integrals(D)
    if cfg.support_band > 0 and cfg.support_band != cfg.truncate:
        support = _Integrals(distance_map(mask, scale=cfg.support_band * max(ww, wh)))
    else:
        support = field

    def losses(boxes: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Loss and the per-side support measure (mean of the support map along each side)."""
        em = field.edge_means(boxes, cfg.sampling)
        total = em.mean(axis=1) + cfg.lam * _rect_loss(boxes, cfg.rect_prior, aspect0)
        if support is not field:
            em = support.edge_means(boxes, cfg.sampling)
        return total, em

    def objective(boxes: FloatArray) -> FloatArray:
        total, _ = losses(boxes)
        if cfg.stay > 0:
            total = total + cfg.stay * (np.abs(boxes - b0) / sizes).mean(axis=1)
        return total

    loss0, _ = losses(b0[None, :])
    before = float(loss0[0])

    def result(b_work: FloatArray | None, after: float, it: int, reason: str) -> RefinementResult:
        fell = b_work is None
        out = box
        if b_work is not None:
            f = to_full(b_work)
            out = BBox(float(f[0]), float(f[1]), float(f[2]), float(f[3]))
        if reason:
            logger.debug("refine_bbox fell back: %s", reason)
        return RefinementResult(
            box=out,
            input_box=box,
            loss_before=before,
            loss_after=before if fell else after,
            iterations=it,
            fell_back=fell,
            reason=reason,
            method="distance",
            line_mask=mask,
            distance_map=D,
            lines=lines_full,
            offset=(x0, y0),
            scale=s,
        )

    if not mask.any():
        return result(None, before, 0, "no lines")

    # bounds: a neighbourhood of the detector box, inside the working image
    if cfg.search > 0:
        lo = b0 - cfg.search * sizes
        hi = b0 + cfg.search * sizes
    else:
        lo = np.full(4, -0.5)
        hi = np.array([gw - 0.5, gh - 0.5, gw - 0.5, gh - 0.5])
    lo = np.maximum(lo, -0.5)
    hi = np.minimum(hi, [gw - 0.5, gh - 0.5, gw - 0.5, gh - 0.5])
    lo = np.minimum(lo, b0)
    hi = np.maximum(hi, b0)

    if cfg.select in ("outermost", "supported"):

        def evaluate(boxes: FloatArray) -> tuple[FloatArray, FloatArray]:
            total, em = losses(boxes)
            if cfg.stay > 0:
                total = total + cfg.stay * (np.abs(boxes - b0) / sizes).mean(axis=1)
            return total, em

        accept = _plate_test(gray, b0, cfg.plate_tol) if cfg.plate_tol > 0 else None
        b, it = _outermost_search(
            evaluate,
            b0,
            lo,
            hi,
            cfg.side_tol,
            outermost=cfg.select == "outermost",
            accept=accept,
        )
    elif cfg.optimizer == "coordinate":
        b, it = _coordinate_search(objective, b0, lo, hi)
    else:
        b, it = _nelder_mead(objective, b0, lo, hi)
    # per-side fallback: a side that found no line stays where the detector put it
    _, em = losses(b[None, :])
    weak = [k for k in range(4) if em[0, _SIDE_OF[k]] > cfg.side_tol]
    if weak:
        b = b.copy()
        b[weak] = b0[weak]
    if not (b[2] - b[0] > 1e-6 and b[3] - b[1] > 1e-6):
        return result(None, before, it, "degenerate result")
    if len(weak) == 4:
        return result(None, before, it, "no side found a line")
    if 4 - len(weak) < cfg.min_sides:
        return result(None, before, it, f"only {4 - len(weak)} sides found a line")
    if not float(losses(b[None, :])[0][0]) < before - cfg.min_gain:
        return result(None, before, it, "no improvement")
    if cfg.snap:  # supported sides only; off the loss minimum by design (slanted edges)
        snapped = _snap_to_mask(b, mask, lo, hi, max(cfg.truncate, 0.05) * max(ww, wh))
        strong = [k for k in range(4) if k not in weak]
        b = b.copy()
        b[strong] = snapped[strong]
    b = b + _EDGE_OFFSET * np.array([-1.0, -1.0, 1.0, 1.0])
    after = float(losses(b[None, :])[0][0])
    return result(b, after, it, "")
