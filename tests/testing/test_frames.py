"""spotlight.testing's RGB-D frames and point clouds: truth that matches, bytes that repeat."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from spotlight.errors import InvalidInputError
from spotlight.pose import estimate_pose
from spotlight.testing import assert_pose_close, plane_points, plate_points, rgbd_frame


@pytest.mark.parametrize("depth", ["ideal", "noisy", "spot"])
def test_same_seed_same_bytes(depth: str) -> None:
    a, pose_a, box_a = rgbd_frame(angle_deg=20, depth=depth, seed=3)  # type: ignore[arg-type]
    b, pose_b, box_b = rgbd_frame(angle_deg=20, depth=depth, seed=3)  # type: ignore[arg-type]
    assert a.rgb.tobytes() == b.rgb.tobytes() and a.depth.tobytes() == b.depth.tobytes()
    assert (pose_a, box_a) == (pose_b, box_b)
    if depth != "ideal":
        c, _, _ = rgbd_frame(angle_deg=20, depth=depth, seed=4)  # type: ignore[arg-type]
        assert c.depth.tobytes() != a.depth.tobytes()


def test_ideal_depth_is_the_wall_and_the_face() -> None:
    frame, truth, box = rgbd_frame(distance_m=0.5, angle_deg=0, protrusion_m=0.02, depth="ideal")
    cx, cy = int((box.x1 + box.x2) / 2), int((box.y1 + box.y2) / 2)
    assert frame.depth[cy, cx] == pytest.approx(0.5, abs=1e-6)  # the face centre, head-on
    assert frame.depth[2, 2] == pytest.approx(0.52, abs=1e-6)  # the wall, 2 cm behind the face
    assert truth.normal @ (frame.T_world_camera.translation - truth.center) == pytest.approx(0.5)


def test_spot_depth_is_sparse_and_noisy_depth_has_dropouts() -> None:
    spot, _, _ = rgbd_frame(depth="spot")
    noisy, _, _ = rgbd_frame(depth="noisy")
    assert 0.05 < np.mean(spot.depth > 0) < 0.2  # 224 × 171 ToF pixels in a 640 × 480 image
    assert 0.97 < np.mean(noisy.depth > 0) < 1.0


def test_the_box_bounds_the_plate_as_seen() -> None:
    frame, truth, box = rgbd_frame(distance_m=0.4, angle_deg=45, protrusion_m=0.015, depth="ideal")
    pts = frame.T_world_camera.inverse().apply(truth.center[None])
    ((u, v),) = frame.intrinsics.project(pts)
    assert box.x1 < u < box.x2 and box.y1 < v < box.y2
    # 12 cm high at 0.4 m in a 60° camera 640 px wide (f = 554 px): 166 px, more with the sides
    assert 166 < box.y2 - box.y1 < 190


def test_pose_from_an_ideal_frame_is_the_truth() -> None:
    frame, truth, box = rgbd_frame(angle_deg=25, depth="ideal")
    assert_pose_close(estimate_pose(frame, box).pose, truth, center_m=0.01, angle_deg=1.0)


def test_a_knob_is_round() -> None:
    frame, _, box = rgbd_frame(
        distance_m=0.3, shape="knob", plate_size_m=(0.05, 0.05), depth="ideal"
    )
    corner, centre = frame.depth[int(box.y1) + 1, int(box.x1) + 1], frame.depth[240, 320]
    assert centre == pytest.approx(0.3, abs=1e-6) and corner == pytest.approx(0.31, abs=1e-6)


def test_points_lie_on_the_plane_and_plate() -> None:
    pts, truth = plane_points(500, noise_m=0.0)
    assert np.allclose((pts - truth.center) @ truth.normal, 0.0)
    pts, truth = plate_points(2000, protrusion_m=0.01, noise_m=0.0)
    heights = (pts - truth.center) @ truth.normal + 0.01
    assert set(np.round(heights, 9)) == {0.0, 0.01}
    noisy, _ = plane_points(500, outlier_fraction=0.2, seed=1)
    assert np.sum(np.abs((noisy - truth.center + 0.01 * truth.normal) @ truth.normal) > 0.005) >= 80


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"distance_m": -0.4}, "distance_m"),
        ({"distance_m": 0.01}, "distance_m"),
        ({"angle_deg": 95}, "angle_deg"),
        ({"protrusion_m": -0.01}, "protrusion_m"),
        ({"plate_size_m": (0.0, 0.1)}, "plate_size_m"),
        ({"plate_size_m": 0.1}, "plate_size_m"),
        ({"depth": "kinect"}, "depth"),
        ({"shape": "dimmer"}, "shape"),
        ({"image_size": (640,)}, "image_size"),
        ({"image_size": (-640, 480)}, "image_size"),
        ({"seed": -1}, "seed"),
        ({"hfov_deg": 200}, "hfov_deg"),
    ],
)
def test_impossible_frames_are_refused_naming_the_argument(
    kwargs: dict[str, object], argument: str
) -> None:
    with pytest.raises(InvalidInputError) as err:
        rgbd_frame(**kwargs)  # type: ignore[arg-type]
    assert err.value.argument == argument


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"n": 2}, "n"),
        ({"noise_m": -1.0}, "noise_m"),
        ({"outlier_fraction": 1.5}, "outlier_fraction"),
    ],
)
def test_impossible_point_clouds_are_refused(kwargs: dict[str, object], argument: str) -> None:
    with pytest.raises(InvalidInputError) as err:
        plane_points(**kwargs)  # type: ignore[arg-type]
    assert err.value.argument == argument


@pytest.mark.parametrize(
    "factory",
    [
        lambda seed: plane_points(200, outlier_fraction=0.1, seed=seed)[0],
        lambda seed: plate_points(200, outlier_fraction=0.1, seed=seed)[0],
    ],
    ids=["plane_points", "plate_points"],
)
def test_point_clouds_repeat_for_a_seed(factory: Callable[[int], np.ndarray]) -> None:
    assert factory(5).tobytes() == factory(5).tobytes()
    assert factory(5).tobytes() != factory(6).tobytes()
