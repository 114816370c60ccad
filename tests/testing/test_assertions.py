"""The assertion helpers pass what is close and say what differs when it is not."""

from __future__ import annotations

import numpy as np
import pytest

from spotlight.testing import assert_boxes_close, assert_pose_close, assert_primitives_equal
from spotlight.types import BBox, ElementPose, MotionPrimitive, MotionType

POSE = ElementPose(np.array([1.0, 0.0, 1.2]), np.array([-1.0, 0.0, 0.0]))


def test_pose_within_tolerance_passes_and_outside_names_what_differs() -> None:
    near = ElementPose(POSE.center + np.array([0.0, 0.003, 0.0]), np.array([-1.0, 0.02, 0.0]))
    assert_pose_close(near, POSE, center_m=0.005, angle_deg=2.0)
    with pytest.raises(AssertionError, match=r"centre off by 3\.00 mm \(tolerance 2 mm\)"):
        assert_pose_close(near, POSE, center_m=0.002)
    with pytest.raises(AssertionError, match=r"normal off by 1\.15° \(tolerance 1°\)") as err:
        assert_pose_close(near, POSE, angle_deg=1.0)
    assert "centre" not in str(err.value).split("\n")[0]


def test_boxes_by_edge_and_by_iou() -> None:
    a, b = BBox(10, 10, 50, 50), BBox(11, 10, 50, 53)
    assert_boxes_close(a, b, px=3)
    with pytest.raises(AssertionError, match=r"y2 off by -3\.00 px") as err:
        assert_boxes_close(a, b, px=2)
    assert "x1 off by -1.00" not in str(err.value)
    assert_boxes_close(a, b, px=None, iou=0.9)
    with pytest.raises(AssertionError, match=r"IoU 0\.\d+ < 0\.95"):
        assert_boxes_close(a, b, px=None, iou=0.95)


def test_primitives_compared_item_by_item() -> None:
    push = MotionPrimitive(
        MotionType.TRANSLATION, np.array([0.0, 0, -1]), np.zeros(3), label="top push"
    )
    moved = MotionPrimitive(
        MotionType.TRANSLATION, np.array([0.0, 0, -1]), np.full(3, 1e-3), label="top push"
    )
    assert_primitives_equal([push], [push])
    with pytest.raises(AssertionError, match=r"primitive 0 differs: origin off by 1\.73 mm"):
        assert_primitives_equal([push], [moved])
    assert_primitives_equal([push], [moved], origin_m=0.002)
    with pytest.raises(AssertionError, match="1 against 2 expected"):
        assert_primitives_equal([push], [push, push])
