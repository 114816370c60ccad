from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from spotlight.detect._preprocess import letterbox, scale_boxes, to_input_tensor

from .conftest import read_rgb


@pytest.mark.parametrize("case", [0, 1], ids=["480x640", "500x333"])
def test_letterbox_matches_ultralytics(
    case: int, letterbox_cases: list[dict[str, Any]], ultralytics_fixtures: Path
) -> None:
    c = letterbox_cases[case]
    rgb = read_rgb(ultralytics_fixtures / c["image"])
    out, info = letterbox(rgb, c["imgsz"])
    ref = read_rgb(ultralytics_fixtures / c["letterbox"]["letterboxed_png"])
    assert list(out.shape) == c["letterbox"]["letterboxed_shape_hwc"]
    assert tuple(c["model_input_shape"][2:]) == info.input_shape
    top, bottom, left, right = c["letterbox"]["pad_top_bottom_left_right"]
    assert top + bottom + round(rgb.shape[0] * info.ratio) == out.shape[0]
    assert (left + right) + round(rgb.shape[1] * info.ratio) == out.shape[1]
    assert info.pad == (left, top)
    assert info.ratio == pytest.approx(c["letterbox"]["ratio_wh"][0])
    np.testing.assert_array_equal(out, ref)
    # model input as ultralytics builds it
    x = to_input_tensor([out])
    assert x.shape == tuple(c["model_input_shape"])
    assert float(x.min()) == pytest.approx(c["model_input_minmax"][0])
    assert float(x.max()) == pytest.approx(c["model_input_minmax"][1])


def test_square_letterbox() -> None:
    img = np.full((500, 333, 3), 7, np.uint8)
    out, info = letterbox(img, 640, auto=False)
    assert out.shape == (640, 640, 3)
    assert info.pad == (107, 0)
    assert out[0, 0, 0] == 114
    assert out[320, 320, 0] == 7


def test_scale_boxes_500x333_case(letterbox_cases: list[dict[str, Any]]) -> None:
    c = letterbox_cases[1]
    pre = torch.tensor(c["nms_pre_scale_letterbox_coords"]["xyxy"])
    got = scale_boxes(pre, tuple(c["model_input_shape"][2:]), tuple(c["results"]["orig_shape"]))
    ref = torch.tensor(c["results"]["xyxy"])
    assert torch.abs(got - ref).max() < 1e-3


@settings(max_examples=60, deadline=None)
@given(
    h=st.integers(1, 900),
    w=st.integers(1, 900),
    imgsz=st.sampled_from([32, 64, 320, 640]),
    auto=st.booleans(),
)
def test_letterbox_invariants(h: int, w: int, imgsz: int, auto: bool) -> None:
    img = np.zeros((h, w, 3), np.uint8)
    out, info = letterbox(img, imgsz, auto=auto)
    h1, w1 = out.shape[:2]
    assert (h1, w1) == info.input_shape
    assert h1 <= imgsz + 32
    assert w1 <= imgsz + 32
    assert h1 % 32 == 0 or not auto or h1 == imgsz
    assert w1 % 32 == 0 or not auto or w1 == imgsz
    if not auto:
        assert (h1, w1) == (imgsz, imgsz)
    assert max(h1, w1) == imgsz or auto
    # a box covering the whole original image maps back onto the whole image
    left, top = info.pad
    full = torch.tensor(
        [[left, top, left + max(round(w * info.ratio), 1), top + max(round(h * info.ratio), 1)]],
        dtype=torch.float32,
    )
    back = scale_boxes(full, (h1, w1), (h, w))
    assert torch.allclose(back, torch.tensor([[0.0, 0.0, w, h]]), atol=1e-3 * max(h, w))


def test_scale_boxes_clips() -> None:
    b = torch.tensor([[-10.0, -5.0, 700.0, 500.0]])
    out = scale_boxes(b, (480, 640), (480, 640))
    assert out.tolist() == [[0.0, 0.0, 640.0, 480.0]]
    assert b.tolist() == [[-10.0, -5.0, 700.0, 500.0]]  # input not modified
