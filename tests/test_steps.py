from __future__ import annotations

import math

import numpy as np
import pytest

from spotlight._steps import (
    close_up_distance,
    horizontal_fov,
    metric_size,
    nearest_index,
    target_point,
    touches_border,
)
from spotlight.errors import InvalidInputError
from spotlight.types import BBox, ElementPose

WALL_SWITCH = ElementPose([0.0, 0.0, 1.1], [1.0, 0.0, 0.0])


def test_nearest_index_respects_radius() -> None:
    pts = [np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])]
    assert nearest_index(pts, np.array([0.9, 0.0, 0.0]), radius=0.2) == 1
    assert nearest_index(pts, np.array([0.5, 0.5, 0.0]), radius=0.2) is None
    assert nearest_index([], np.zeros(3), radius=1.0) is None


def test_target_point_accepts_poses_points_and_elements() -> None:
    class Element:
        pose = WALL_SWITCH

    np.testing.assert_allclose(target_point(WALL_SWITCH), WALL_SWITCH.center)
    np.testing.assert_allclose(target_point(Element()), WALL_SWITCH.center)
    np.testing.assert_allclose(target_point([1, 2, 3]), [1, 2, 3])
    with pytest.raises(InvalidInputError) as err:
        target_point("switch 1")
    assert err.value.argument == "target"


def test_close_up_distance_backs_off_for_large_elements() -> None:
    fov = math.radians(60)
    assert (
        close_up_distance(0.08, fov, fill=0.3, minimum=0.3) == 0.3
    )  # a plain switch: the paper's 30 cm
    d = close_up_distance(0.17, fov, fill=0.3, minimum=0.3)  # a four-gang plate
    assert 0.17 / (2 * d * math.tan(fov / 2)) == pytest.approx(0.3)
    with pytest.raises(InvalidInputError) as err:
        close_up_distance(0.1, fov, fill=0.0, minimum=0.3)
    assert err.value.argument == "fill"


def test_metric_size_and_fov() -> None:
    from spotlight.geometry import CameraIntrinsics, look_at
    from spotlight.types import RGBDFrame

    K = CameraIntrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    frame = RGBDFrame(
        np.zeros((480, 640, 3), np.uint8),
        np.ones((480, 640), np.float32),
        K,
        look_at([2, 0, 1], [0, 0, 1]),
    )
    # 50 px at 2 m with f = 500 px is 0.2 m
    assert metric_size(frame, BBox(300, 200, 350, 220), [0.0, 0.0, 1.0]) == pytest.approx(0.2)
    assert horizontal_fov(K) == pytest.approx(2 * math.atan(640 / 1000))


def test_touches_border() -> None:
    assert touches_border(BBox(0.5, 10, 20, 20), (480, 640))
    assert touches_border(BBox(10, 10, 20, 479), (480, 640))
    assert not touches_border(BBox(10, 10, 20, 20), (480, 640))
