"""The YOLOv8 detection loss: BCE classification, CIoU box regression and distribution focal loss.

Written from the published method (YOLOv8 = TOOD task-aligned assignment + DFL from Generalised
Focal Loss, Li et al. 2020 + CIoU, Zheng et al. 2020); the default gains are YOLOv8's
(box 7.5, cls 0.5, dfl 1.5).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor
from torch.nn import functional

from spotlight.detect.train._assigner import (
    TaskAlignedAssigner,
    bbox2dist,
    bbox_iou,
    dist2bbox,
    make_anchors,
)

__all__ = ["DetectionLoss", "LossItems", "dfl_loss"]


class LossItems(NamedTuple):
    """The three weighted loss components (detached floats)."""

    box: float
    cls: float
    dfl: float


def dfl_loss(pred_dist: Tensor, target: Tensor) -> Tensor:
    """Distribution focal loss.

    The continuous target distance ``y`` between bins ``⌊y⌋`` and ``⌊y⌋+1`` is learnt as the
    two-bin distribution with weights ``(⌊y⌋+1−y, y−⌊y⌋)``: cross-entropy of each bin, weighted.

    Args:
        pred_dist: (N, 4, reg_max) logits over the bins ``0 … reg_max−1``.
        target: (N, 4) distances in grid units, in ``[0, reg_max−1)``.

    Returns:
        (N, 1) loss averaged over the four sides.
    """
    n, _, reg_max = pred_dist.shape
    tl = target.long()
    tr = tl + 1
    wl = tr.to(target.dtype) - target
    wr = 1 - wl
    logits = pred_dist.reshape(-1, reg_max)
    ce_l = functional.cross_entropy(logits, tl.view(-1), reduction="none").view(n, 4)
    ce_r = functional.cross_entropy(
        logits, tr.view(-1).clamp_(max=reg_max - 1), reduction="none"
    ).view(n, 4)
    return (ce_l * wl + ce_r * wr).mean(-1, keepdim=True)


class DetectionLoss:
    """YOLOv8 loss over the raw training-mode head maps.

    Args:
        nc: Number of classes.
        strides: Stride of each head level (e.g. ``(8, 16, 32)``).
        reg_max: DFL bins per side.
        box: Gain of the CIoU term.
        cls: Gain of the BCE term.
        dfl: Gain of the DFL term.
        topk: Assigner candidates per GT.
    """

    def __init__(
        self,
        nc: int,
        strides: tuple[float, ...] | list[float],
        *,
        reg_max: int = 16,
        box: float = 7.5,
        cls: float = 0.5,
        dfl: float = 1.5,
        topk: int = 10,
    ) -> None:
        self.nc = nc
        self.strides = [float(s) for s in strides]
        self.reg_max = reg_max
        self.no = 4 * reg_max + nc
        self.gains = (box, cls, dfl)
        self.assigner = TaskAlignedAssigner(nc, topk=topk, alpha=0.5, beta=6.0)
        self._proj: Tensor | None = None

    def _decode(self, anchor_points: Tensor, pred_dist: Tensor) -> Tensor:
        b, a, _ = pred_dist.shape
        if self._proj is None or self._proj.device != pred_dist.device:
            self._proj = torch.arange(self.reg_max, dtype=torch.float32, device=pred_dist.device)
        dist = (
            pred_dist.view(b, a, 4, self.reg_max).softmax(3).matmul(self._proj.to(pred_dist.dtype))
        )
        return dist2bbox(dist, anchor_points)

    def __call__(
        self, feats: list[Tensor], targets: Tensor, imgsz: tuple[int, int] | None = None
    ) -> tuple[Tensor, LossItems]:
        """Compute the loss.

        Args:
            feats: Training-mode head output: one (B, 4·reg_max + nc, H_i, W_i) map per level.
            targets: (T, 6) rows ``batch_index, class, x1, y1, x2, y2`` in input pixels.
            imgsz: Unused; kept for call compatibility.

        Returns:
            ``(loss, items)``: the scalar loss to back-propagate (sum of the weighted components,
            times the batch size, as YOLOv8 does) and the three weighted components.
        """
        del imgsz
        B = feats[0].shape[0]
        device = feats[0].device
        flat = torch.cat([f.view(B, self.no, -1) for f in feats], 2)
        pred_distri, pred_scores = torch.split(flat, [4 * self.reg_max, self.nc], 1)
        pred_scores = pred_scores.permute(0, 2, 1).contiguous()
        pred_distri = pred_distri.permute(0, 2, 1).contiguous()
        dtype = pred_scores.dtype
        anchor_points, stride_t = make_anchors(
            [(int(f.shape[2]), int(f.shape[3])) for f in feats], self.strides, device=device
        )
        # targets → (B, M, 5) padded
        if targets.shape[0] == 0:
            gt = torch.zeros(B, 0, 5, device=device)
        else:
            bi = targets[:, 0].long()
            counts = torch.bincount(bi, minlength=B)
            M = int(counts.max())
            gt = torch.zeros(B, M, 5, device=device)
            for b in range(B):
                rows = targets[bi == b, 1:]
                if rows.shape[0]:
                    gt[b, : rows.shape[0]] = rows
        gt_labels, gt_bboxes = torch.split(gt, [1, 4], 2)
        mask_gt = gt_bboxes.sum(2, keepdim=True).gt_(0.0)
        pred_bboxes = self._decode(anchor_points, pred_distri)  # grid units
        assign = self.assigner(
            pred_scores.detach().sigmoid(),
            (pred_bboxes.detach() * stride_t).to(gt_bboxes.dtype),
            anchor_points * stride_t,
            gt_labels,
            gt_bboxes,
            mask_gt,
        )
        t_scores = assign.scores
        t_sum = max(float(t_scores.sum()), 1.0)
        loss_cls = (
            functional.binary_cross_entropy_with_logits(
                pred_scores, t_scores.to(dtype), reduction="sum"
            )
            / t_sum
        )
        loss_box = torch.zeros((), device=device)
        loss_dfl = torch.zeros((), device=device)
        fg = assign.fg_mask
        if bool(fg.any()):
            t_boxes = assign.bboxes / stride_t
            weight = t_scores.sum(-1)[fg].unsqueeze(-1)
            iou = bbox_iou(pred_bboxes[fg], t_boxes[fg], ciou=True)
            loss_box = ((1.0 - iou) * weight).sum() / t_sum
            t_ltrb = bbox2dist(anchor_points, t_boxes, self.reg_max - 1)
            loss_dfl = (
                dfl_loss(pred_distri[fg].view(-1, 4, self.reg_max), t_ltrb[fg]) * weight
            ).sum() / t_sum
        gb, gc, gd = self.gains
        lb, lc, ld = loss_box * gb, loss_cls * gc, loss_dfl * gd
        total = (lb + lc + ld) * B
        return total, LossItems(float(lb.detach()), float(lc.detach()), float(ld.detach()))
