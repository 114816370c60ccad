"""Pose on plates and knobs standing proud of the wall (issue 25), on spotlight.testing's frames.

The pose fit was tuned on ``benchmarks/_plates.py``; these frames come from another generator
(:func:`spotlight.testing.rgbd_frame` and its ray caster), with their own noise model.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from spotlight.errors import PoseError, PoseFailure
from spotlight.geometry import CameraIntrinsics, orthonormal_basis
from spotlight.pose import PoseConfig, average_poses, estimate_pose
from spotlight.pose._layers import _find_layers, fit_layers
from spotlight.testing import rgbd_frame
from spotlight.testing._raycast import (
    WALL_NORMAL,
    Box,
    camera_facing,
    image_box,
    render,
    to_world,
)
from spotlight.types import BBox, ElementPose, RGBDFrame

OLD = PoseConfig(max_layers=0, center_mode="surface")


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def _perturb(box: BBox, rng: np.random.Generator, max_frac: float = 0.15) -> BBox:
    """Each side moved out or in by U(-max_frac, max_frac) of the box's size."""
    d = rng.uniform(-max_frac, max_frac, 4) * np.array([box.width, box.height] * 2)
    return BBox(box.x1 - d[0], box.y1 - d[1], box.x2 + d[2], box.y2 + d[3])


def _issue_case(
    seed: int, *, distance: tuple[float, float] = (0.4, 1.0)
) -> tuple[ElementPose, RGBDFrame, BBox]:
    """The issue's case: a plate 10 mm proud, 0.4–1 m away, up to 50° off, every box side ±15 %."""
    rng = np.random.default_rng(seed)
    frame, truth, box = rgbd_frame(
        distance_m=float(rng.uniform(*distance)),
        angle_deg=float(rng.uniform(-50, 50)),
        protrusion_m=0.01,
        plate_size_m=(float(rng.uniform(0.07, 0.12)), float(rng.uniform(0.08, 0.13))),
        depth="noisy",
        seed=seed,
    )
    return truth, frame, _perturb(box, rng)


def test_no_plane_slices_across_plate_and_wall() -> None:
    old_tilted = 0
    for seed in range(12):
        truth, frame, box = _issue_case(seed)
        new = estimate_pose(frame, box)
        assert _angle(new.pose.normal, truth.normal) < 1.0, seed
        old_tilted += _angle(estimate_pose(frame, box, config=OLD).pose.normal, truth.normal) > 3
    assert old_tilted >= 2  # the single-plane RANSAC of before slices on these frames (5–8°)


def test_layers_are_wall_and_face() -> None:
    truth, frame, box = _issue_case(3)
    pts = frame.points(bbox=box.expand(1.5)).points_world
    fit = fit_layers(pts, threshold=0.004, rng=np.random.default_rng(0))
    assert fit is not None
    sep = np.abs(np.diff(np.sort(fit.offsets)))
    assert any(abs(d - 0.01) < 0.002 for d in sep)
    assert _angle(np.abs(fit.normal), np.abs(truth.normal)) < 1.0


def test_a_noisy_single_surface_is_one_layer() -> None:
    s = np.random.default_rng(0).normal(0.0, 0.002, 5000)
    offs, sup = _find_layers(s, 0.004, 3, 150)
    assert len(offs) == 1 and abs(offs[0]) < 5e-4 and sup[0] > 4000


def test_centre_on_the_face_of_a_proud_plate() -> None:
    errs = []
    for seed in range(8):
        truth, frame, box = _issue_case(seed)
        est = estimate_pose(frame, box)
        assert est.quality.center_source == "face"
        errs.append(np.linalg.norm(est.pose.center - truth.center))
        # on the face, not the wall 10 mm behind it
        assert abs((est.pose.center - truth.center) @ truth.normal) < 0.003
    assert np.median(errs) < 0.004


def test_centre_of_a_knob_plate_is_on_the_plate_not_the_knob() -> None:
    # an 8.5 cm plate 8 mm proud with a knob of 19 mm radius standing 20 mm on it
    plate = Box(0.0425, 0.0425, 0.008)
    knob = Box(0.019, 0.019, 0.02, round=True, z0=0.008)
    face = to_world(plate.face_centre)
    T = camera_facing(0.46, 12.0, face)
    K = CameraIntrinsics.from_fov(640, 480, hfov_deg=60)
    frame = render([plate, knob], T, K, "noisy", np.random.default_rng(5))
    box = image_box(plate, T, K)
    loose = BBox(
        box.x1 - 0.1 * box.width,
        box.y1 - 0.1 * box.height,
        box.x2 + 0.1 * box.width,
        box.y2 + 0.1 * box.height,
    )
    est = estimate_pose(frame, loose)
    assert _angle(est.pose.normal, WALL_NORMAL) < 1.0
    assert abs((est.pose.center - face) @ WALL_NORMAL) < 0.003


def test_averaging_reduces_the_error_and_drops_a_sliced_view() -> None:
    rng = np.random.default_rng(7)
    views, truth = [], None
    for i in range(4):
        frame, truth, box = rgbd_frame(
            distance_m=float(rng.uniform(0.4, 0.8)),
            angle_deg=float(rng.uniform(-40, 40)),
            protrusion_m=0.01,
            depth="noisy",
            seed=10 + i,
        )
        views.append(estimate_pose(frame, _perturb(box, rng)))
    assert truth is not None
    sigmas = [v.quality.normal_sigma_deg for v in views]
    assert all(0 < s < 1 for s in sigmas)
    fused = average_poses(views, method="robust")
    single = [_angle(v.pose.normal, truth.normal) for v in views]
    assert _angle(fused.normal, truth.normal) <= np.median(single)
    # a view tilted by 5° (a plane sliced across plate and wall) is dropped by the σ gate
    tilted_n = views[0].pose.normal + np.tan(np.deg2rad(5)) * orthonormal_basis(truth.normal)[0]
    tilted = replace(
        views[0], pose=replace(views[0].pose, normal=tilted_n / np.linalg.norm(tilted_n))
    )
    with_bad = average_poses([*views, tilted], method="robust")
    assert _angle(with_bad.normal, truth.normal) < 0.5


def test_bad_input_still_names_the_reason() -> None:
    _, frame, box = _issue_case(0)
    empty = RGBDFrame(frame.rgb, np.zeros_like(frame.depth), frame.intrinsics, frame.T_world_camera)
    with pytest.raises(PoseError) as err:
        estimate_pose(empty, box)
    assert err.value.failure is PoseFailure.NO_DEPTH
    row = int(box.center[1])
    line = np.zeros_like(frame.depth)
    line[row, :] = 0.5  # one row of depth: collinear points
    strip = BBox(box.x1, row - 0.5, box.x2, row + 0.5)
    with pytest.raises(PoseError) as err:
        estimate_pose(RGBDFrame(frame.rgb, line, frame.intrinsics, frame.T_world_camera), strip)
    assert err.value.failure is PoseFailure.DEGENERATE
    with pytest.raises(PoseError) as err:
        estimate_pose(frame, box, config=PoseConfig(min_inlier_ratio=1.0))
    assert err.value.failure is PoseFailure.DEGENERATE
