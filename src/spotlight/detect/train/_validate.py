"""Validation during training: batched letterboxed inference, NMS, COCO metrics."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor, nn

from spotlight._progress import progress_iter
from spotlight.detect.metrics import DetectionMetrics, evaluate_detections
from spotlight.detect.train._data import BatchSource
from spotlight.types import BBox, Detection

__all__ = ["nms_xyxy", "predict_batch", "validate_model"]


def nms_xyxy(boxes: Tensor, scores: Tensor, iou: float) -> Tensor:
    """Greedy NMS; returns kept indices in descending-score order.

    Args:
        boxes: (N, 4) xyxy.
        scores: (N,).
        iou: Suppress boxes overlapping a kept one by more than this IoU.
    """
    if boxes.shape[0] == 0:
        return torch.zeros(0, dtype=torch.long)
    order = scores.argsort(descending=True)
    b = boxes[order]
    area = (b[:, 2] - b[:, 0]).clamp(0) * (b[:, 3] - b[:, 1]).clamp(0)
    lt = torch.maximum(b[:, None, :2], b[None, :, :2])
    rb = torch.minimum(b[:, None, 2:], b[None, :, 2:])
    wh = (rb - lt).clamp(0)
    inter = wh[..., 0] * wh[..., 1]
    ious = (inter / (area[:, None] + area[None, :] - inter + 1e-9)).numpy()
    n = b.shape[0]
    removed = np.zeros(n, dtype=bool)
    keep = []
    for i in range(n):
        if removed[i]:
            continue
        keep.append(i)
        removed |= ious[i] > iou
    return order[torch.as_tensor(keep, dtype=torch.long)]


def predict_batch(
    raw: Tensor,
    *,
    conf: float = 0.001,
    iou: float = 0.7,
    max_det: int = 300,
    max_nms: int = 3000,
) -> list[tuple[Tensor, Tensor, Tensor]]:
    """Decoded eval output (B, 4 + nc, N) → per image ``(xyxy (K, 4), scores (K,), classes (K,))``.

    Multi-class: one box per anchor (its best class), class-aware NMS via coordinate offsets.
    """
    out = []
    nc = raw.shape[1] - 4
    for x in raw:
        box, cls = x[:4].T, x[4:].T  # (N, 4) cxcywh, (N, nc)
        score, label = cls.max(1)
        m = score > conf
        box, score, label = box[m], score[m], label[m]
        if score.numel() > max_nms:
            top = score.topk(max_nms).indices
            box, score, label = box[top], score[top], label[top]
        xyxy = torch.cat((box[:, :2] - box[:, 2:] / 2, box[:, :2] + box[:, 2:] / 2), 1)
        off = label[:, None].float() * 7680.0 if nc > 1 else 0.0
        k = nms_xyxy(xyxy + off, score, iou)[:max_det]
        out.append((xyxy[k], score[k], label[k]))
    return out


@torch.no_grad()
def validate_model(
    model: nn.Module,
    source: BatchSource,
    names: Sequence[str],
    *,
    batch: int = 16,
    conf: float = 0.001,
    iou: float = 0.7,
    report_conf: float = 0.25,
    progress: bool = False,
) -> DetectionMetrics:
    """Metrics of ``model`` (switched to eval mode and back) on every image of ``source``."""
    was_training = model.training
    model.eval()
    gt: dict[str, list[tuple[int, BBox]]] = {}
    preds: dict[str, list[Detection]] = {}
    starts = list(range(0, len(source), batch))
    try:
        for s0 in progress_iter(starts, desc="val", progress=progress):
            idx = list(range(s0, min(s0 + batch, len(source))))
            items = [source.val_item(i) for i in idx]
            x = torch.from_numpy(np.stack([it[0] for it in items])).permute(0, 3, 1, 2)
            raw = model(x.float().div_(255.0).contiguous())
            if isinstance(raw, (list, tuple)):
                raw = raw[0]
            for i, (_, ratio, pad), (bx, sc, lb) in zip(
                idx, items, predict_batch(raw, conf=conf, iou=iou), strict=True
            ):
                smp = source.samples[i]
                key = f"{i}:{smp.image}"
                gt[key] = smp.bboxes()
                b = bx.numpy().astype(np.float64)
                b[:, [0, 2]] = ((b[:, [0, 2]] - pad[0]) / ratio).clip(0, smp.width)
                b[:, [1, 3]] = ((b[:, [1, 3]] - pad[1]) / ratio).clip(0, smp.height)
                dets = []
                for bb, s, c in zip(b, sc.tolist(), lb.tolist(), strict=True):
                    if bb[2] > bb[0] and bb[3] > bb[1]:
                        dets.append(
                            Detection(
                                BBox(*(float(v) for v in bb)),
                                min(max(float(s), 0.0), 1.0),
                                int(c),
                                names[int(c)] if int(c) < len(names) else str(c),
                            )
                        )
                preds[key] = dets
    finally:
        model.train(was_training)
    return evaluate_detections(gt, preds, conf=report_conf, names=list(names))
