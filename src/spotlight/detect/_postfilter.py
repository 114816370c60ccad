"""Optional post-filters of the SpotLight reference code (``filter_detections_ultralytics``).

Applied in this order by :func:`filter_detections`:

1. squareness ``min(w, h) / max(w, h) > min_squareness`` (0.5);
2. area ``< max_area_ratio × median area`` (3×, median over the boxes entering this step);
3. nesting: a box that contains the centre of a *larger* box is dropped (all pairs judged on the
   boxes that survived step 2; the reference code indexes a stale area array here whenever step 2
   removed a box — this version does not).

Each step is also available alone. All take and return ``list[Detection]`` and keep the input order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from spotlight._checks import check_positive
from spotlight.types import Detection

__all__ = [
    "filter_area",
    "filter_detections",
    "filter_nested",
    "filter_squareness",
]


def filter_squareness(
    detections: Sequence[Detection], *, min_squareness: float = 0.5
) -> list[Detection]:
    """Keep boxes with ``min(w, h) / max(w, h) > min_squareness``.

    Raises:
        InvalidInputError: If ``min_squareness`` is negative or not finite.
    """
    thr = check_positive("min_squareness", min_squareness, allow_zero=True)
    out = []
    for d in detections:
        w, h = d.bbox.width, d.bbox.height
        if min(w, h) / max(w, h) > thr:
            out.append(d)
    return out


def filter_area(detections: Sequence[Detection], *, max_area_ratio: float = 3.0) -> list[Detection]:
    """Keep boxes whose area is ``< max_area_ratio ×`` the median area of ``detections``.

    Raises:
        InvalidInputError: If ``max_area_ratio`` is not a positive number.
    """
    ratio = check_positive("max_area_ratio", max_area_ratio)
    if not detections:
        return []
    areas = np.array([d.bbox.area for d in detections])
    limit = ratio * float(np.median(areas))
    return [d for d, a in zip(detections, areas, strict=True) if a < limit]


def filter_nested(detections: Sequence[Detection]) -> list[Detection]:
    """Drop every box that contains the centre of a strictly larger box (borders included)."""
    n = len(detections)
    if n < 2:
        return list(detections)
    xyxy = np.array([d.bbox.xyxy() for d in detections])  # (n, 4)
    area = (xyxy[:, 2] - xyxy[:, 0]) * (xyxy[:, 3] - xyxy[:, 1])
    cx = (xyxy[:, 0] + xyxy[:, 2]) / 2
    cy = (xyxy[:, 1] + xyxy[:, 3]) / 2
    # contains[i, j]: box i contains the centre of box j
    contains = (
        (xyxy[:, None, 0] <= cx[None, :])
        & (cx[None, :] <= xyxy[:, None, 2])
        & (xyxy[:, None, 1] <= cy[None, :])
        & (cy[None, :] <= xyxy[:, None, 3])
    )
    smaller = area[:, None] < area[None, :]
    drop: list[bool] = np.asarray((contains & smaller).any(axis=1), dtype=bool).tolist()
    return [d for d, dr in zip(detections, drop, strict=True) if not dr]


def filter_detections(
    detections: Sequence[Detection],
    *,
    squareness: bool = True,
    area: bool = True,
    nested: bool = True,
    min_squareness: float = 0.5,
    max_area_ratio: float = 3.0,
) -> list[Detection]:
    """The reference post-filter chain: squareness, then area vs median, then nesting.

    Args:
        detections: Detections of one image.
        squareness: Apply :func:`filter_squareness`.
        area: Apply :func:`filter_area`.
        nested: Apply :func:`filter_nested`.
        min_squareness: Threshold of the squareness filter.
        max_area_ratio: Threshold of the area filter (multiple of the median area).

    Returns:
        The surviving detections, input order kept.

    Examples:
        >>> from spotlight.types import BBox, Detection
        >>> dets = [Detection(BBox(0, 0, 10, 10), 0.9), Detection(BBox(0, 0, 10, 40), 0.8)]
        >>> [d.score for d in filter_detections(dets)]
        [0.9]
    """
    out = list(detections)
    if squareness:
        out = filter_squareness(out, min_squareness=min_squareness)
    if area:
        out = filter_area(out, max_area_ratio=max_area_ratio)
    if nested:
        out = filter_nested(out)
    return out
