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

from spotlight.bbox_refine._api import refine_bbox, refine_bbox_detailed
from spotlight.bbox_refine._config import RefineConfig, RefinementResult
from spotlight.bbox_refine._maps import box_loss, distance_map, line_mask

__all__ = [
    "RefineConfig",
    "RefinementResult",
    "box_loss",
    "distance_map",
    "line_mask",
    "refine_bbox",
    "refine_bbox_detailed",
]
