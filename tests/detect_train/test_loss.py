from __future__ import annotations

import math

import pytest
import torch

from spotlight.detect.train._assigner import TaskAlignedAssigner, bbox_iou
from spotlight.detect.train._loss import DetectionLoss, dfl_loss


def test_iou_and_ciou_known_values() -> None:
    a = torch.tensor([[0.0, 0, 10, 10]])
    assert float(bbox_iou(a, a)) == pytest.approx(1.0, abs=1e-6)
    assert float(bbox_iou(a, a, ciou=True)) == pytest.approx(1.0, abs=1e-6)
    b = torch.tensor([[5.0, 0, 15, 10]])
    assert float(bbox_iou(a, b)) == pytest.approx(50 / 150, abs=1e-5)
    # CIoU: same shape → v = 0; centre distance 5, enclosing diagonal² = 15² + 10²
    assert float(bbox_iou(a, b, ciou=True)) == pytest.approx(50 / 150 - 25 / 325, abs=1e-5)
    far = torch.tensor([[100.0, 100, 110, 110]])
    assert float(bbox_iou(a, far, ciou=True)) < 0


def test_dfl_minimum_at_the_target() -> None:
    target = torch.tensor([[3.3, 0.0, 7.5, 14.2]])
    bins = torch.arange(16.0)
    # logits that put the mass on the two neighbouring bins with the right weights
    logits = torch.full((1, 4, 16), -30.0)
    for j, t in enumerate(target[0].tolist()):
        lo = math.floor(t)
        logits[0, j, lo] = math.log(max(lo + 1 - t, 1e-9))
        if lo + 1 < 16:
            logits[0, j, lo + 1] = math.log(max(t - lo, 1e-9))
    best = float(dfl_loss(logits, target))
    worse = float(dfl_loss(torch.zeros(1, 4, 16), target))
    assert best < worse
    exp = (logits.softmax(-1) * bins).sum(-1)
    torch.testing.assert_close(exp, target, atol=1e-3, rtol=0)


def _setup(nc: int = 1) -> tuple[torch.Tensor, torch.Tensor]:
    # 4x4 grid at stride 8 → 16 anchors at (4, 4), (12, 4), …
    xs = torch.arange(4) * 8 + 4.0
    yy, xx = torch.meshgrid(xs, xs, indexing="ij")
    anchors = torch.stack([xx, yy], -1).view(-1, 2)
    return anchors, torch.full((1, 16, nc), 0.5)


def test_assigner_topk_inside_gt() -> None:
    anchors, scores = _setup()
    gt = torch.tensor([[[0.0, 0, 16, 16]]])  # contains anchors (4,4),(12,4),(4,12),(12,12)
    pd = torch.cat([anchors - 4, anchors + 4], -1)[None]  # perfect 8x8 predicted boxes
    a = TaskAlignedAssigner(1, topk=3)(
        scores, pd, anchors, torch.zeros(1, 1, 1), gt, torch.ones(1, 1, 1)
    )
    fg = a.fg_mask[0]
    assert int(fg.sum()) == 3
    inside = {0, 1, 4, 5}
    assert set(torch.nonzero(fg).flatten().tolist()) <= inside
    assert float(a.scores.max()) == pytest.approx(float(a.scores[0][fg].max()))
    assert torch.all(a.scores[0][~fg] == 0)
    # normalised: the best positive gets the max IoU of the GT's positives
    assert 0 < float(a.scores.max()) <= 1


def test_assigner_resolves_shared_anchor_by_iou() -> None:
    anchors, scores = _setup()
    gts = torch.tensor([[[0.0, 0, 16, 16], [0.0, 0, 9, 9]]])
    pd = torch.cat([anchors - 4, anchors + 4], -1)[None]
    a = TaskAlignedAssigner(1, topk=4)(
        scores, pd, anchors, torch.zeros(1, 2, 1), gts, torch.ones(1, 2, 1)
    )
    # anchor 0 (centre 4,4) lies in both; its 8x8 prediction overlaps the 9x9 GT best
    assert bool(a.fg_mask[0, 0])
    assert int(a.gt_idx[0, 0]) == 1


def test_assigner_no_gt() -> None:
    anchors, scores = _setup()
    pd = torch.cat([anchors - 4, anchors + 4], -1)[None]
    a = TaskAlignedAssigner(1)(
        scores, pd, anchors, torch.zeros(1, 0, 1), torch.zeros(1, 0, 4), torch.zeros(1, 0, 1)
    )
    assert not bool(a.fg_mask.any())


def test_loss_decreases_when_fitting_one_box() -> None:
    torch.manual_seed(0)
    nc, reg = 1, 16
    feats = [
        torch.zeros(1, 4 * reg + nc, 8 // s * 8, 8 // s * 8, requires_grad=True) for s in (1, 2, 4)
    ]
    crit = DetectionLoss(nc, [8, 16, 32])
    targets = torch.tensor([[0, 0, 12.0, 10.0, 40.0, 44.0]])
    opt = torch.optim.Adam(feats, lr=0.1)
    first = None
    for _ in range(40):
        loss, items = crit(feats, targets)
        first = first if first is not None else float(loss.detach())
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(loss.detach()) < 0.5 * first
    assert items.box >= 0
    assert items.dfl >= 0
    assert items.cls >= 0


def test_loss_without_targets_is_classification_only() -> None:
    feats = [torch.zeros(2, 65, 8, 8), torch.zeros(2, 65, 4, 4), torch.zeros(2, 65, 2, 2)]
    loss, items = DetectionLoss(1, [8, 16, 32])(feats, torch.zeros(0, 6))
    assert items.box == 0.0
    assert items.dfl == 0.0
    assert float(loss) > 0
