"""Bounding-box refinement: snap a detector box onto the outer edges of the element's casing.

``RefineConfig(method="distance")`` (the default)
    The paper's objective ``L = L_dist + lam * L_rect`` (``L_dist``: the mean over the four
    sides of a normalised distance-to-line map ``D`` sampled along the side; ``L_rect``: a
    shape prior) on a crop around the box, with the changes ``benchmarks/bbox_refine.py``
    found to matter: the box rescaled to 96 px; Canny thresholds from the crop's gradient
    statistics; the long Canny contours as "lines"; ``D`` truncated at 10 % of the box size;
    ``D`` integrated exactly along the sides; each side searching ±17 % and going to the
    **outermost** supported local minimum with casing-coloured pixels just inside it; a
    fitted-line snap for slanted edges; the detector box returned (``fell_back``) unless all
    four sides found the casing and the loss improved.

``RefineConfig(method="edges")``
    **Edge lines.** On a crop around the box (downscaled so the box is at most 96 px), the
    colour gradient across each side is searched for straight edges: gradient peaks that
    line up over most of the side, slanted up to ±8.5°. Each side takes the outermost edge
    that has the casing's colour just inside it and a colour step across it; a side is not
    moved when a rival edge is about as strong, or when searches started from a grown and a
    shrunk box disagree. The four edge lines are intersected and the box of the resulting
    quadrilateral is the answer (rotated and perspective plates get the box of their
    corners). With fewer than three sides found, the ``"distance"`` method runs instead
    (``second="distance"``; ``"none"`` returns the input box). Tuned on
    :func:`spotlight.testing.switch_image` images and real photos
    (``benchmarks/bbox_refine_outside.py``, ``docs/bbox-refinement.md``). Better on that
    generator's images (IoU 0.903 against 0.837), level on real held-out photos, lower on
    the simulator's renders and 4× slower, so not the default.

``RefineConfig(method="paper")``
    The authors' pipeline, reproduced faithfully as the baseline: Canny(50, 150, aperture 3)
    on the whole colour image, probabilistic Hough lines (rho 1, theta 1°, threshold 30,
    minimum length 50, maximum gap 10) drawn 1 px wide, exact Euclidean distance transform,
    min-max normalisation over the whole image, coordinates truncated to integers, squareness
    prior ``1 - min(w, h) / max(w, h)``, Nelder-Mead (``xatol=1e-8``) from the detector box
    inside the image bounds, result cast to ``int``.

Examples:
    >>> import numpy as np
    >>> from spotlight.types import BBox
    >>> img = np.full((120, 160, 3), 90, np.uint8)
    >>> img[30:91, 50:111] = 230  # a plate on pixels 50..110 x 30..90: extent 49.5..110.5
    >>> truth = BBox(49.5, 29.5, 110.5, 90.5)
    >>> detector = BBox(45.0, 36.0, 116.0, 86.0)
    >>> round(detector.iou(truth), 2), round(refine_bbox(img, detector).box.iou(truth), 2)
    (0.72, 1.0)
"""

from __future__ import annotations

from spotlight.bbox_refine._api import refine_bbox
from spotlight.bbox_refine._config import RefineConfig, RefinementResult

__all__ = [
    "RefineConfig",
    "RefinementResult",
    "refine_bbox",
]
