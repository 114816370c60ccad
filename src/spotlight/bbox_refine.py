"""Bounding-box refinement: snap a detector box onto the outer edges of the element's casing.

Two methods share one objective, ``L = L_dist + lam * L_rect``: ``L_dist`` is the mean, over
the four box sides, of the mean of a normalised distance-to-line map ``D`` sampled along the
side, and ``L_rect`` is a shape prior.

``method="paper"``
    The authors' pipeline, reproduced faithfully as the baseline: Canny(50, 150, aperture 3)
    on the whole colour image, probabilistic Hough lines (rho 1, theta 1°, threshold 30,
    minimum length 50, maximum gap 10) drawn 1 px wide, exact Euclidean distance transform,
    min-max normalisation over the whole image, coordinates truncated to integers, squareness
    prior ``1 - min(w, h) / max(w, h)``, Nelder-Mead (``xatol=1e-8``) from the detector box
    inside the image bounds, result cast to ``int``.

``method="default"``
    The same objective, with the changes that the benchmark (``benchmarks/bbox_refine.py``,
    ``docs/bbox-refinement.md``) found to matter: a crop around the box, rescaled so that the
    box has a fixed working size; Canny thresholds taken from the crop's own gradient
    statistics and Hough parameters scaled with the box; ``D`` truncated at a fraction of the
    box size instead of min-max normalised; bilinear sampling along the sides (a continuous
    objective); a bounded search around the detector box (a vectorised coordinate search);
    a per-side and a global fallback to the detector box when the evidence is weak.

Example:
    >>> import numpy as np
    >>> from spotlight.types import BBox
    >>> img = np.full((120, 160, 3), 90, np.uint8)
    >>> img[30:91, 50:111] = 230  # a bright plate covering pixels 50..110 x 30..90
    >>> box = refine_bbox(img, BBox(45.0, 36.0, 116.0, 86.0))
    >>> [round(v) for v in box.xyxy()]
    [50, 30, 110, 90]
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any, Literal

import cv2
import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field

from spotlight._checks import as_array, as_rgb_image
from spotlight._typing import BoolArray, FloatArray, ImageU8
from spotlight.errors import InvalidInputError
from spotlight.types import BBox

__all__ = [
    "RefineConfig",
    "RefinementResult",
    "box_loss",
    "distance_map",
    "line_mask",
    "refine_bbox",
    "refine_bbox_detailed",
]

logger = logging.getLogger(__name__)

Method = Literal["default", "paper"]
RectPrior = Literal["square", "input", "none"]
EdgeMode = Literal["auto", "fixed"]
LineMode = Literal["hough", "edges"]
Sampling = Literal["bilinear", "nearest"]
Optimizer = Literal["coordinate", "nelder-mead"]
Select = Literal["outermost", "best"]

F32 = npt.NDArray[np.float32]


class RefineConfig(BaseModel):
    """Settings of :func:`refine_bbox`; the keyword arguments have the same names and defaults.

    Only ``method`` and ``lam`` apply to ``method="paper"``; the other fields tune the default
    method (most exist so that each design choice can be switched off and measured).

    Attributes:
        method: ``"default"`` (improved) or ``"paper"`` (the authors' pipeline).
        lam: Weight of the shape prior ``L_rect``.
        rect_prior: ``"square"`` (the paper's ``1 - min(w,h)/max(w,h)``), ``"input"`` (the
            same ratio between the candidate's and the detector box's aspect ratios) or
            ``"none"``.
        crop: Work on a crop around the box (True) or on the whole image (False).
        margin: Crop margin on each side, as a fraction of the box's longer side.
        work_size: The crop is resized so that the box's longer side is this many pixels;
            0 keeps the native resolution.
        edges: ``"auto"``: Canny thresholds from the crop's gradient percentiles;
            ``"fixed"``: the paper's 50/150.
        lines: ``"hough"``: distance to probabilistic Hough segments; ``"edges"``: distance
            to the Canny edge pixels themselves.
        scaled_hough: Scale Hough threshold, minimum length and gap with the box size (True)
            or use the paper's fixed 30/50/10 px at working resolution (False).
        min_line: Minimum Hough segment length as a fraction of the box's shorter side.
        angle_tol: Keep only segments within this many degrees of horizontal or vertical
            (90 keeps all).
        truncate: ``D`` = distance / (``truncate`` × box size), clipped to 1. 0 uses the
            paper's min-max normalisation over the (cropped) map instead.
        sampling: How ``D`` is read along the sides: ``"bilinear"`` or ``"nearest"``.
        search: Each side may move at most this fraction of the box's width (x sides) or
            height (y sides); 0 lets it move anywhere inside the crop.
        optimizer: ``"coordinate"`` (vectorised coordinate search on a half-pixel grid) or
            ``"nelder-mead"`` (scipy, bounded).
        select: ``"outermost"``: each side goes to the outermost supported local minimum
            of the loss (see ``side_tol``); ``"best"``: plain minimisation with ``optimizer``.
        snap: Move each side out to the extreme end of the slanted segments supporting it
            (perspective, rotated plates).
        stay: Weight of a small penalty on moving away from the detector box (per side,
            as a fraction of the box size); breaks ties in favour of the input.
        side_tol: A refined side whose mean ``D`` is above this keeps its input position
            (1 turns the per-side fallback off).
        min_gain: The input box is returned (``fell_back``) unless the loss drops by more
            than this.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    method: Method = "default"
    lam: float = Field(0.5, ge=0.0)
    rect_prior: RectPrior = "input"
    crop: bool = True
    margin: float = Field(0.3, ge=0.0)
    work_size: int = Field(96, ge=0)
    edges: EdgeMode = "auto"
    lines: LineMode = "hough"
    scaled_hough: bool = True
    min_line: float = Field(0.25, ge=0.0)
    angle_tol: float = Field(20.0, ge=0.0, le=90.0)
    truncate: float = Field(0.1, ge=0.0)
    sampling: Sampling = "bilinear"
    search: float = Field(0.25, ge=0.0)
    optimizer: Optimizer = "coordinate"
    select: Select = "outermost"
    snap: bool = True
    stay: float = Field(0.02, ge=0.0)
    side_tol: float = Field(0.35, ge=0.0)
    min_gain: float = Field(0.0, ge=0.0)


@dataclass(frozen=True, slots=True)
class RefinementResult:
    """What :func:`refine_bbox_detailed` returns, intermediates included (for figures).

    Attributes:
        box: The refined box, full-image pixel coordinates (the input box when ``fell_back``).
        input_box: The detector box after clipping to the image.
        loss_before: Objective at ``input_box``.
        loss_after: Objective at ``box`` (equals ``loss_before`` when ``fell_back``).
        iterations: Optimiser iterations (coordinate rounds, or Nelder-Mead iterations).
        fell_back: Whether the input box was returned unchanged.
        reason: Why it fell back ("no lines", "no improvement", ...), empty otherwise.
        method: ``"default"`` or ``"paper"``.
        line_mask: (h, w) bool, the drawn line pixels of the working image.
        distance_map: (h, w) float32 ``D`` in [0, 1] of the working image.
        lines: (N, 4) float64 line segments ``(u1, v1, u2, v2)`` in full-image pixels.
        offset: ``(x0, y0)``: full-image pixel of the working image's pixel (0, 0) before
            scaling, i.e. ``x_full = (u_work + 0.5) / scale - 0.5 + x0``.
        scale: Working pixels per image pixel.
    """

    box: BBox
    input_box: BBox
    loss_before: float
    loss_after: float
    iterations: int
    fell_back: bool
    reason: str
    method: str
    line_mask: BoolArray
    distance_map: F32
    lines: FloatArray
    offset: tuple[int, int]
    scale: float

    def to_image(self, u: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Map working-image coordinates ``(u, v)`` to full-image pixels."""
        x = (np.asarray(u, np.float64) + 0.5) / self.scale - 0.5 + self.offset[0]
        y = (np.asarray(v, np.float64) + 0.5) / self.scale - 0.5 + self.offset[1]
        return x, y


# ------------------------------------------------------------------------------------------
# building blocks
# ------------------------------------------------------------------------------------------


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
    edges: npt.NDArray[np.uint8],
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
    def _along(a: FloatArray, pre: FloatArray, r: FloatArray, x: FloatArray) -> FloatArray:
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
        s0 = self._along(a, pre, r0, t2) - self._along(a, pre, r0, t1)
        s1 = self._along(a, pre, r1, t2) - self._along(a, pre, r1, t1)
        # where the side is clamped (outside the map) fall back to the value at the end
        out = ((1 - fr) * s0 + fr * s1) / length
        hi = a.shape[1] - 1.0
        c = np.minimum(np.maximum(t1, 0.0), hi)
        short = np.minimum(np.maximum(t2, 0.0), hi) - c < 1e-6
        if np.any(short):
            ci = np.rint(c).astype(np.intp)
            out = np.where(short, (1 - fr) * a[r0, ci] + fr * a[r1, ci], out)
        return out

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
        top = self._mean(self.D, self.rows, y1, x1, x2, mode)
        bottom = self._mean(self.D, self.rows, y2, x1, x2, mode)
        left = self._mean(self.DT, self.cols, x1, y1, y2, mode)
        right = self._mean(self.DT, self.cols, x2, y1, y2, mode)
        return np.stack([top, bottom, left, right], axis=1)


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


# ------------------------------------------------------------------------------------------
# input handling
# ------------------------------------------------------------------------------------------


def _as_box(bbox: Any) -> BBox:
    if isinstance(bbox, BBox):
        return bbox
    arr = as_array("bbox", bbox, (4,))
    if not (arr[0] < arr[2] and arr[1] < arr[3]):
        raise InvalidInputError(
            f"bbox: need x1 < x2 and y1 < y2 (positive area), got {arr.tolist()}",
            argument="bbox",
        )
    return BBox(*(float(v) for v in arr))


def _prepare(image: Any, bbox: Any) -> tuple[ImageU8, BBox]:
    rgb = as_rgb_image("image", image)
    box = _as_box(bbox)
    h, w = rgb.shape[:2]
    # full-image continuous coordinates: pixel centres at integers, image = [-0.5, W - 0.5]
    try:
        clipped = box.clip(w, h)
    except InvalidInputError as exc:
        raise InvalidInputError(
            f"bbox: {box} does not overlap the {w}×{h} image", argument="bbox"
        ) from exc
    if clipped.width < 1.0 or clipped.height < 1.0:
        raise InvalidInputError(
            f"bbox: {box} has less than one pixel inside the {w}×{h} image", argument="bbox"
        )
    return rgb, clipped


# ------------------------------------------------------------------------------------------
# the paper's method
# ------------------------------------------------------------------------------------------


def _paper_cost(D: F32, x: FloatArray, lam: float) -> float:
    x1, y1, x2, y2 = (int(v) for v in x)  # the authors truncate to int
    if x2 <= x1 or y2 <= y1:
        return 2.0 + lam  # degenerate: worse than any real box (the authors' code gives NaN)
    top = D[y1, x1 : x2 + 1]
    bottom = D[y2, x1 : x2 + 1]
    left = D[y1 : y2 + 1, x1]
    right = D[y1 : y2 + 1, x2]
    edge = (float(top.mean()) + float(bottom.mean()) + float(left.mean()) + float(right.mean())) / 4
    w, h = x2 - x1, y2 - y1
    return edge + lam * (1.0 - min(w, h) / max(w, h))


def _refine_paper(rgb: ImageU8, box: BBox, lam: float) -> RefinementResult:
    from scipy.optimize import Bounds, minimize

    h, w = rgb.shape[:2]
    mask, segs = line_mask(rgb)
    D = distance_map(mask)
    x0 = np.clip(box.xyxy(), 0, [w - 1, h - 1, w - 1, h - 1])
    res = minimize(
        lambda x: _paper_cost(D, x, lam),
        x0,
        method="nelder-mead",
        bounds=Bounds([0, 0, 0, 0], [w - 1, h - 1, w - 1, h - 1]),
        options={"xatol": 1e-8, "disp": False},
    )
    before = _paper_cost(D, x0, lam)
    after = float(res.fun)
    x1, y1, x2, y2 = (int(v) for v in res.x)
    fell_back, reason = False, ""
    if x2 <= x1 or y2 <= y1:
        fell_back, reason = True, "degenerate result"
    elif not segs.size:
        reason = "no lines"
    out = box if fell_back else BBox(float(x1), float(y1), float(x2), float(y2))
    return RefinementResult(
        box=out,
        input_box=box,
        loss_before=before,
        loss_after=before if fell_back else after,
        iterations=int(res.nit),
        fell_back=fell_back,
        reason=reason,
        method="paper",
        line_mask=mask,
        distance_map=D,
        lines=segs,
        offset=(0, 0),
        scale=1.0,
    )


# ------------------------------------------------------------------------------------------
# the default method
# ------------------------------------------------------------------------------------------


_PCT = float(__import__("os").environ.get("BR_PCT", "95"))
_LOWR = float(__import__("os").environ.get("BR_LOWR", "0.5"))


def _auto_canny(gray: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.abs(gx) + np.abs(gy)
    high = max(float(np.percentile(mag, _PCT)), 40.0)
    return cv2.Canny(gray, _LOWR * high, high, apertureSize=3)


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
    s = cfg.work_size / longer if cfg.work_size > 0 else 1.0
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
            thr = max(int(round(0.15 * short)), 6)
            min_len = max(cfg.min_line * short, 4.0)
            gap = max(0.05 * short, 2.0)
        else:
            thr, min_len, gap = 30, 50.0, 10.0
        mask, segs = _lines_from_edges(edges, thr, min_len, gap, angle_tol=cfg.angle_tol)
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

    def losses(boxes: FloatArray) -> tuple[FloatArray, FloatArray]:
        em = field.edge_means(boxes, cfg.sampling)
        total = em.mean(axis=1) + cfg.lam * _rect_loss(boxes, cfg.rect_prior, aspect0)
        return total, em

    def objective(boxes: FloatArray) -> FloatArray:
        total, _ = losses(boxes)
        if cfg.stay > 0:
            total = total + cfg.stay * (np.abs(boxes - b0) / sizes).mean(axis=1)
        return total

    loss0, em0 = losses(b0[None, :])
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
            method="default",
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

    if cfg.select == "outermost":

        def evaluate(boxes: FloatArray) -> tuple[FloatArray, FloatArray]:
            total, em = losses(boxes)
            if cfg.stay > 0:
                total = total + cfg.stay * (np.abs(boxes - b0) / sizes).mean(axis=1)
            return total, em

        b, it = _outermost_search(evaluate, b0, lo, hi, cfg.side_tol)
    elif cfg.optimizer == "coordinate":
        b, it = _coordinate_search(objective, b0, lo, hi)
    else:
        b, it = _nelder_mead(objective, b0, lo, hi)
    if cfg.snap and segs.size:
        b = _snap_extremes(b, segs, lo, hi, cfg.truncate * max(ww, wh), cfg.angle_tol)

    # per-side fallback: a side that found no line stays where the detector put it
    _, em = losses(b[None, :])
    weak = [k for k in range(4) if em[0, _SIDE_OF[k]] > cfg.side_tol]
    if weak:
        b = b.copy()
        b[weak] = b0[weak]
    if not (b[2] - b[0] > 1e-6 and b[3] - b[1] > 1e-6):
        return result(None, before, it, "degenerate result")
    after = float(losses(b[None, :])[0][0])
    if len(weak) == 4:
        return result(None, before, it, "no side found a line")
    if not after < before - cfg.min_gain:
        return result(None, before, it, "no improvement")
    return result(b, after, it, "")


_SIDE_OF = (2, 0, 3, 1)  # box coordinate (x1, y1, x2, y2) -> side (top, bottom, left, right)


def _outermost_search(
    evaluate: Any,
    b0: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    side_tol: float,
    *,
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
    grids = [np.unique(np.append(np.arange(lo[k], hi[k], 0.5), [hi[k], b0[k]])) for k in range(4)]
    sizes = [g.size for g in grids]
    owner = np.repeat(np.arange(4), sizes)
    values = np.concatenate(grids)
    rows = np.arange(values.size)
    it = 0
    for it in range(1, rounds + 1):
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
            left = np.append(np.inf, f[:-1])
            right = np.append(f[1:], np.inf)
            minima = sup & (f <= left) & (f <= right)
            idx = np.flatnonzero(minima)
            if not idx.size:
                continue
            j = idx[0] if k < 2 else idx[-1]
            new[k] = grids[k][j]
        if np.array_equal(new, b):
            break
        b = new
    return b, it


def _snap_extremes(
    b: FloatArray, segs: FloatArray, lo: FloatArray, hi: FloatArray, band: float, angle_tol: float
) -> FloatArray:
    """Move each side out to the extreme end of the near-parallel segments that support it.

    A casing edge seen in perspective (or a slightly rotated plate) is slanted; the loss puts
    the side through the middle of the slant, but the box must touch its outermost end.
    """
    out = b.copy()
    u1, v1, u2, v2 = segs[:, 0], segs[:, 1], segs[:, 2], segs[:, 3]
    du, dv = u2 - u1, v2 - v1
    ang = np.degrees(np.arctan2(np.abs(dv), np.abs(du)))
    horiz = ang <= angle_tol
    vert = (90.0 - ang) <= angle_tol
    x1, y1, x2, y2 = b
    w, h = x2 - x1, y2 - y1
    for k in range(4):
        if k in (1, 3):  # top / bottom: horizontal segments, extreme in v over [x1, x2]
            m = horiz & (np.abs(du) > 1e-9)
            a0 = np.clip(np.minimum(u1, u2), x1, x2)
            a1 = np.clip(np.maximum(u1, u2), x1, x2)
            keep = m & (a1 - a0 >= 0.15 * w)
            if not keep.any():
                continue
            slope = dv[keep] / du[keep]
            va = v1[keep] + slope * (a0[keep] - u1[keep])
            vb = v1[keep] + slope * (a1[keep] - u1[keep])
            mid = 0.5 * (va + vb)
            near = np.abs(mid - b[k]) <= band
            if not near.any():
                continue
            ext = (
                float(np.min(np.minimum(va, vb)[near]))
                if k == 1
                else float(np.max(np.maximum(va, vb)[near]))
            )
        else:  # left / right: vertical segments, extreme in u over [y1, y2]
            m = vert & (np.abs(dv) > 1e-9)
            a0 = np.clip(np.minimum(v1, v2), y1, y2)
            a1 = np.clip(np.maximum(v1, v2), y1, y2)
            keep = m & (a1 - a0 >= 0.15 * h)
            if not keep.any():
                continue
            slope = du[keep] / dv[keep]
            ua = u1[keep] + slope * (a0[keep] - v1[keep])
            ub = u1[keep] + slope * (a1[keep] - v1[keep])
            mid = 0.5 * (ua + ub)
            near = np.abs(mid - b[k]) <= band
            if not near.any():
                continue
            ext = (
                float(np.min(np.minimum(ua, ub)[near]))
                if k == 0
                else float(np.max(np.maximum(ua, ub)[near]))
            )
        out[k] = float(np.clip(ext, lo[k], hi[k]))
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
    grids = [np.unique(np.append(np.arange(lo[k], hi[k], 0.5), [hi[k], b0[k]])) for k in range(4)]
    sizes = [g.size for g in grids]
    owner = np.repeat(np.arange(4), sizes)
    values = np.concatenate(grids)
    it = 0
    current = float(objective(b[None, :])[0])
    for it in range(1, rounds + 1):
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


# ------------------------------------------------------------------------------------------
# public entry points
# ------------------------------------------------------------------------------------------


def refine_bbox_detailed(
    image: Any,
    bbox: BBox | Any,
    *,
    method: Method = "default",
    lam: float = 0.5,
    rect_prior: RectPrior = "input",
    crop: bool = True,
    margin: float = 0.3,
    work_size: int = 96,
    edges: EdgeMode = "auto",
    lines: LineMode = "hough",
    scaled_hough: bool = True,
    min_line: float = 0.25,
    angle_tol: float = 20.0,
    truncate: float = 0.1,
    sampling: Sampling = "bilinear",
    search: float = 0.25,
    optimizer: Optimizer = "coordinate",
    select: Select = "outermost",
    snap: bool = True,
    stay: float = 0.02,
    side_tol: float = 0.35,
    min_gain: float = 0.0,
) -> RefinementResult:
    """Refine ``bbox`` on ``image`` and return the box with the refinement's intermediates.

    Args:
        image: (H, W, 3) RGB or (H, W) / (H, W, 1) grayscale uint8 image.
        bbox: Detector box in full-image pixels (a :class:`~spotlight.types.BBox` or
            ``(x1, y1, x2, y2)``); a box partly outside the image is clipped first.
        method: ``"default"`` or ``"paper"`` (see the module docstring).
        lam: Weight of the shape prior.
        rect_prior: Shape prior of the default method (see :class:`RefineConfig`).
        crop: See :class:`RefineConfig` (this and the following tune the default method).
        margin: See :class:`RefineConfig`.
        work_size: See :class:`RefineConfig`.
        edges: See :class:`RefineConfig`.
        lines: See :class:`RefineConfig`.
        scaled_hough: See :class:`RefineConfig`.
        min_line: See :class:`RefineConfig`.
        angle_tol: See :class:`RefineConfig`.
        truncate: See :class:`RefineConfig`.
        sampling: See :class:`RefineConfig`.
        search: See :class:`RefineConfig`.
        optimizer: See :class:`RefineConfig`.
        select: See :class:`RefineConfig`.
        snap: See :class:`RefineConfig`.
        stay: See :class:`RefineConfig`.
        side_tol: See :class:`RefineConfig`.
        min_gain: See :class:`RefineConfig`.

    Returns:
        A :class:`RefinementResult`; ``fell_back`` is True (and ``box`` is the clipped input
        box) when no lines were found or the loss did not improve.

    Raises:
        InvalidInputError: For an image that is not uint8 (H, W[, 1 | 3]); a box with
            non-finite coordinates, zero or negative area, or no overlap with the image; or
            settings outside their ranges.
    """
    try:
        cfg = RefineConfig(
            method=method,
            lam=lam,
            rect_prior=rect_prior,
            crop=crop,
            margin=margin,
            work_size=work_size,
            edges=edges,
            lines=lines,
            scaled_hough=scaled_hough,
            min_line=min_line,
            angle_tol=angle_tol,
            truncate=truncate,
            sampling=sampling,
            search=search,
            optimizer=optimizer,
            select=select,
            snap=snap,
            stay=stay,
            side_tol=side_tol,
            min_gain=min_gain,
        )
    except ValueError as exc:  # pydantic.ValidationError is a ValueError
        raise InvalidInputError(f"refine settings: {exc}", argument="config") from exc
    rgb, box = _prepare(image, bbox)
    if cfg.method == "paper":
        return _refine_paper(rgb, box, cfg.lam)
    return _refine_default(rgb, box, cfg)


def refine_bbox(
    image: Any,
    bbox: BBox | Any,
    *,
    method: Method = "default",
    lam: float = 0.5,
    rect_prior: RectPrior = "input",
    crop: bool = True,
    margin: float = 0.3,
    work_size: int = 96,
    edges: EdgeMode = "auto",
    lines: LineMode = "hough",
    scaled_hough: bool = True,
    min_line: float = 0.25,
    angle_tol: float = 20.0,
    truncate: float = 0.1,
    sampling: Sampling = "bilinear",
    search: float = 0.25,
    optimizer: Optimizer = "coordinate",
    select: Select = "outermost",
    snap: bool = True,
    stay: float = 0.02,
    side_tol: float = 0.35,
    min_gain: float = 0.0,
) -> BBox:
    """Snap a detector box onto the element's outer edges; the input box if evidence is weak.

    Same arguments as :func:`refine_bbox_detailed` (and as :class:`RefineConfig`).

    Returns:
        The refined :class:`~spotlight.types.BBox` in full-image pixels.

    Raises:
        InvalidInputError: See :func:`refine_bbox_detailed`.
    """
    return refine_bbox_detailed(
        image,
        bbox,
        method=method,
        lam=lam,
        rect_prior=rect_prior,
        crop=crop,
        margin=margin,
        work_size=work_size,
        edges=edges,
        lines=lines,
        scaled_hough=scaled_hough,
        min_line=min_line,
        angle_tol=angle_tol,
        truncate=truncate,
        sampling=sampling,
        search=search,
        optimizer=optimizer,
        select=select,
        snap=snap,
        stay=stay,
        side_tol=side_tol,
        min_gain=min_gain,
    ).box
