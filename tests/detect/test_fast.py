"""The fast CPU inference path (``spotlight.detect._fast``), the default of a fused ``YoloDetector``."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
import torch

from spotlight.detect import YoloDetector
from spotlight.detect._fast import FastRunner, _ConvAct, build_fast_model, fast_path_available
from spotlight.errors import InvalidInputError

pytestmark = pytest.mark.skipif(not fast_path_available(), reason="no oneDNN fused convolution")


def _tiny(seed: int = 0, *, fast: bool = True) -> YoloDetector:
    base = YoloDetector.from_config(
        scale=None, nc=2, depth=0.33, width=0.0625, max_channels=256, seed=seed
    )
    return YoloDetector(base.model.fuse(), base.names, fast=fast)


def _x(h: int, w: int, b: int = 1, seed: int = 0) -> torch.Tensor:
    return torch.rand(b, 3, h, w, generator=torch.Generator().manual_seed(seed))


@pytest.mark.parametrize("shape", [(96, 160, 1), (64, 64, 2)], ids=["rect", "b2"])
def test_fast_path_equals_plain_eager_and_traced(shape: tuple[int, int, int]) -> None:
    fast, plain = _tiny(), _tiny(fast=False)
    h, w, b = shape
    x = _x(h, w, b)
    ref = plain.forward_raw(x)
    outs = [fast.forward_raw(x) for _ in range(4)]  # eager, traced at the 2nd, then frozen
    runner = fast._runner
    assert runner is not None and (b, 3, h, w) in runner._frozen
    for out in outs:
        assert out.shape == ref.shape
        assert float((out - ref).abs().max()) < 1e-3
    assert plain._runner is None


def test_fast_path_matches_fixture_raw(detector: YoloDetector, ultralytics_fixtures: Path) -> None:
    x = torch.from_numpy(np.load(ultralytics_fixtures / "input_640.npy"))
    ref = np.load(ultralytics_fixtures / "raw_640.npy")
    for _ in range(3):  # eager fast copy, then the traced + frozen graph
        assert np.abs(detector.forward_raw(x).numpy() - ref).max() < 1e-3
    assert detector._runner is not None


def test_fast_path_follows_weight_changes() -> None:
    det = _tiny()
    x = _x(64, 64)
    before = det.forward_raw(x)
    det.forward_raw(x)  # traced
    with torch.no_grad():
        seq = det.model.head.cv3[0]
        assert isinstance(seq, torch.nn.Sequential)
        last = seq[-1]
        assert isinstance(last, torch.nn.Conv2d) and last.bias is not None
        last.bias.add_(10.0)  # in place: the copy must be rebuilt
    after = det.forward_raw(x)
    plain = YoloDetector(det.model, det.names, fast=False).forward_raw(x)
    assert float((after - plain).abs().max()) < 1e-3
    assert float((after - before).abs().max()) > 0.01


def test_unfused_and_training_models_use_plain_network() -> None:
    base = YoloDetector.from_config(
        scale=None, nc=1, depth=0.33, width=0.0625, max_channels=256, seed=1
    )
    x = _x(64, 64)
    base.forward_raw(x)
    assert base._runner is None  # not fused
    assert build_fast_model(base.model) is None


def test_trace_failure_falls_back_to_eager(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    det, plain = _tiny(), _tiny(fast=False)
    x = _x(64, 96)

    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("no tracing today")

    monkeypatch.setattr(torch.jit, "trace", broken)
    with caplog.at_level(logging.WARNING, logger="spotlight.detect._fast"):
        outs = [det.forward_raw(x) for _ in range(3)]
    assert "no tracing today" in caplog.text
    runner = det._runner
    assert runner is not None and not runner._frozen and (1, 3, 64, 96) in runner._no_trace
    ref = plain.forward_raw(x)
    for out in outs:
        assert float((out - ref).abs().max()) < 1e-3


def test_frozen_shapes_get_their_own_packing_and_the_eager_copy_keeps_its_own() -> None:
    plain = _tiny(fast=False)
    fast = build_fast_model(_tiny().model)
    assert fast is not None
    convs = [m for m in fast.modules() if isinstance(m, _ConvAct)]
    generic = [m.weight for m in convs]
    runner = FastRunner(fast, trace_after=1)
    shapes = [(64, 96), (96, 160)]
    for h, w in shapes:
        runner(_x(h, w))  # traced and frozen with weights packed for this shape
    assert all(m.weight is g for m, g in zip(convs, generic, strict=True))
    assert set(runner._frozen) == {(1, 3, h, w) for h, w in shapes}
    for h, w in shapes:
        x = _x(h, w, seed=h + w)
        assert float((runner(x) - plain.forward_raw(x)).abs().max()) < 1e-3
    x = _x(64, 64)
    with torch.inference_mode():  # the eager copy, on a shape none of the packings was made for
        assert float((fast(x) - plain.forward_raw(x)).abs().max()) < 1e-3


def test_runner_cache_is_bounded() -> None:
    det = _tiny()
    fast = build_fast_model(det.model)
    assert fast is not None
    runner = FastRunner(fast, trace_after=1, cache_size=1)
    for w in (64, 96):
        runner(_x(64, w))
    assert list(runner._frozen) == [(1, 3, 64, 96)]


def test_fast_argument_must_be_bool() -> None:
    det = _tiny()
    with pytest.raises(InvalidInputError) as err:
        YoloDetector(det.model, det.names, fast="yes")  # type: ignore[arg-type]
    assert err.value.argument == "fast"


def test_detector_with_frozen_graphs_pickles_and_copies() -> None:
    import copy
    import pickle

    det = _tiny()
    x = _x(64, 64)
    for _ in range(2):
        ref = det.forward_raw(x)
    assert det._runner is not None and det._runner._frozen
    for other in (pickle.loads(pickle.dumps(det)), copy.deepcopy(det)):
        assert other._runner is None
        assert float((other.forward_raw(x) - ref).abs().max()) < 1e-3
