"""The strategies draw valid values, their invalid twins draw refused ones, and both shrink."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import find, given, settings

from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics, Transform
from spotlight.testing import strategies as sst
from spotlight.types import BBox, ElementPose, RGBDFrame


@given(sst.bboxes(within=(640, 480)))
def test_boxes_lie_within(box: BBox) -> None:
    assert 0 <= box.x1 < box.x2 <= 640 and 0 <= box.y1 < box.y2 <= 480
    assert box.x2 - box.x1 >= 1 - 1e-9 and box.y2 - box.y1 >= 1 - 1e-9  # to float rounding


@given(sst.element_poses(), sst.transforms(), sst.intrinsics(max_size=(320, 240)))
def test_core_types_are_valid(pose: ElementPose, T: Transform, K: CameraIntrinsics) -> None:
    assert np.linalg.norm(pose.normal) == pytest.approx(1.0)
    assert np.allclose(T.rotation @ T.rotation.T, np.eye(3), atol=1e-9)
    assert 8 <= K.width <= 320 and 8 <= K.height <= 240


@settings(max_examples=20)
@given(sst.rgbd_frames())
def test_frames_are_registered(frame: RGBDFrame) -> None:
    assert frame.rgb.shape[:2] == frame.depth.shape == frame.intrinsics.shape


@given(sst.invalid_bboxes())
def test_invalid_boxes_are_refused(xyxy: tuple[float, float, float, float]) -> None:
    with pytest.raises(InvalidInputError):
        BBox(*xyxy)


@given(sst.invalid_element_poses())
def test_invalid_poses_are_refused(args: tuple[Any, Any]) -> None:
    with pytest.raises(InvalidInputError):
        ElementPose(*args)


@given(sst.invalid_intrinsics())
def test_invalid_intrinsics_are_refused(kwargs: dict[str, Any]) -> None:
    with pytest.raises(InvalidInputError):
        CameraIntrinsics(**kwargs)


@given(sst.invalid_rgbd_frames())
def test_invalid_frames_are_refused(kwargs: dict[str, Any]) -> None:
    with pytest.raises(InvalidInputError):
        RGBDFrame(**kwargs)


@given(sst.invalid_transforms())
def test_invalid_transforms_are_refused(matrix: np.ndarray) -> None:
    with pytest.raises(InvalidInputError):
        Transform(matrix)


def test_strategies_shrink_to_minimal_examples() -> None:
    box = find(sst.bboxes(within=(640, 480)), lambda b: b.x2 - b.x1 > 10)
    assert (box.x1, box.y1) == (0.0, 0.0) and box.x2 == pytest.approx(10, abs=1)
    pose = find(sst.element_poses(), lambda p: p.center[0] > 1)
    assert 1 < pose.center[0] <= 2 and list(pose.center[1:]) == [0.0, 0.0]
    K = find(sst.intrinsics(), lambda k: k.width > 100)
    assert (K.width, K.height) == (101, 8)
    inverted = find(sst.invalid_bboxes(), lambda b: True)
    assert inverted == (0.0, 0.0, 0.0, 0.0)
    T = find(sst.transforms(), lambda t: True)
    assert list(T.translation) == [0.0, 0.0, 0.0]
    frame = find(sst.rgbd_frames(), lambda f: True)
    assert frame.shape == (8, 8)
