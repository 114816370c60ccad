"""Letterboxing and box mapping, exactly as ultralytics' predictor does them.

Ultralytics works on BGR arrays (``cv2.imread``); this library's images are RGB (DESIGN.md). The
letterbox is per-channel (``cv2.resize`` INTER_LINEAR, constant grey 114 padding), so it gives the same
pixels for either order, and the model input is RGB in both: ultralytics flips BGR→RGB after
letterboxing, here there is nothing to flip.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from spotlight._typing import ImageU8
from spotlight.errors import InvalidInputError

__all__ = [
    "LetterboxInfo",
    "check_batch",
    "letterbox",
    "scale_boxes",
    "to_input_tensor",
]

PAD_VALUE = 114


@dataclass(frozen=True, slots=True)
class LetterboxInfo:
    """How an image was letterboxed.

    Attributes:
        orig_shape: ``(h0, w0)`` of the original image.
        input_shape: ``(h1, w1)`` of the letterboxed image (the model input).
        ratio: Resize factor ``r``.
        pad: ``(left, top)`` padding in pixels.
    """

    orig_shape: tuple[int, int]
    input_shape: tuple[int, int]
    ratio: float
    pad: tuple[int, int]


def letterbox(
    image: ImageU8,
    imgsz: int | tuple[int, int] = 640,
    *,
    stride: int = 32,
    auto: bool = True,
    scaleup: bool = True,
    center: bool = True,
) -> tuple[ImageU8, LetterboxInfo]:
    """Resize ``image`` to fit ``imgsz`` keeping its aspect ratio, then pad (ultralytics ``LetterBox``).

    Args:
        image: (H, W, 3) uint8 image (any channel order; the operation is per channel).
        imgsz: Target size ``S`` or ``(h, w)``.
        stride: With ``auto``, padding only reaches the next multiple of ``stride``.
        auto: ``True`` (ultralytics' ``rect`` inference): pad to a multiple of ``stride``;
            ``False``: pad to the full ``imgsz`` square/rectangle.
        scaleup: Allow enlarging (``r > 1``).
        center: Split the padding between both sides (else pad bottom/right only).

    Returns:
        The letterboxed (h1, w1, 3) uint8 image and its :class:`LetterboxInfo`.
    """
    import cv2

    h0, w0 = image.shape[:2]
    new_h, new_w = (imgsz, imgsz) if isinstance(imgsz, int) else imgsz
    r = min(new_h / h0, new_w / w0)
    if not scaleup:
        r = min(r, 1.0)
    # (max 1: an extreme aspect ratio would round a side to 0, where ultralytics crashes)
    unpad_w, unpad_h = max(round(w0 * r), 1), max(round(h0 * r), 1)
    dw, dh = new_w - unpad_w, new_h - unpad_h
    if auto:
        dw, dh = dw % stride, dh % stride
    fdw, fdh = (dw / 2, dh / 2) if center else (float(dw), float(dh))
    if (w0, h0) != (unpad_w, unpad_h):
        image = np.asarray(
            cv2.resize(image, (unpad_w, unpad_h), interpolation=cv2.INTER_LINEAR), dtype=np.uint8
        )
    top, bottom = (round(fdh - 0.1) if center else 0), round(fdh + 0.1)
    left, right = (round(fdw - 0.1) if center else 0), round(fdw + 0.1)
    if top or bottom or left or right:
        image = np.asarray(
            cv2.copyMakeBorder(
                image, top, bottom, left, right, cv2.BORDER_CONSTANT, value=(PAD_VALUE,) * 3
            ),
            dtype=np.uint8,
        )
    out = np.ascontiguousarray(image)
    info = LetterboxInfo(
        orig_shape=(h0, w0),
        input_shape=(int(out.shape[0]), int(out.shape[1])),
        ratio=r,
        pad=(left, top),
    )
    return out, info


def to_input_tensor(images: list[ImageU8], *, device: torch.device | str = "cpu") -> Tensor:
    """Stack same-sized (h, w, 3) uint8 RGB images into a (B, 3, h, w) float32 tensor in [0, 1].

    The result is a channels-last view (NHWC memory), which is what a channels-last model wants.
    """
    # a copy: inputs may be read-only (RGBDFrame.rgb), and torch.from_numpy needs writable memory
    batch = np.stack(images)
    x = torch.from_numpy(batch).to(device).permute(0, 3, 1, 2)
    return x.float().div_(255.0)


def check_batch(x: Any, stride: int) -> Tensor:
    """Check a preprocessed network input: a (B, 3, H, W) float tensor, sides multiples of ``stride``.

    Raises:
        InvalidInputError: For a non-tensor, wrong rank/channels, non-float dtype or sizes that
            are not positive multiples of ``stride`` (``argument="x"``).
    """
    if not isinstance(x, Tensor):
        raise InvalidInputError(f"x: expected a torch.Tensor, got {type(x).__name__}", argument="x")
    if x.dim() != 4 or x.shape[1] != 3:
        raise InvalidInputError(
            f"x: expected shape (B, 3, H, W), got {tuple(x.shape)}", argument="x"
        )
    if not x.is_floating_point():
        raise InvalidInputError(
            f"x: expected a float tensor in [0, 1], got {x.dtype}", argument="x"
        )
    h, w = int(x.shape[2]), int(x.shape[3])
    if h == 0 or w == 0 or h % stride or w % stride:
        raise InvalidInputError(
            f"x: H and W must be positive multiples of {stride}, got {h}x{w}", argument="x"
        )
    return x


def scale_boxes(
    boxes: Tensor, input_shape: tuple[int, int], orig_shape: tuple[int, int], *, clip: bool = True
) -> Tensor:
    """Map ``xyxy`` boxes from letterboxed input pixels back to original image pixels.

    Follows ultralytics 8.4 ``ops.scale_boxes``: per-axis gains from the rounded resized size, padding
    ``round((w1 - new_w) / 2 - 0.1)``, then clipping to the image.

    Args:
        boxes: (N, 4) ``x1, y1, x2, y2`` in input pixels (modified copy returned).
        input_shape: ``(h1, w1)`` of the model input.
        orig_shape: ``(h0, w0)`` of the original image.
        clip: Clip to ``[0, w0] × [0, h0]``.

    Returns:
        (N, 4) boxes in original image pixels.
    """
    h1, w1 = input_shape
    h0, w0 = orig_shape
    gain = min(h1 / h0, w1 / w0)
    new_h, new_w = max(round(h0 * gain), 1), max(round(w0 * gain), 1)
    gain_y, gain_x = new_h / h0, new_w / w0
    pad_x = round((w1 - new_w) / 2 - 0.1)
    pad_y = round((h1 - new_h) / 2 - 0.1)
    out = boxes.clone()
    out[..., 0] -= pad_x
    out[..., 2] -= pad_x
    out[..., 1] -= pad_y
    out[..., 3] -= pad_y
    out[..., 0] /= gain_x
    out[..., 2] /= gain_x
    out[..., 1] /= gain_y
    out[..., 3] /= gain_y
    if clip:
        out[..., 0].clamp_(0, w0)
        out[..., 2].clamp_(0, w0)
        out[..., 1].clamp_(0, h0)
        out[..., 3].clamp_(0, h0)
    return out
