"""Public entry points: :func:`refine_bbox` and :func:`refine_bbox_detailed`."""

from __future__ import annotations

from typing import Any

from spotlight._checks import as_array, as_rgb_image
from spotlight._typing import ImageU8
from spotlight.bbox_refine._config import (
    EdgeMode,
    LineMode,
    Method,
    Optimizer,
    RectPrior,
    RefineConfig,
    RefinementResult,
    Sampling,
    Select,
)
from spotlight.bbox_refine._default import _refine_default
from spotlight.bbox_refine._paper import _refine_paper
from spotlight.errors import InvalidInputError
from spotlight.types import BBox

__all__ = ["refine_bbox", "refine_bbox_detailed"]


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
    lines: LineMode = "contours",
    scaled_hough: bool = True,
    min_line: float = 0.4,
    angle_tol: float = 20.0,
    truncate: float = 0.1,
    sampling: Sampling = "bilinear",
    search: float = 0.17,
    optimizer: Optimizer = "coordinate",
    select: Select = "outermost",
    snap: bool = True,
    stay: float = 0.02,
    side_tol: float = 0.3,
    min_gain: float = 0.0,
    plate_tol: float = 25.0,
    min_sides: int = 4,
    support_band: float = 0.0,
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
        plate_tol: See :class:`RefineConfig`.
        min_sides: See :class:`RefineConfig`.
        support_band: See :class:`RefineConfig`.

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
            plate_tol=plate_tol,
            min_sides=min_sides,
            support_band=support_band,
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
    lines: LineMode = "contours",
    scaled_hough: bool = True,
    min_line: float = 0.4,
    angle_tol: float = 20.0,
    truncate: float = 0.1,
    sampling: Sampling = "bilinear",
    search: float = 0.17,
    optimizer: Optimizer = "coordinate",
    select: Select = "outermost",
    snap: bool = True,
    stay: float = 0.02,
    side_tol: float = 0.3,
    min_gain: float = 0.0,
    plate_tol: float = 25.0,
    min_sides: int = 4,
    support_band: float = 0.0,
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
        plate_tol=plate_tol,
        min_sides=min_sides,
        support_band=support_band,
    ).box
