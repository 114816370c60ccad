"""Simulated detector errors: :class:`BoxNoise` makes any detector's boxes looser."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from spotlight._checks import check_positive
from spotlight.types import BBox, Detection, SupportsDetect

__all__ = ["BoxNoise"]


@dataclass(frozen=True)
class BoxNoise:
    """A detector whose boxes get independent Gaussian edge errors: a looser detector, simulated.

    Each edge moves by ``N(0, sigma)`` times the box's width (left, right) or height (top,
    bottom); a box keeps at least a tenth of its width and height. For a sensitivity study of box
    optimisation: the packaged detector's close-up boxes are far tighter (IoU 0.96) than those of
    the paper's detector (mAP50-95 0.29).

    Args:
        detector: The detector whose boxes are perturbed.
        sigma: Edge error as a fraction of the box's size (>= 0).
        rng: Random generator of the errors.
    """

    detector: SupportsDetect
    sigma: float
    rng: np.random.Generator

    def __post_init__(self) -> None:
        check_positive("sigma", self.sigma, allow_zero=True)

    def detect(self, rgb: Any, **kwargs: Any) -> list[Detection]:
        """The wrapped detector's detections with their boxes perturbed (and clipped)."""
        h, w = np.shape(rgb)[:2]
        out = []
        for d in self.detector.detect(rgb, **kwargs):
            b = _jitter_box(d.bbox, self.sigma, self.rng)
            if b.x1 < w and b.y1 < h and b.x2 > 0 and b.y2 > 0:  # pushed off the image: lost
                out.append(Detection(b.clip(w, h), d.score, d.class_id, d.label))
        return out


def _jitter_interval(lo: float, hi: float, e_lo: float, e_hi: float) -> tuple[float, float]:
    """``[lo, hi]`` with its ends moved by ``e_lo``, ``e_hi`` times its length; keeps 10 % of it."""
    size = hi - lo
    a, b = lo + e_lo * size, hi + e_hi * size
    if b - a < 0.1 * size:
        mid = 0.5 * (a + b)
        a, b = mid - 0.05 * size, mid + 0.05 * size
    return a, b


def _jitter_box(box: BBox, sigma: float, rng: np.random.Generator) -> BBox:
    """``box`` with each edge moved by ``N(0, sigma)`` times its width / height."""
    e = rng.normal(0.0, sigma, 4)
    x1, x2 = _jitter_interval(box.x1, box.x2, e[0], e[2])
    y1, y2 = _jitter_interval(box.y1, box.y2, e[1], e[3])
    return BBox(float(x1), float(y1), float(x2), float(y2))
