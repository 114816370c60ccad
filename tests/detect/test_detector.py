from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from spotlight.detect import YoloDetector
from spotlight.errors import InvalidInputError
from spotlight.types import Detection

from .conftest import match_one_to_one, read_rgb


def _arrays(dets: list[Detection]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    xyxy = np.array([d.bbox.xyxy() for d in dets]).reshape(-1, 4)
    return xyxy, np.array([d.score for d in dets]), np.array([d.class_id for d in dets])


@pytest.mark.parametrize("case", [0, 1], ids=["480x640", "500x333"])
def test_detect_matches_ultralytics_predict(
    case: int,
    detector: YoloDetector,
    letterbox_cases: list[dict[str, Any]],
    ultralytics_fixtures: Path,
) -> None:
    c = letterbox_cases[case]
    rgb = read_rgb(ultralytics_fixtures / c["image"])
    dets = detector.detect(rgb, conf=0.001, imgsz=c["imgsz"])
    ref = c["results"]
    ref_xyxy = np.array(ref["xyxy"])
    valid = (ref_xyxy[:, 2] > ref_xyxy[:, 0]) & (ref_xyxy[:, 3] > ref_xyxy[:, 1])
    assert len(dets) == int(valid.sum()) == 300
    got = _arrays(dets)
    n = match_one_to_one(*got, ref_xyxy, np.array(ref["conf"]), np.array(ref["cls"]))
    assert n == len(dets)
    assert all(d.label == "light_switch" for d in dets)
    h, w = rgb.shape[:2]
    assert got[0][:, [0, 2]].max() <= w
    assert got[0][:, [1, 3]].max() <= h
    assert got[0].min() >= 0


def test_raw_inside_predict_matches(
    detector: YoloDetector, letterbox_cases: list[dict[str, Any]], ultralytics_fixtures: Path
) -> None:
    from spotlight.detect._preprocess import letterbox, to_input_tensor

    for c in letterbox_cases:
        rgb = read_rgb(ultralytics_fixtures / c["image"])
        lb, _ = letterbox(rgb, 640)
        raw = detector.forward_raw(to_input_tensor([lb])).numpy()
        ref = np.load(ultralytics_fixtures / c["raw"])
        assert raw.shape == ref.shape
        assert np.abs(raw - ref).max() < 1e-3


def test_detect_at_default_conf_is_empty_for_fixture(
    detector: YoloDetector, ultralytics_fixtures: Path
) -> None:
    # the fixture weights are near-random: max score ~0.013, so nothing passes 0.25
    rgb = read_rgb(ultralytics_fixtures / "image_480x640.png")
    assert detector.detect(rgb) == []
    dets = detector.detect(rgb, conf=0.0131)
    assert 0 < len(dets) < 10
    assert all(d.score > 0.0131 for d in dets)


def test_detect_batch_equals_single(detector: YoloDetector, ultralytics_fixtures: Path) -> None:
    a = read_rgb(ultralytics_fixtures / "image_480x640.png")
    b = read_rgb(ultralytics_fixtures / "image_500x333.png")
    kw = {"conf": 0.005, "max_det": 20, "imgsz": 256}
    batch = detector.detect_batch([a, b, a], **kw)
    assert len(batch) == 3
    # the same up to float rounding of a batched convolution
    singles = [detector.detect(img, **kw) for img in (a, b)]
    for got, single in zip(batch, (singles[0], singles[1], singles[0]), strict=True):
        assert len(got) == len(single) > 0
        n = match_one_to_one(*_arrays(got), *_arrays(single), min_iou=0.9999, max_dconf=1e-6)
        assert n == len(got)
    assert batch[1] == singles[1]  # alone in its shape group: bit-identical
    assert detector.detect_batch([]) == []


def test_square_letterbox_option(detector: YoloDetector, ultralytics_fixtures: Path) -> None:
    b = read_rgb(ultralytics_fixtures / "image_500x333.png")
    rect = detector.detect(b, conf=0.005, max_det=5, imgsz=320)
    square = detector.detect(b, conf=0.005, max_det=5, imgsz=320, rect=False)
    assert len(rect) == len(square) == 5
    # same image content, different padding: close but not identical results
    assert abs(rect[0].score - square[0].score) < 2e-3


def test_gray_and_rgba_are_converted(detector: YoloDetector, rng: np.random.Generator) -> None:
    gray = rng.integers(0, 256, (96, 128), dtype=np.uint8)
    rgb = np.repeat(gray[:, :, None], 3, axis=2)
    rgba = np.concatenate([rgb, np.full((96, 128, 1), 255, np.uint8)], axis=2)
    ref = detector.detect(rgb, conf=0.005, imgsz=128)
    assert len(ref) > 0
    assert detector.detect(gray, conf=0.005, imgsz=128) == ref
    assert detector.detect(rgba, conf=0.005, imgsz=128) == ref


def test_classes_filter(detector: YoloDetector, ultralytics_fixtures: Path) -> None:
    rgb = read_rgb(ultralytics_fixtures / "image_480x640.png")
    assert len(detector.detect(rgb, conf=0.005, imgsz=256, classes=[0])) > 0


@pytest.mark.parametrize(
    ("image", "kwargs", "arg"),
    [
        (np.zeros((64, 64, 3), np.float32), {}, "images[0]"),
        (np.zeros((64, 64, 2), np.uint8), {}, "images[0]"),
        (np.zeros((0, 64, 3), np.uint8), {}, "images[0]"),
        ("not an image", {}, "images[0]"),
        (np.zeros((64, 64, 3), np.uint8), {"conf": 1.5}, "conf"),
        (np.zeros((64, 64, 3), np.uint8), {"conf": -0.1}, "conf"),
        (np.zeros((64, 64, 3), np.uint8), {"iou": 2.0}, "iou"),
        (np.zeros((64, 64, 3), np.uint8), {"iou": float("nan")}, "iou"),
        (np.zeros((64, 64, 3), np.uint8), {"imgsz": 0}, "imgsz"),
        (np.zeros((64, 64, 3), np.uint8), {"max_det": 0}, "max_det"),
        (np.zeros((64, 64, 3), np.uint8), {"classes": [1]}, "classes"),
        (np.zeros((64, 64, 3), np.uint8), {"classes": [-1]}, "classes"),
        (np.zeros((64, 64, 3), np.uint8), {"agnostic": "yes"}, "agnostic"),
    ],
    ids=[
        "float-image", "2-channels", "empty", "string", "conf>1", "conf<0", "iou>1", "iou-nan",
        "imgsz0", "max_det0", "class-out-of-range", "negative-class", "agnostic-str",
    ],
)  # fmt: skip
def test_bad_inputs(detector: YoloDetector, image: Any, kwargs: dict, arg: str) -> None:
    with pytest.raises(InvalidInputError) as err:
        detector.detect(image, **kwargs)
    assert err.value.argument == arg


def test_batch_not_a_sequence(detector: YoloDetector) -> None:
    with pytest.raises(InvalidInputError) as err:
        detector.detect_batch(np.zeros((64, 64, 3), np.uint8))
    assert err.value.argument == "images"


@pytest.mark.parametrize(
    "x",
    [
        np.zeros((1, 3, 64, 64), np.float32),
        torch.zeros(3, 64, 64),
        torch.zeros(1, 1, 64, 64),
        torch.zeros(1, 3, 64, 64, dtype=torch.uint8),
        torch.zeros(1, 3, 60, 64),
    ],
    ids=["numpy", "3d", "1-channel", "uint8", "not-multiple-of-32"],
)
def test_forward_raw_bad_inputs(detector: YoloDetector, x: Any) -> None:
    with pytest.raises(InvalidInputError) as err:
        detector.forward_raw(x)
    assert err.value.argument == "x"


def test_imgsz_rounded_up(detector: YoloDetector, rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (100, 100, 3), dtype=np.uint8)
    got = detector.detect(img, imgsz=100, conf=0.005)
    assert got
    assert got == detector.detect(img, imgsz=128, conf=0.005)


def test_from_config_for_training() -> None:
    det = YoloDetector.from_config(scale="s", nc=2, names=["a", "b"], seed=3)
    again = YoloDetector.from_config(scale="s", nc=2, names=["a", "b"], seed=3)
    assert det.names == ["a", "b"]
    assert not det.model.fused
    assert torch.equal(det.model.model[0].conv.weight, again.model.model[0].conv.weight)
    with pytest.raises(InvalidInputError) as err:
        YoloDetector.from_config(scale="n", nc=2, names=["only-one"])
    assert err.value.argument == "names"
    assert "scale=s" in repr(det)
