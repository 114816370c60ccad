"""Bounding-box refinement figure in the style of the paper's Fig. 3.

Three panels: the line image, the distance map ``D`` and the image with the detector box and
the refined box (and the ground truth when given).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from spotlight.bbox_refine import RefinementResult
from spotlight.errors import InvalidInputError
from spotlight.types import BBox
from spotlight.viz._mpl import pyplot

__all__ = ["plot_refinement"]

_INPUT = "#e6194b"
_REFINED = "#3cb44b"
_TRUTH = "#ffe119"


def _to_work(result: RefinementResult, box: BBox) -> tuple[float, float, float, float]:
    x0, y0 = result.offset
    s = result.scale
    u1, v1 = (box.x1 - x0 + 0.5) * s - 0.5, (box.y1 - y0 + 0.5) * s - 0.5
    u2, v2 = (box.x2 - x0 + 0.5) * s - 0.5, (box.y2 - y0 + 0.5) * s - 0.5
    return u1, v1, u2 - u1, v2 - v1


def plot_refinement(
    image: Any,
    result: RefinementResult,
    *,
    truth: BBox | None = None,
    margin: float = 0.4,
    title: str | None = None,
) -> Any:
    """Draw a refinement: line image, distance map, and initial vs refined box.

    Args:
        image: (H, W, 3) or (H, W) uint8 image the refinement ran on.
        result: What :func:`spotlight.bbox_refine.refine_bbox` returned.
        truth: Optional ground-truth box (full-image pixels), drawn in yellow.
        margin: Context shown around the boxes in the third panel, as a fraction of the
            box's longer side.
        title: Figure title (default: method, losses and whether it fell back).

    Returns:
        The matplotlib Figure (three axes).

    Raises:
        InvalidInputError: If ``result`` is not a RefinementResult or ``image`` is no image.
    """
    if not isinstance(result, RefinementResult):
        raise InvalidInputError("result: expected a RefinementResult", argument="result")
    img = np.asarray(image)
    if img.ndim not in (2, 3) or img.dtype != np.uint8:
        raise InvalidInputError(
            f"image: expected an (H, W[, 3]) uint8 image, got {img.shape} {img.dtype}",
            argument="image",
        )
    plt = pyplot()
    fig, (ax_l, ax_d, ax_i) = plt.subplots(1, 3, figsize=(13.0, 4.4))
    boxes = [("detector", result.input_box, _INPUT), ("refined", result.box, _REFINED)]
    if truth is not None:
        boxes.append(("truth", truth, _TRUTH))

    ax_l.imshow(result.line_mask, cmap="gray", interpolation="nearest")
    ax_l.set_title("line image")
    im = ax_d.imshow(result.distance_map, cmap="viridis", vmin=0.0, vmax=1.0)
    ax_d.set_title("distance map D")
    fig.colorbar(im, ax=ax_d, fraction=0.046, pad=0.04)
    for ax in (ax_l, ax_d):
        for _, b, color in boxes:
            u, v, w, h = _to_work(result, b)
            ax.add_patch(plt.Rectangle((u, v), w, h, fill=False, ec=color, lw=1.2))

    ax_i.imshow(img, cmap="gray" if img.ndim == 2 else None)
    for label, b, color in boxes:
        ax_i.add_patch(
            plt.Rectangle(
                (b.x1, b.y1), b.width, b.height, fill=False, ec=color, lw=1.4, label=label
            )
        )
    ref = result.input_box
    m = margin * max(ref.width, ref.height)
    x1 = min(b.x1 for _, b, _ in boxes) - m
    x2 = max(b.x2 for _, b, _ in boxes) + m
    y1 = min(b.y1 for _, b, _ in boxes) - m
    y2 = max(b.y2 for _, b, _ in boxes) + m
    ax_i.set_xlim(max(x1, -0.5), min(x2, img.shape[1] - 0.5))
    ax_i.set_ylim(min(y2, img.shape[0] - 0.5), max(y1, -0.5))
    ax_i.legend(loc="lower right", fontsize=7)
    ax_i.set_title("initial vs refined")
    for ax in (ax_l, ax_d, ax_i):
        ax.set_xticks([])
        ax.set_yticks([])
    if title is None:
        state = f"fell back: {result.reason}" if result.fell_back else "refined"
        title = (
            f"{result.method}: loss {result.loss_before:.3f} → {result.loss_after:.3f} ({state})"
        )
    fig.suptitle(title)
    fig.tight_layout()
    return fig
