"""Public entry point: :func:`refine_bbox`."""

from __future__ import annotations

from typing import Any

from spotlight._checks import as_array, as_rgb_image, check_config
from spotlight._typing import ImageU8
from spotlight.bbox_refine._config import RefineConfig, RefinementResult
from spotlight.bbox_refine._default import _refine_default
from spotlight.bbox_refine._edges import _refine_edges
from spotlight.bbox_refine._paper import _refine_paper
from spotlight.errors import InvalidInputError
from spotlight.types import BBox

__all__ = ["refine_bbox"]

_DEFAULT = RefineConfig()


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


def refine_bbox(
    image: Any, bbox: BBox | Any, *, config: RefineConfig = _DEFAULT
) -> RefinementResult:
    """Snap a detector box onto the element's outer edges; the input box if evidence is weak.

    Args:
        image: (H, W, 3) RGB or (H, W) / (H, W, 1) grayscale uint8 image.
        bbox: Detector box in full-image pixels (a :class:`~spotlight.types.BBox` or
            ``(x1, y1, x2, y2)``); a box partly outside the image is clipped first.
        config: The settings, ``method="distance"`` (default), ``"edges"`` or ``"paper"`` among them
            (see :class:`RefineConfig` and the module docstring).

    Returns:
        A :class:`RefinementResult`: ``.box`` is the refined box in full-image pixels;
        ``fell_back`` is True (and ``box`` is the clipped input box) when no lines were found or
        the loss did not improve.

    Raises:
        InvalidInputError: For an image that is not uint8 (H, W[, 1 | 3]); a box with
            non-finite coordinates, zero or negative area, or no overlap with the image; or a
            ``config`` that is not a :class:`RefineConfig`.
    """
    cfg = check_config(config, RefineConfig)
    rgb, box = _prepare(image, bbox)
    if cfg.method == "paper":
        return _refine_paper(rgb, box, cfg.lam)
    if cfg.method == "distance":
        return _refine_default(rgb, box, cfg)
    res = _refine_edges(rgb, box, cfg)
    if res.fell_back and cfg.second == "distance":
        return _refine_default(rgb, box, cfg)
    return res
