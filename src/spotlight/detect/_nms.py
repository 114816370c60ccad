"""Non-maximum suppression in pure, vectorised torch (no torchvision).

:func:`nms` is exact greedy NMS (the result of ``torchvision.ops.nms``: sort by score, keep a box
unless a kept higher-scored box overlaps it with IoU ``> iou_threshold``), computed block by block:

1. candidates are sorted once by score;
2. each block of ``block`` candidates is first tested against all boxes kept so far (one IoU matrix);
3. the survivors are resolved among themselves with a fixed-point iteration on the block's
   upper-triangular overlap matrix (``keep[i] = not any(keep[j] and overlap[j, i] for j < i)``), which
   reaches the unique greedy solution in a few matrix steps;
4. it stops as soon as ``max_keep`` boxes are kept — the first ``max_keep`` of greedy NMS do not depend
   on the boxes after them, so this is exact, not a truncation.

:func:`non_max_suppression` wraps it the way ultralytics' ``non_max_suppression`` does (confidence
filter, best class per anchor or multi-label, optional class filter, top-``max_nms`` cap, per-class
suppression, ``max_det``). Per-class suppression uses a class-equality mask instead of ultralytics'
``cls * 7680`` box offset, which is the same in exact arithmetic and avoids its float32 rounding.
There is no time limit: the result is never silently cut short.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import NamedTuple

import torch
from torch import Tensor

__all__ = [
    "NmsResult",
    "box_iou",
    "nms",
    "non_max_suppression",
    "xywh2xyxy",
]

logger = logging.getLogger(__name__)


def xywh2xyxy(x: Tensor) -> Tensor:
    """``(..., 4)`` ``cx, cy, w, h`` → ``x1, y1, x2, y2`` (same float ops as ultralytics)."""
    y = torch.empty_like(x)
    xy = x[..., :2]
    wh = x[..., 2:] / 2
    y[..., :2] = xy - wh
    y[..., 2:] = xy + wh
    return y


def box_iou(a: Tensor, b: Tensor) -> Tensor:
    """Pairwise IoU of ``(N, 4)`` and ``(M, 4)`` ``xyxy`` boxes → ``(N, M)``.

    Uses torchvision's formula ``inter / (area_a + area_b - inter)``; pairs of zero-area boxes give
    NaN (which compares False against any threshold) — use :func:`torch.nan_to_num` to display.
    """
    ax1, ay1, ax2, ay2 = (a[:, k : k + 1] for k in range(4))
    bx1, by1, bx2, by2 = (b[:, k] for k in range(4))
    w = torch.minimum(ax2, bx2).sub_(torch.maximum(ax1, bx1)).clamp_(min=0)
    h = torch.minimum(ay2, by2).sub_(torch.maximum(ay1, by1)).clamp_(min=0)
    inter = w.mul_(h)
    area_a = (ax2 - ax1) * (ay2 - ay1)
    area_b = (bx2 - bx1) * (by2 - by1)
    union = (area_a + area_b).sub_(inter)
    return inter.div_(union)


def _overlaps(a: Tensor, b: Tensor, thr: float, ca: Tensor | None, cb: Tensor | None) -> Tensor:
    m = box_iou(a, b) > thr
    if ca is not None and cb is not None:
        m &= ca[:, None] == cb[None, :]
    return m


def _resolve_block(over: Tensor) -> Tensor:
    """Greedy keep mask for candidates in order, given ``over[j, i]`` = "j would suppress i"."""
    m = over.shape[0]
    tri = torch.triu(over, diagonal=1).float()
    keep = torch.ones(m, dtype=torch.bool, device=over.device)
    for _ in range(m + 1):
        # i is suppressed if some kept j < i overlaps it
        new = (keep.float() @ tri) == 0
        if torch.equal(new, keep):
            break
        keep = new
    return keep


def nms(
    boxes: Tensor,
    scores: Tensor,
    iou_threshold: float,
    *,
    classes: Tensor | None = None,
    max_keep: int | None = None,
    block: int = 128,
    presorted: bool = False,
) -> Tensor:
    """Exact greedy NMS.

    Args:
        boxes: (N, 4) ``xyxy`` boxes.
        scores: (N,) scores.
        iou_threshold: A box is suppressed by a kept higher-scored box when IoU ``>`` this.
        classes: (N,) class ids; when given, boxes only suppress boxes of the same class.
        max_keep: Stop after this many kept boxes (exact: these are the first ``max_keep`` of the
            full result).
        block: Largest number of candidates resolved per vectorised step.
        presorted: ``boxes`` are already in descending score order (ties by index).

    Returns:
        (K,) int64 indices into ``boxes``, in descending score order (ties: lower index first).
    """
    n = int(boxes.shape[0])
    if n == 0 or (max_keep is not None and max_keep <= 0):
        return torch.empty(0, dtype=torch.long, device=boxes.device)
    if presorted:
        order = torch.arange(n, device=boxes.device)
        b = boxes.float()
        c = classes
    else:
        order = torch.sort(scores, descending=True, stable=True).indices
        b = boxes[order].float()
        c = classes[order] if classes is not None else None
    limit = n if max_keep is None else int(max_keep)
    kept_pos: list[Tensor] = []
    kept_boxes = b[:0]
    kept_cls = c[:0] if c is not None else None
    n_kept = 0
    start, size = 0, min(block, 64)  # small first block: the top boxes suppress most of the rest
    while start < n and n_kept < limit:
        stop = min(start + size, n)
        blk = b[start:stop]
        blk_cls = c[start:stop] if c is not None else None
        if n_kept:  # against everything kept so far
            hit = _overlaps(kept_boxes, blk, iou_threshold, kept_cls, blk_cls).any(0)
            sel = (~hit).nonzero().squeeze(1)
        else:
            sel = torch.arange(stop - start, device=b.device)
        if sel.numel():
            cand = blk[sel]
            cand_cls = blk_cls[sel] if blk_cls is not None else None
            keep = _resolve_block(_overlaps(cand, cand, iou_threshold, cand_cls, cand_cls))
            new = sel[keep][: limit - n_kept]
            if new.numel():
                kept_pos.append(new + start)
                kept_boxes = torch.cat((kept_boxes, blk[new]))
                if kept_cls is not None and blk_cls is not None:
                    kept_cls = torch.cat((kept_cls, blk_cls[new]))
                n_kept += int(new.numel())
        start, size = stop, min(size * 2, block)
    if not kept_pos:
        return torch.empty(0, dtype=torch.long, device=boxes.device)
    return order[torch.cat(kept_pos)]


class NmsResult(NamedTuple):
    """Detections of one image after NMS.

    Attributes:
        det: (K, 6) ``x1, y1, x2, y2, conf, cls`` in the raw output's pixel frame, by descending conf.
        anchor_index: (K,) anchor index (column of the raw output) of each detection.
    """

    det: Tensor
    anchor_index: Tensor


def non_max_suppression(
    prediction: Tensor,
    conf: float = 0.25,
    iou: float = 0.7,
    *,
    classes: Sequence[int] | None = None,
    agnostic: bool = False,
    multi_label: bool = False,
    max_det: int = 300,
    max_nms: int = 30000,
) -> list[NmsResult]:
    """Ultralytics-equivalent NMS over a batch of raw head outputs.

    Args:
        prediction: (B, 4 + nc, N) eval-mode head output (``cx, cy, w, h`` + class scores).
        conf: Keep candidates whose (best) class score is ``> conf``.
        iou: IoU threshold of the suppression (``>`` suppresses).
        classes: Keep only these class ids (after picking each anchor's best class, as ultralytics).
        agnostic: Suppress across classes.
        multi_label: One candidate per (anchor, class) above ``conf`` instead of the best class only.
        max_det: Detections kept per image.
        max_nms: At most this many highest-scoring candidates enter the suppression (logged when
            the cap is hit).

    Returns:
        One :class:`NmsResult` per image.
    """
    bs, rows, _ = prediction.shape
    nc = rows - 4
    pred = prediction.transpose(-1, -2)  # (B, N, 4 + nc)
    cls_filter = (
        torch.tensor(list(classes), device=prediction.device, dtype=prediction.dtype)
        if classes is not None
        else None
    )
    out: list[NmsResult] = []
    for xi in range(bs):
        scores_all = pred[xi, :, 4:]
        cand = (scores_all.amax(1) > conf).nonzero().squeeze(1)
        x = pred[xi, cand]
        box = xywh2xyxy(x[:, :4])
        if multi_label:
            i, j = (x[:, 4:] > conf).nonzero(as_tuple=True)
            box, score, cls, index = box[i], x[i, 4 + j], j.to(x.dtype), cand[i]
        else:
            score, j = x[:, 4:].max(1)
            keep = score > conf
            box, score, cls, index = box[keep], score[keep], j[keep].to(x.dtype), cand[keep]
        if cls_filter is not None:
            keep = (cls[:, None] == cls_filter[None, :]).any(1)
            box, score, cls, index = box[keep], score[keep], cls[keep], index[keep]
        if score.numel() > max_nms:
            logger.info("NMS: %d candidates, keeping the top %d (max_nms)", score.numel(), max_nms)
        top = torch.sort(score, descending=True, stable=True).indices[:max_nms]
        box, score, cls, index = box[top], score[top], cls[top], index[top]
        k = nms(
            box,
            score,
            iou,
            classes=None if agnostic or nc == 1 else cls,
            max_keep=max_det,
            presorted=True,
        )
        det = torch.cat((box[k], score[k, None], cls[k, None]), 1)
        out.append(NmsResult(det, index[k]))
    return out
