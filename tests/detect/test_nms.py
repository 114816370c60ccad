from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from spotlight.detect._nms import box_iou, nms, non_max_suppression

from .conftest import match_one_to_one


def _greedy_reference(
    boxes: torch.Tensor, scores: torch.Tensor, thr: float, classes=None
) -> list[int]:  # type: ignore[no-untyped-def]
    sc = scores.numpy()
    order = sorted(range(len(sc)), key=lambda i: (-float(sc[i]), i))
    over = (box_iou(boxes, boxes) > thr).numpy()
    if classes is not None:
        c = classes.numpy()
        over &= c[:, None] == c[None, :]
    keep: list[int] = []
    for i in order:
        if not over[keep, i].any():
            keep.append(i)
    return keep


def _random_boxes(rng: np.random.Generator, n: int, spread: float = 200.0) -> torch.Tensor:
    xy = rng.uniform(0, spread, (n, 2))
    wh = rng.uniform(1, 80, (n, 2))
    return torch.tensor(np.hstack([xy, xy + wh]), dtype=torch.float32)


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(0, 400),
    seed=st.integers(0, 10_000),
    thr=st.sampled_from([0.0, 0.3, 0.5, 0.7, 0.95]),
    n_cls=st.sampled_from([0, 1, 3]),
    block=st.sampled_from([1, 7, 64, 512]),
)
def test_nms_equals_sequential_greedy(
    n: int, seed: int, thr: float, n_cls: int, block: int
) -> None:
    rng = np.random.default_rng(seed)
    boxes = _random_boxes(rng, n)
    scores = torch.tensor(
        rng.choice([0.1, 0.2, 0.5, 0.9], n) if seed % 2 else rng.random(n), dtype=torch.float32
    )
    classes = torch.tensor(rng.integers(0, n_cls, n)) if n_cls else None
    ref = _greedy_reference(boxes, scores, thr, classes)
    got = nms(boxes, scores, thr, classes=classes, block=block).tolist()
    assert got == ref
    k = min(5, len(ref))
    assert nms(boxes, scores, thr, classes=classes, max_keep=k, block=block).tolist() == ref[:k]


def test_nms_empty() -> None:
    out = nms(torch.zeros(0, 4), torch.zeros(0), 0.5)
    assert out.shape == (0,)
    assert out.dtype == torch.long


def test_fixture_nms_matches_ultralytics(ultralytics_fixtures: Path) -> None:
    raw = torch.from_numpy(np.load(ultralytics_fixtures / "raw_640.npy"))
    ref = json.loads((ultralytics_fixtures / "boxes_640.json").read_text())
    (res,) = non_max_suppression(raw, 0.001, 0.7, max_det=300)
    assert res.det.shape == (300, 6)
    assert set(res.anchor_index.tolist()) == set(ref["anchor_index"])
    n = match_one_to_one(
        res.det[:, :4].numpy(),
        res.det[:, 4].numpy(),
        res.det[:, 5].numpy(),
        np.array(ref["xyxy"]),
        np.array(ref["conf"]),
        np.array(ref["cls"]),
    )
    assert n == 300
    # descending confidence
    assert torch.all(res.det[1:, 4] <= res.det[:-1, 4])
    # the raw input is not modified
    assert np.array_equal(raw.numpy(), np.load(ultralytics_fixtures / "raw_640.npy"))


def _fake_prediction(rng: np.random.Generator, n: int, nc: int) -> torch.Tensor:
    xy = rng.uniform(50, 500, (n, 2))
    wh = rng.uniform(10, 120, (n, 2))
    scores = rng.random((n, nc)) ** 3
    return torch.tensor(np.hstack([xy, wh, scores]).T[None], dtype=torch.float32)


def test_nms_options(rng: np.random.Generator) -> None:
    pred = _fake_prediction(rng, 500, 3)
    (base,) = non_max_suppression(pred, 0.1, 0.5, max_det=1000)
    assert len(base.det) < 500
    (agn,) = non_max_suppression(pred, 0.1, 0.5, agnostic=True, max_det=1000)
    assert len(agn.det) < len(base.det)
    (only2,) = non_max_suppression(pred, 0.1, 0.5, classes=[2], max_det=1000)
    assert set(only2.det[:, 5].tolist()) == {2.0}
    # classes filters after the best-class choice (ultralytics): a subset of the base result
    assert len(only2.det) == int((base.det[:, 5] == 2).sum())
    (ml,) = non_max_suppression(pred, 0.1, 0.5, multi_label=True, max_det=1000)
    assert len(ml.det) >= len(base.det)
    (top,) = non_max_suppression(pred, 0.1, 0.5, max_det=7)
    assert torch.equal(top.det, base.det[:7])
    (none,) = non_max_suppression(pred, 1.0, 0.5)
    assert none.det.shape == (0, 6)
    # top-k cap before NMS keeps the best candidates
    (capped,) = non_max_suppression(pred, 0.0, 0.5, max_nms=50)
    assert len(capped.det) <= 50
    assert float(capped.det[0, 4]) == pytest.approx(float(pred[0, 4:].max()))


def test_nms_batch(rng: np.random.Generator) -> None:
    pred = torch.cat([_fake_prediction(rng, 300, 2), _fake_prediction(rng, 300, 2)])
    out = non_max_suppression(pred, 0.2, 0.6)
    assert len(out) == 2
    for b in range(2):
        (single,) = non_max_suppression(pred[b : b + 1], 0.2, 0.6)
        assert torch.equal(out[b].det, single.det)
