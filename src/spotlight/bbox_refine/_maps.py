"""Line masks, distance maps, the side integrals and the loss."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from spotlight._checks import as_array
from spotlight._typing import BoolArray, FloatArray, ImageU8
from spotlight.bbox_refine._config import F32, RectPrior, Sampling
from spotlight.errors import InvalidInputError
from spotlight.types import BBox

__all__ = ["box_loss", "distance_map", "line_mask"]


def line_mask(
    image: ImageU8,
    *,
    canny: tuple[float, float] = (50.0, 150.0),
    hough_threshold: int = 30,
    min_line_length: float = 50.0,
    max_line_gap: float = 10.0,
    angle_tol: float = 90.0,
) -> tuple[BoolArray, FloatArray]:
    """Canny edges → probabilistic Hough segments drawn 1 px wide (the paper's parameters).

    Args:
        image: (H, W) or (H, W, 3) uint8 image (Canny runs on all channels of a colour image).
        canny: Canny ``(low, high)`` hysteresis thresholds (aperture 3).
        hough_threshold: Accumulator threshold of ``cv2.HoughLinesP`` (rho 1 px, theta 1°).
        min_line_length: Minimum segment length, pixels.
        max_line_gap: Maximum gap joined within one segment, pixels.
        angle_tol: Keep segments within this many degrees of horizontal or vertical.

    Returns:
        ``(mask, lines)``: (H, W) bool line pixels and (N, 4) float64 segments
        ``(u1, v1, u2, v2)`` in the image's pixel coordinates.
    """
    edges = cv2.Canny(image, float(canny[0]), float(canny[1]), apertureSize=3)
    return _lines_from_edges(
        edges, hough_threshold, min_line_length, max_line_gap, angle_tol=angle_tol
    )


def _lines_from_edges(
    edges: npt.NDArray[Any],
    threshold: int,
    min_length: float,
    max_gap: float,
    *,
    angle_tol: float = 90.0,
) -> tuple[BoolArray, FloatArray]:
    found = cv2.HoughLinesP(
        edges,
        rho=1,
        theta=np.pi / 180,
        threshold=int(threshold),
        minLineLength=float(min_length),
        maxLineGap=float(max_gap),
    )
    canvas = np.zeros(edges.shape[:2], np.uint8)
    if found is None:
        return canvas.astype(bool), np.zeros((0, 4))
    segs = found.reshape(-1, 4).astype(np.float64)
    if angle_tol < 90.0:
        ang = np.degrees(
            np.arctan2(np.abs(segs[:, 3] - segs[:, 1]), np.abs(segs[:, 2] - segs[:, 0]))
        )
        off_axis = np.minimum(ang, 90.0 - ang)
        segs = segs[off_axis <= angle_tol]
    for u1, v1, u2, v2 in segs.astype(np.int32):
        cv2.line(canvas, (int(u1), int(v1)), (int(u2), int(v2)), 255, 1)
    return canvas > 0, segs


def distance_map(mask: BoolArray, *, scale: float = 0.0) -> F32:
    """Exact Euclidean distance of every pixel to the nearest mask pixel, normalised.

    Args:
        mask: (H, W) bool line (or edge) pixels.
        scale: If > 0, ``D = min(distance / scale, 1)``; if 0, the paper's min-max
            normalisation to [0, 1] over the whole map.

    Returns:
        (H, W) float32 in [0, 1]; all zeros when ``mask`` is empty (as in the paper).
    """
    inv = np.where(mask, 0, 255).astype(np.uint8)
    dist = cv2.distanceTransform(inv, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    if not mask.any():
        return np.zeros(mask.shape, np.float32)
    if scale > 0:
        out: F32 = np.minimum(dist / np.float32(scale), np.float32(1.0)).astype(np.float32)
        return out
    lo, hi = float(dist.min()), float(dist.max())
    if hi - lo <= 0:
        return np.zeros(mask.shape, np.float32)
    return ((dist - lo) / (hi - lo)).astype(np.float32)


class _Integrals:
    """Prefix integrals of ``D`` along rows and columns for O(1) mean-along-a-side lookups.

    ``D`` is read as its bilinear interpolant (pixel centres at integer coordinates, clamped
    to the map); the mean along a side is the exact line integral of that interpolant divided
    by the side length, so the objective is continuous in the box coordinates.
    """

    def __init__(self, D: F32) -> None:
        d = D.astype(np.float64)
        self.D = d
        self.DT = np.ascontiguousarray(d.T)
        self.rows = self._prefix(d)
        self.cols = self._prefix(self.DT)

    @staticmethod
    def _prefix(a: FloatArray) -> FloatArray:
        out = np.zeros_like(a)
        if a.shape[1] > 1:
            out[:, 1:] = np.cumsum((a[:, 1:] + a[:, :-1]) * 0.5, axis=1)
        return out

    @staticmethod
    def _along(
        a: FloatArray, pre: FloatArray, r: npt.NDArray[np.intp], x: FloatArray
    ) -> FloatArray:
        n = a.shape[1]
        x = np.minimum(np.maximum(x, 0.0), n - 1.0)
        i0 = np.minimum(np.floor(x).astype(np.intp), max(n - 2, 0))
        f = x - i0
        i1 = np.minimum(i0 + 1, n - 1)
        d0 = a[r, i0]
        out: FloatArray = pre[r, i0] + f * d0 + 0.5 * f * f * (a[r, i1] - d0)
        return out

    def _mean(
        self,
        a: FloatArray,
        pre: FloatArray,
        pos: FloatArray,
        t1: FloatArray,
        t2: FloatArray,
        mode: Sampling,
    ) -> FloatArray:
        m = a.shape[0]
        if mode == "nearest":
            r = np.clip(np.rint(pos), 0, m - 1).astype(np.intp)
            n = a.shape[1]
            i1 = np.clip(np.rint(t1), 0, n - 1).astype(np.intp)
            i2 = np.clip(np.rint(t2), 0, n - 1).astype(np.intp)
            i2 = np.maximum(i2, i1)
            csum = self._csum(a)
            total = csum[r, i2 + 1] - csum[r, i1]
            out: FloatArray = total / (i2 - i1 + 1)
            return out
        p = np.minimum(np.maximum(pos, 0.0), m - 1.0)
        r0 = np.minimum(np.floor(p).astype(np.intp), max(m - 2, 0))
        fr = p - r0
        r1 = np.minimum(r0 + 1, m - 1)
        length = np.maximum(t2 - t1, 1e-9)
        k = p.size
        v = self._along(a, pre, np.concatenate([r0, r0, r1, r1]), np.concatenate([t2, t1, t2, t1]))
        s0 = v[:k] - v[k : 2 * k]
        s1 = v[2 * k : 3 * k] - v[3 * k :]
        # where the side is clamped (outside the map) fall back to the value at the end
        mean = ((1 - fr) * s0 + fr * s1) / length
        hi = a.shape[1] - 1.0
        c = np.minimum(np.maximum(t1, 0.0), hi)
        short = np.minimum(np.maximum(t2, 0.0), hi) - c < 1e-6
        if np.any(short):
            ci = np.rint(c).astype(np.intp)
            mean = np.where(short, (1 - fr) * a[r0, ci] + fr * a[r1, ci], mean)
        sides: FloatArray = mean
        return sides

    def _csum(self, a: FloatArray) -> FloatArray:
        key = id(a)
        cache = self.__dict__.setdefault("_cs", {})
        if key not in cache:
            c = np.zeros((a.shape[0], a.shape[1] + 1))
            c[:, 1:] = np.cumsum(a, axis=1)
            cache[key] = c
        out: FloatArray = cache[key]
        return out

    def edge_means(self, boxes: FloatArray, mode: Sampling = "bilinear") -> FloatArray:
        """(K, 4) mean ``D`` along the top, bottom, left and right sides of (K, 4) boxes."""
        x1, y1, x2, y2 = boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3]
        k = len(boxes)
        xs1, xs2 = np.concatenate([x1, x1]), np.concatenate([x2, x2])
        ys1, ys2 = np.concatenate([y1, y1]), np.concatenate([y2, y2])
        tb = self._mean(self.D, self.rows, np.concatenate([y1, y2]), xs1, xs2, mode)
        lr = self._mean(self.DT, self.cols, np.concatenate([x1, x2]), ys1, ys2, mode)
        return np.stack([tb[:k], tb[k:], lr[:k], lr[k:]], axis=1)


def _rect_loss(boxes: FloatArray, prior: RectPrior, aspect0: float) -> FloatArray:
    w = np.maximum(boxes[:, 2] - boxes[:, 0], 1e-9)
    h = np.maximum(boxes[:, 3] - boxes[:, 1], 1e-9)
    if prior == "none":
        return np.zeros(len(boxes))
    if prior == "square":
        out: FloatArray = 1.0 - np.minimum(w, h) / np.maximum(w, h)
        return out
    r = w / h
    out = 1.0 - np.minimum(r, aspect0) / np.maximum(r, aspect0)
    return out


def box_loss(
    distance: F32,
    box: BBox,
    *,
    lam: float = 0.5,
    rect_prior: RectPrior = "square",
) -> float:
    """The refinement objective ``L_dist + lam * L_rect`` of one box on a distance map.

    ``L_dist`` is the mean of the four sides' mean ``D`` (the exact line integral of the
    bilinear interpolant); ``L_rect`` with ``rect_prior="square"`` is the paper's ``1 - min(w, h)/max(w, h)``
    (``"input"`` needs a reference aspect and is not available here).

    Args:
        distance: (H, W) float32 distance map ``D`` in [0, 1].
        box: Box in the map's pixel coordinates.
        lam: Weight of the shape prior.
        rect_prior: ``"square"`` or ``"none"``.

    Returns:
        The loss, a float ≥ 0.

    Raises:
        InvalidInputError: For a non-2-D map or ``rect_prior="input"``.
    """
    D = as_array("distance", distance, (None, None), dtype=np.float32)
    if rect_prior == "input":
        raise InvalidInputError(
            "rect_prior: 'input' needs the detector box; use 'square' or 'none'",
            argument="rect_prior",
        )
    boxes = box.xyxy()[None, :]
    edge = float(_Integrals(D).edge_means(boxes).mean())
    return edge + lam * float(_rect_loss(boxes, rect_prior, 1.0)[0])


_CANNY_PERCENTILE = 90.0  # high threshold: this percentile of the crop's |gx| + |gy|
_CANNY_LOW_RATIO = 0.5
_CANNY_FLOOR = 40.0  # below this high threshold a crop counts as featureless


def _long_contours(edges: npt.NDArray[Any], min_extent: float) -> BoolArray:
    """Canny edge pixels of 8-connected chains whose bounding box spans ≥ ``min_extent`` px."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(edges, connectivity=8)
    if n <= 1:
        return np.zeros(edges.shape, bool)
    extent = np.maximum(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT])
    keep = extent >= min_extent
    keep[0] = False
    out: BoolArray = keep[np.asarray(labels)]
    return out


def _auto_canny(gray: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """Canny whose thresholds come from the crop's own gradient statistics."""
    gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.abs(gx) + np.abs(gy)
    high = max(float(np.percentile(mag, _CANNY_PERCENTILE)), _CANNY_FLOOR)
    out: npt.NDArray[Any] = cv2.Canny(gray, _CANNY_LOW_RATIO * high, high, apertureSize=3)
    return out
