"""Bounding-box refinement: snap a detector box onto the outer edges of the element's casing.

Two methods share one objective, ``L = L_dist + lam * L_rect``: ``L_dist`` is the mean, over
the four box sides, of the mean of a normalised distance-to-line map ``D`` sampled along the
side, and ``L_rect`` is a shape prior.

``RefineConfig(method="paper")``
    The authors' pipeline, reproduced faithfully as the baseline: Canny(50, 150, aperture 3)
    on the whole colour image, probabilistic Hough lines (rho 1, theta 1°, threshold 30,
    minimum length 50, maximum gap 10) drawn 1 px wide, exact Euclidean distance transform,
    min-max normalisation over the whole image, coordinates truncated to integers, squareness
    prior ``1 - min(w, h) / max(w, h)``, Nelder-Mead (``xatol=1e-8``) from the detector box
    inside the image bounds, result cast to ``int``.

``RefineConfig(method="default")`` (the default)
    The same objective on a crop around the box, with the changes that the benchmark
    (``benchmarks/bbox_refine.py``, ``docs/bbox-refinement.md``) found to matter: the crop is
    rescaled so that the box is 96 px; Canny thresholds come from the crop's own gradient
    statistics; the "lines" are the long Canny contours (a length filter scaled with the box);
    ``D`` is truncated at 10 % of the box size instead of min-max normalised; ``D`` is
    integrated exactly along the sides (bilinear, a continuous objective); each side searches
    ±17 % of the box size and goes to the **outermost** local minimum of the loss where it is
    supported by a line and has casing-coloured pixels just inside it (so rockers, screens
    and shadows cannot pull it in); a fitted-line snap moves it to the extreme end of a slanted
    edge; and the detector box is returned (``fell_back``) unless all four sides found the
    casing and the loss improved.

Examples:
    >>> import numpy as np
    >>> from spotlight.types import BBox
    >>> img = np.full((120, 160, 3), 90, np.uint8)
    >>> img[30:91, 50:111] = 230  # a plate on pixels 50..110 x 30..90: extent 49.5..110.5
    >>> truth = BBox(49.5, 29.5, 110.5, 90.5)
    >>> detector = BBox(45.0, 36.0, 116.0, 86.0)
    >>> round(detector.iou(truth), 2), round(refine_bbox(img, detector).box.iou(truth), 2)
    (0.72, 0.97)
"""

from __future__ import annotations

from spotlight.bbox_refine._api import refine_bbox
from spotlight.bbox_refine._config import RefineConfig, RefinementResult

__all__ = [
    "RefineConfig",
    "RefinementResult",
    "refine_bbox",
]
