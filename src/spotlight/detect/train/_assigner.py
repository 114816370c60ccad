"""Task-aligned assignment (TOOD, as used by YOLOv8) and the box helpers it needs.

For each ground-truth box, the anchors whose centres lie inside it are ranked by the alignment
metric ``t = s^α · u^β`` (``s``: predicted score of the GT class, ``u``: CIoU of the predicted box
with the GT box); the top ``k`` become positives. An anchor claimed by several GTs keeps the one it
overlaps most. Soft targets are the one-hot GT class scaled, per GT, by ``t / max(t) · max(u)``
over that GT's positives.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import Tensor

__all__ = [
    "Assignment",
    "TaskAlignedAssigner",
    "bbox2dist",
    "bbox_iou",
    "dist2bbox",
    "make_anchors",
]


def bbox_iou(box1: Tensor, box2: Tensor, *, ciou: bool = False, eps: float = 1e-7) -> Tensor:
    """IoU (or Complete-IoU) of corresponding xyxy boxes, broadcasting over leading dims.

    Args:
        box1: (..., 4) ``x1, y1, x2, y2``.
        box2: (..., 4), broadcastable to ``box1``.
        ciou: Return CIoU = IoU − ρ²/c² − α·v (Zheng et al. 2020) instead of IoU.
        eps: Numerical guard.

    Returns:
        (..., 1) tensor.
    """
    b1_x1, b1_y1, b1_x2, b1_y2 = box1.chunk(4, -1)
    b2_x1, b2_y1, b2_x2, b2_y2 = box2.chunk(4, -1)
    w1, h1 = b1_x2 - b1_x1, b1_y2 - b1_y1 + eps
    w2, h2 = b2_x2 - b2_x1, b2_y2 - b2_y1 + eps
    inter = (b1_x2.minimum(b2_x2) - b1_x1.maximum(b2_x1)).clamp_(0) * (
        b1_y2.minimum(b2_y2) - b1_y1.maximum(b2_y1)
    ).clamp_(0)
    union = w1 * h1 + w2 * h2 - inter + eps
    iou = inter / union
    if not ciou:
        return iou
    cw = b1_x2.maximum(b2_x2) - b1_x1.minimum(b2_x1)
    ch = b1_y2.maximum(b2_y2) - b1_y1.minimum(b2_y1)
    c2 = cw.pow(2) + ch.pow(2) + eps
    rho2 = ((b2_x1 + b2_x2 - b1_x1 - b1_x2).pow(2) + (b2_y1 + b2_y2 - b1_y1 - b1_y2).pow(2)) / 4
    v = (4 / math.pi**2) * ((w2 / h2).atan() - (w1 / h1).atan()).pow(2)
    with torch.no_grad():
        alpha = v / (v - iou + (1 + eps))
    return iou - (rho2 / c2 + v * alpha)


def make_anchors(
    shapes: list[tuple[int, int]],
    strides: list[float],
    offset: float = 0.5,
    *,
    device: torch.device | None = None,
) -> tuple[Tensor, Tensor]:
    """Anchor centres of every feature map cell.

    Args:
        shapes: (H_i, W_i) of each level.
        strides: Stride of each level in input pixels.
        offset: Cell-centre offset (0.5: anchor at the cell centre).
        device: Device of the returned tensors.

    Returns:
        ``(points, stride)``: (A, 2) anchor ``(x, y)`` in grid units of its level, and (A, 1)
        the stride of each anchor.
    """
    points, stride_t = [], []
    for (h, w), s in zip(shapes, strides, strict=True):
        sx = torch.arange(w, device=device, dtype=torch.float32) + offset
        sy = torch.arange(h, device=device, dtype=torch.float32) + offset
        yy, xx = torch.meshgrid(sy, sx, indexing="ij")
        points.append(torch.stack((xx, yy), -1).view(-1, 2))
        stride_t.append(torch.full((h * w, 1), float(s), device=device))
    return torch.cat(points), torch.cat(stride_t)


def dist2bbox(distance: Tensor, anchor_points: Tensor) -> Tensor:
    """(…, 4) ``l, t, r, b`` distances around anchors → (…, 4) xyxy."""
    lt, rb = distance.chunk(2, -1)
    return torch.cat((anchor_points - lt, anchor_points + rb), -1)


def bbox2dist(anchor_points: Tensor, bbox: Tensor, reg_max: float) -> Tensor:
    """(…, 4) xyxy → ``l, t, r, b`` distances clamped to ``[0, reg_max − 0.01]``."""
    x1y1, x2y2 = bbox.chunk(2, -1)
    return torch.cat((anchor_points - x1y1, x2y2 - anchor_points), -1).clamp_(0, reg_max - 0.01)


class Assignment(NamedTuple):
    """Targets for every anchor."""

    labels: Tensor  # (B, A) long: GT class (meaningful where fg)
    bboxes: Tensor  # (B, A, 4) xyxy of the assigned GT (pixels)
    scores: Tensor  # (B, A, nc) soft targets
    fg_mask: Tensor  # (B, A) bool: positive anchors
    gt_idx: Tensor  # (B, A) long: index of the assigned GT


class TaskAlignedAssigner:
    """Task-aligned assigner (Feng et al., TOOD, 2021) with YOLOv8's defaults.

    Args:
        num_classes: Number of classes.
        topk: Candidates per GT.
        alpha: Exponent of the classification score.
        beta: Exponent of the IoU.
        eps: Numerical guard.
    """

    def __init__(
        self,
        num_classes: int,
        *,
        topk: int = 10,
        alpha: float = 0.5,
        beta: float = 6.0,
        eps: float = 1e-9,
    ) -> None:
        self.nc = num_classes
        self.topk = topk
        self.alpha = alpha
        self.beta = beta
        self.eps = eps

    @torch.no_grad()
    def __call__(
        self,
        pd_scores: Tensor,
        pd_bboxes: Tensor,
        anc_points: Tensor,
        gt_labels: Tensor,
        gt_bboxes: Tensor,
        mask_gt: Tensor,
    ) -> Assignment:
        """Assign GT boxes to anchors.

        Args:
            pd_scores: (B, A, nc) predicted probabilities (after sigmoid).
            pd_bboxes: (B, A, 4) predicted xyxy boxes, pixels.
            anc_points: (A, 2) anchor centres, pixels.
            gt_labels: (B, M, 1) GT classes (padded).
            gt_bboxes: (B, M, 4) GT xyxy, pixels (padded).
            mask_gt: (B, M, 1) 1 for real GT rows, 0 for padding.
        """
        B, A, nc = pd_scores.shape
        M = gt_bboxes.shape[1]
        device = pd_scores.device
        if M == 0:
            return Assignment(
                torch.full((B, A), self.nc, dtype=torch.long, device=device),
                torch.zeros_like(pd_bboxes),
                torch.zeros_like(pd_scores),
                torch.zeros((B, A), dtype=torch.bool, device=device),
                torch.zeros((B, A), dtype=torch.long, device=device),
            )
        # anchors whose centre is strictly inside each GT: (B, M, A)
        lt, rb = gt_bboxes.view(-1, 1, 4).chunk(2, 2)
        deltas = torch.cat((anc_points[None] - lt, rb - anc_points[None]), dim=2)
        mask_in = deltas.amin(2).gt_(self.eps).view(B, M, A).to(pd_scores.dtype)
        mask = mask_in * mask_gt
        mask_b = mask.bool()
        # alignment metric
        overlaps = torch.zeros((B, M, A), dtype=pd_bboxes.dtype, device=device)
        bbox_scores = torch.zeros((B, M, A), dtype=pd_scores.dtype, device=device)
        ind_b = torch.arange(B, device=device).view(-1, 1).expand(-1, M)
        labels = gt_labels.long().squeeze(-1).clamp_(0, nc - 1)
        bbox_scores[mask_b] = pd_scores[ind_b, :, labels][mask_b]
        pd = pd_bboxes.unsqueeze(1).expand(-1, M, -1, -1)[mask_b]
        gt = gt_bboxes.unsqueeze(2).expand(-1, -1, A, -1)[mask_b]
        overlaps[mask_b] = bbox_iou(gt, pd, ciou=True).squeeze(-1).clamp_(0)
        align = bbox_scores.pow(self.alpha) * overlaps.pow(self.beta)
        # top-k anchors per GT
        k = min(self.topk, A)
        topk_idx = torch.topk(align, k, dim=-1).indices  # (B, M, k)
        topk_mask = torch.zeros_like(align).scatter_(-1, topk_idx, 1.0)
        mask_pos = topk_mask * mask
        # an anchor claimed by several GTs keeps the GT of highest overlap
        fg = mask_pos.sum(-2)
        if bool((fg > 1).any()):
            multi = (fg.unsqueeze(1) > 1).expand(-1, M, -1)
            best = overlaps.argmax(1)
            is_best = torch.zeros_like(mask_pos).scatter_(1, best.unsqueeze(1), 1.0)
            mask_pos = torch.where(multi, is_best, mask_pos)
            fg = mask_pos.sum(-2)
        gt_idx = mask_pos.argmax(-2)  # (B, A)
        fg_mask = fg > 0
        # targets
        flat_idx = gt_idx + torch.arange(B, device=device)[:, None] * M
        t_labels = gt_labels.long().flatten()[flat_idx].clamp_(0, nc - 1)
        t_bboxes = gt_bboxes.view(-1, 4)[flat_idx]
        t_scores = torch.nn.functional.one_hot(t_labels, nc).to(pd_scores.dtype)
        t_scores = t_scores * fg_mask[..., None]
        # normalise by the alignment metric
        align = align * mask_pos
        pos_align = align.amax(dim=-1, keepdim=True)
        pos_overlap = (overlaps * mask_pos).amax(dim=-1, keepdim=True)
        norm = (align * pos_overlap / (pos_align + self.eps)).amax(-2).unsqueeze(-1)
        return Assignment(t_labels, t_bboxes, t_scores * norm, fg_mask, gt_idx)
