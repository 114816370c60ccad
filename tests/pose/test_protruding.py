"""Pose on plates and knobs standing proud of the wall (issue 25), on the independent generator."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from spotlight.errors import PoseError, PoseFailure
from spotlight.geometry import look_at, orthonormal_basis
from spotlight.pose import PoseConfig, average_poses, estimate_pose
from spotlight.pose._layers import _find_layers, fit_layers
from spotlight.types import BBox, RGBDFrame

from . import _plates as plates

OLD = PoseConfig(max_layers=0, center_mode="surface")


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def _issue_case(seed: int) -> tuple[plates.Plate, RGBDFrame, BBox]:
    """The issue's case: a plate 10 mm proud, 0.4–1 m away, every box side moved ±15 %."""
    rng = np.random.default_rng(seed)
    plate = replace(plates.sample_plate(rng, kind="plate"), protrusion=0.01)
    T = plates.sample_camera(plate, rng, distance=(0.4, 1.0))
    frame, box = plates.render(plate, T, plates.intrinsics(), rng)
    return plate, frame, plates.perturb_box(box, rng)


def test_generator_truth_is_the_plate_face() -> None:
    rng = np.random.default_rng(0)
    plate = replace(plates.sample_plate(rng, kind="plate"), protrusion=0.012)
    lat, ver, n = orthonormal_basis(plate.normal)
    T = look_at(plate.truth.center + 0.5 * n, plate.truth.center)
    z, inc = plates.raycast(plate, T, plates.intrinsics())
    K = plates.intrinsics()
    # the centre pixel sees the face, 0.5 m away along the axis; a pixel beyond the plate the wall
    assert z[int(K.cy), int(K.cx)] == pytest.approx(0.5, abs=1e-6)
    assert z[int(K.cy), 2] > 0.5 + 0.011
    assert inc[int(K.cy), int(K.cx)] == pytest.approx(0.0, abs=1e-3)
    noisy = plates.apply_noise(z, inc, np.random.default_rng(1), plates.Noise())
    assert 0.0 < np.mean(noisy == 0) < 0.2  # dropouts, but not everywhere
    assert np.nanstd(noisy[z < 0.505] - z[z < 0.505]) > 0.0005  # range noise


def test_no_plane_slices_across_plate_and_wall() -> None:
    old_tilted = 0
    for seed in range(12):
        plate, frame, box = _issue_case(seed)
        new = estimate_pose(frame, box)
        assert _angle(new.pose.normal, plate.normal) < 1.0, seed
        old_tilted += _angle(estimate_pose(frame, box, config=OLD).pose.normal, plate.normal) > 3
    assert old_tilted >= 2  # the single-plane RANSAC of before slices on these frames (5–8°)


def test_layers_are_wall_and_face() -> None:
    plate, frame, box = _issue_case(3)
    pts = frame.points(bbox=box.expand(1.5)).points_world
    fit = fit_layers(pts, threshold=0.004, rng=np.random.default_rng(0))
    assert fit is not None
    sep = np.abs(np.diff(np.sort(fit.offsets)))
    assert any(abs(d - 0.01) < 0.002 for d in sep)
    assert _angle(np.abs(fit.normal), np.abs(plate.normal)) < 1.0


def test_a_noisy_single_surface_is_one_layer() -> None:
    s = np.random.default_rng(0).normal(0.0, 0.002, 5000)
    offs, sup = _find_layers(s, 0.004, 3, 150)
    assert len(offs) == 1 and abs(offs[0]) < 5e-4 and sup[0] > 4000


def test_centre_on_the_face_of_a_proud_plate() -> None:
    errs = []
    for seed in range(8):
        plate, frame, box = _issue_case(seed)
        est = estimate_pose(frame, box)
        assert est.quality.center_source == "face"
        errs.append(np.linalg.norm(est.pose.center - plate.truth.center))
        # on the face, not the wall 10 mm behind it
        assert abs((est.pose.center - plate.truth.center) @ plate.normal) < 0.003
    assert np.median(errs) < 0.004


def test_centre_of_a_knob_plate_is_on_the_plate_not_the_knob() -> None:
    rng = np.random.default_rng(5)
    plate = replace(
        plates.sample_plate(rng, kind="knob"),
        width=0.085,
        height=0.085,
        protrusion=0.008,
        knob_radius=0.019,
        knob_height=0.02,
    )
    lat, ver, n = orthonormal_basis(plate.normal)
    T = look_at(plate.truth.center + 0.45 * n + 0.1 * lat, plate.truth.center)
    frame, box = plates.render(plate, T, plates.intrinsics(), rng)
    est = estimate_pose(frame, plates.loosen(box, 0.1))
    assert _angle(est.pose.normal, plate.normal) < 1.0
    assert abs((est.pose.center - plate.truth.center) @ plate.normal) < 0.003


def test_averaging_reduces_the_error_and_drops_a_sliced_view() -> None:
    plate, frame, box = _issue_case(1)
    rng = np.random.default_rng(7)
    views = []
    for _ in range(4):
        T = plates.sample_camera(plate, rng, distance=(0.4, 0.8))
        f, b = plates.render(plate, T, plates.intrinsics(), rng)
        views.append(estimate_pose(f, plates.perturb_box(b, rng)))
    sigmas = [v.quality.normal_sigma_deg for v in views]
    assert all(0 < s < 1 for s in sigmas)
    fused = average_poses(views, method="robust")
    single = [_angle(v.pose.normal, plate.normal) for v in views]
    assert _angle(fused.normal, plate.normal) < np.median(single)
    # a view tilted by 5° (a plane sliced across plate and wall) is dropped by the σ gate
    tilted_n = views[0].pose.normal + np.tan(np.deg2rad(5)) * orthonormal_basis(plate.normal)[0]
    tilted = replace(
        views[0], pose=replace(views[0].pose, normal=tilted_n / np.linalg.norm(tilted_n))
    )
    with_bad = average_poses([*views, tilted], method="robust")
    assert _angle(with_bad.normal, plate.normal) < 0.5


def test_bad_input_still_names_the_reason() -> None:
    plate, frame, box = _issue_case(0)
    empty = RGBDFrame(frame.rgb, np.zeros_like(frame.depth), frame.intrinsics, frame.T_world_camera)
    with pytest.raises(PoseError) as err:
        estimate_pose(empty, box)
    assert err.value.failure is PoseFailure.NO_DEPTH
    line = np.zeros_like(frame.depth)
    line[int(box.center[1]), :] = 0.5  # one row of depth: collinear points
    with pytest.raises(PoseError) as err:
        estimate_pose(RGBDFrame(frame.rgb, line, frame.intrinsics, frame.T_world_camera), box)
    assert err.value.failure is PoseFailure.DEGENERATE
    with pytest.raises(PoseError) as err:
        estimate_pose(frame, box, config=PoseConfig(min_inlier_ratio=1.0))
    assert err.value.failure is PoseFailure.DEGENERATE
