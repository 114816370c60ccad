"""Settings and result types of the refinement."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from pydantic import Field

from spotlight._config import FrozenConfig
from spotlight._typing import BoolArray, FloatArray
from spotlight.types import BBox

__all__ = [
    "F32",
    "EdgeMode",
    "LineMode",
    "Method",
    "Optimizer",
    "RectPrior",
    "RefineConfig",
    "RefinementResult",
    "Sampling",
    "Select",
]

Method = Literal["distance", "edges", "paper"]
RectPrior = Literal["square", "input", "none"]
EdgeMode = Literal["auto", "fixed"]
LineMode = Literal["contours", "hough", "edges"]
Sampling = Literal["bilinear", "nearest"]
Optimizer = Literal["coordinate", "nelder-mead"]
Select = Literal["outermost", "supported", "best"]

F32 = npt.NDArray[np.float32]


class RefineConfig(FrozenConfig):
    """Settings of :func:`refine_bbox` (pydantic, frozen; an impossible value names its field).

    Only ``method`` and ``lam`` apply to ``method="paper"``. The first block of fields below
    tunes ``method="distance"`` (the default; also the second step of ``"edges"``); the
    second block tunes the edge-line step of ``method="edges"``. Most exist so that each design choice can be
    switched off and measured.

    Attributes:
        method: ``"distance"`` (the default: the paper's objective on a distance map),
            ``"edges"`` (edge lines, then ``"distance"`` where they are not conclusive, see
            ``second``) or ``"paper"`` (the authors' pipeline).
        lam: Weight of the shape prior ``L_rect``.
        rect_prior: ``"square"`` (the paper's ``1 - min(w,h)/max(w,h)``), ``"input"`` (the
            same ratio between the candidate's and the detector box's aspect ratios) or
            ``"none"``.
        crop: Work on a crop around the box (True) or on the whole image (False).
        margin: Crop margin on each side, as a fraction of the box's longer side.
        work_size: The crop is downscaled (never upscaled) so that the box's longer side is
            at most this many pixels; 0 keeps the native resolution.
        edges: ``"auto"``: Canny thresholds from the crop's gradient percentiles;
            ``"fixed"``: the paper's 50/150.
        lines: What ``D`` measures the distance to: ``"contours"``: Canny edge chains whose
            extent is at least ``min_line`` × the box's shorter side; ``"hough"``:
            probabilistic Hough segments (the paper's step, parameters scaled with the box
            when ``scaled_hough``); ``"edges"``: every Canny edge pixel.
        scaled_hough: Scale Hough threshold, minimum length and gap with the box size (True)
            or use the paper's fixed 30/50/10 px at working resolution (False).
        min_line: Minimum contour extent / Hough segment length, as a fraction of the box's
            shorter side.
        angle_tol: With ``lines="hough"``, keep only segments within this many degrees of
            horizontal or vertical (90 keeps all).
        truncate: ``D`` = distance / (``truncate`` × box size), clipped to 1. 0 uses the
            paper's min-max normalisation over the (cropped) map instead.
        sampling: How ``D`` is read along the sides: ``"bilinear"`` or ``"nearest"``.
        search: Each side may move at most this fraction of the box's width (x sides) or
            height (y sides); 0 lets it move anywhere inside the crop.
        optimizer: For ``select="best"``: ``"coordinate"`` (vectorised coordinate search on
            a 1-px grid) or ``"nelder-mead"`` (scipy, bounded).
        select: ``"outermost"``: each side goes to the outermost supported local minimum
            of the loss (see ``side_tol``, ``plate_tol``); ``"supported"``: the lowest
            supported local minimum; ``"best"``: plain minimisation with ``optimizer``.
        snap: After the search, move each supported side to the extreme end of a line
            fitted to its outermost edge pixels (slanted edges: perspective, rotated plates).
        stay: Weight of a small penalty on moving away from the detector box (per side,
            as a fraction of the box size); breaks ties in favour of the input.
        side_tol: A side position is *supported* when the mean ``D`` along it is at most
            this; a refined side that is not supported keeps its input position (1 turns the
            per-side fallback off).
        min_gain: The input box is returned (``fell_back``) unless the loss drops by more
            than this.
        plate_tol: A side position counts as supported only if the strip just inside it is
            within this many grey levels of the casing's median grey (0 turns it off).
        min_sides: The input box is returned unless at least this many sides found a line.
        support_band: Support (``side_tol``, ``min_sides``) is measured on a second map
            truncated at this fraction of the box size, more tolerant of slanted edges than
            the loss map; 0 uses the loss map.

    The fields below tune the edge-line step of ``method="edges"`` (``margin`` and
    ``work_size`` apply to it too):

    Attributes:
        blur: Gaussian blur (working px) before the gradients.
        trim: Each side's rows skip this fraction of the side at both ends (corners).
        band: Each side looks for edges within ± this fraction of the box size.
        max_slope: Steepest edge slant tried (0.15 ≈ 8.5°).
        min_support: An edge must have a gradient peak on at least this share of rows.
        min_strength: Candidates weaker than this × the strongest are ignored.
        grad_thr: Gradient peaks below this (grey levels per px) are ignored.
        grad_rel: ... and below this × the crop's 99th-percentile gradient (for the mask).
        peak_rel: ... and below this × the band's strongest gradient.
        ambiguity: A side is not moved when an edge other than the chosen one is at least
            this × as strong (0 turns it off).
        casing_tol: The strip just inside a chosen edge must be within this many grey levels
            (per channel) of the casing's colour (0 turns the test off).
        contrast: ... and differ by at least this from the strip just outside it.
        strip: Offset of those strips from the edge, as a fraction of the box size.
        ring: The casing colour is read between 5 % and this fraction inside the box.
        agree: A side moves only if searches started from the box grown and shrunk by
            ``start_shift`` end within this fraction of the box size of it (0: off).
        start_shift: See ``agree``.
        passes: Rounds of the side search (each re-centres the bands on the last box).
        edge_sides: Fewer sides with an edge than this: the edge step declines.
        second: When the edge step declines, ``"distance"`` runs the distance method;
            ``"none"`` returns the input box.
    """

    method: Method = "distance"
    lam: float = Field(0.5, ge=0.0)
    rect_prior: RectPrior = "input"
    crop: bool = True
    margin: float = Field(0.3, ge=0.0)
    work_size: int = Field(96, ge=0)
    edges: EdgeMode = "auto"
    lines: LineMode = "contours"
    scaled_hough: bool = True
    min_line: float = Field(0.4, ge=0.0)
    angle_tol: float = Field(20.0, ge=0.0, le=90.0)
    truncate: float = Field(0.1, ge=0.0)
    sampling: Sampling = "bilinear"
    search: float = Field(0.17, ge=0.0)
    optimizer: Optimizer = "coordinate"
    select: Select = "outermost"
    snap: bool = True
    stay: float = Field(0.02, ge=0.0)
    side_tol: float = Field(0.3, ge=0.0)
    min_gain: float = Field(0.0, ge=0.0)
    plate_tol: float = Field(25.0, ge=0.0)
    min_sides: int = Field(4, ge=1, le=4)
    support_band: float = Field(0.0, ge=0.0)
    blur: float = Field(1.0, ge=0.0)
    trim: float = Field(0.15, ge=0.0, lt=0.5)
    band: float = Field(0.22, gt=0.0, le=0.5)
    max_slope: float = Field(0.15, ge=0.0, le=1.0)
    min_support: float = Field(0.65, gt=0.0, le=1.0)
    min_strength: float = Field(0.3, ge=0.0, le=1.0)
    grad_thr: float = Field(2.0, ge=0.0)
    grad_rel: float = Field(0.05, ge=0.0, le=1.0)
    peak_rel: float = Field(0.2, ge=0.0, le=1.0)
    ambiguity: float = Field(0.5, ge=0.0)
    casing_tol: float = Field(20.0, ge=0.0)
    contrast: float = Field(6.0, ge=0.0)
    strip: float = Field(0.03, ge=0.0)
    ring: float = Field(0.18, gt=0.0, lt=0.5)
    agree: float = Field(0.02, ge=0.0)
    start_shift: float = Field(0.08, ge=0.0, le=0.3)
    second: Literal["distance", "none"] = "distance"
    passes: int = Field(2, ge=1, le=5)
    edge_sides: int = Field(3, ge=1, le=4)


@dataclass(frozen=True, slots=True)
class RefinementResult:
    """What :func:`refine_bbox` returns: the box and the intermediates (for figures).

    Attributes:
        box: The refined box, full-image pixel coordinates (the input box when ``fell_back``).
        input_box: The detector box after clipping to the image.
        loss_before: Objective at ``input_box``.
        loss_after: Objective at ``box`` (equals ``loss_before`` when ``fell_back``).
        iterations: Optimiser iterations (coordinate rounds, or Nelder-Mead iterations).
        fell_back: Whether the input box was returned unchanged.
        reason: Why it fell back ("no lines", "no improvement", ...), empty otherwise.
        method: ``"distance"``, ``"edges"`` or ``"paper"``.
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
