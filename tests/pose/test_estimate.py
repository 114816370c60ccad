from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spotlight.errors import InvalidInputError, PoseError, PoseFailure
from spotlight.geometry import CameraIntrinsics, look_at
from spotlight.pose import PoseConfig, PoseEstimate, estimate_pose
from spotlight.types import BBox, ElementPose, RGBDFrame


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b, -1, 1))))


def test_config_is_frozen_and_strict() -> None:
    cfg = PoseConfig()
    assert PoseConfig.model_config["frozen"] is True
    assert PoseConfig.model_config["extra"] == "forbid"
    with pytest.raises(ValueError, match="Extra inputs"):
        PoseConfig(unknown=1)  # type: ignore[call-arg]
    assert set(cfg.model_dump()) == set(PoseConfig.model_fields)


def test_noise_free_wall_is_exact(make_wall) -> None:
    frame, box, truth = make_wall()
    est = estimate_pose(frame, box)
    assert _angle_deg(est.pose.normal, truth.normal) < 0.01
    assert np.linalg.norm(est.pose.center - truth.center) < 1e-3
    assert est.quality.inlier_ratio == 1.0
    assert est.quality.n_invalid == 0
    assert est.quality.n_pixels <= PoseConfig().max_points
    assert est.quality.center_source == "face"
    # normal points out of the wall, towards the camera
    assert est.pose.normal @ (frame.T_world_camera.translation - est.pose.center) > 0


def test_noisy_wall_with_dropout(make_wall, rng: np.random.Generator) -> None:
    frame, box, truth = make_wall(noise=0.0015, dropout=0.2, rng=rng)
    est = estimate_pose(frame, box)
    assert _angle_deg(est.pose.normal, truth.normal) < 1.0
    assert np.linalg.norm(est.pose.center - truth.center) < 0.004
    q = est.quality
    assert 0.7 < q.valid_fraction < 0.9
    assert q.n_nonpositive == q.n_pixels - q.n_valid
    assert q.n_nan == q.n_inf == 0


def test_protruding_knob_does_not_tilt_the_normal(make_wall, rng: np.random.Generator) -> None:
    frame, box, truth = make_wall(knob_radius=0.025, knob_height=0.02, noise=0.001, rng=rng)
    est = estimate_pose(frame, box)
    assert _angle_deg(est.pose.normal, truth.normal) < 1.0
    # default "surface": the centre lies on the plate, not on the knob's face
    assert est.quality.center_source == "face"
    assert np.linalg.norm(est.pose.center - truth.center) < 0.003
    # "depth" (the authors' way) lands on the knob face, 2 cm in front
    depth = estimate_pose(frame, box, config=PoseConfig(center_mode="depth")).pose
    assert abs((depth.center - truth.center) @ truth.normal - 0.02) < 0.004
    plane = estimate_pose(frame, box, config=PoseConfig(center_mode="plane")).pose
    assert abs((plane.center - truth.center) @ truth.normal) < 0.003


def test_surface_prefers_the_plate_over_a_big_button(make_wall, rng: np.random.Generator) -> None:
    # a button covering ~45 % of the plate, 4 mm proud: the fitted plane may take either face
    frame, box, truth = make_wall(knob_radius=0.03, knob_height=0.004, noise=0.0008, rng=rng)
    est = estimate_pose(frame, box, config=PoseConfig(center_mode="surface"))
    assert abs((est.pose.center - truth.center) @ truth.normal) < 0.0015
    # the default "face" mode: a button spanning 75 % of its box on a flush plate looks like a
    # plate 4 mm proud in a loose box (docs/pose.md, where it still fails): its face, 4 mm out
    face = estimate_pose(frame, box).pose
    assert abs((face.center - truth.center) @ truth.normal - 0.004) < 0.0015


def test_nan_inf_zero_are_ignored_and_counted(make_wall) -> None:
    frame, box, truth = make_wall()
    depth = frame.depth.copy()
    u0, v0 = int(np.ceil(box.x1)), int(np.ceil(box.y1))
    depth[v0, u0 : u0 + 5] = np.nan
    depth[v0 + 1, u0 : u0 + 4] = np.inf
    depth[v0 + 2, u0 : u0 + 3] = 0.0
    depth[v0 + 3, u0 : u0 + 2] = -1.0
    bad = RGBDFrame(frame.rgb, depth, frame.intrinsics, frame.T_world_camera)
    est = estimate_pose(bad, box, config=PoseConfig(plane_bbox_scale=1.0, max_points=10**6))
    assert (est.quality.n_nan, est.quality.n_inf, est.quality.n_nonpositive) == (5, 4, 5)
    assert est.quality.n_invalid == 14
    assert np.isfinite(est.pose.center).all()
    assert np.isfinite(est.pose.normal).all()
    assert _angle_deg(est.pose.normal, truth.normal) < 0.01


def test_centre_falls_back_to_plane_when_centre_has_no_depth(make_wall) -> None:
    frame, box, truth = make_wall()
    depth = frame.depth.copy()
    cu, cv = (round(c) for c in box.center)
    depth[cv - 4 : cv + 5, cu - 4 : cu + 5] = np.nan
    holed = RGBDFrame(frame.rgb, depth, frame.intrinsics, frame.T_world_camera)
    est = estimate_pose(holed, box, config=PoseConfig(center_mode="depth"))
    assert est.quality.center_source == "plane"
    assert np.linalg.norm(est.pose.center - truth.center) < 1e-3
    assert abs(est.quality.center_depth - frame.depth[cv, cu]) < 1e-3


def test_no_valid_depth(make_wall) -> None:
    frame, box, _ = make_wall()
    depth = frame.depth.copy()
    depth[:] = np.nan
    with pytest.raises(PoseError) as failed:
        estimate_pose(RGBDFrame(frame.rgb, depth, frame.intrinsics, frame.T_world_camera), box)

    assert failed.value.failure is PoseFailure.NO_DEPTH


def test_fewer_than_three_points(make_wall) -> None:
    frame, _box, _ = make_wall()
    depth = np.zeros_like(frame.depth)
    depth[100, 150:152] = 0.4
    f2 = RGBDFrame(frame.rgb, depth, frame.intrinsics, frame.T_world_camera)
    with pytest.raises(PoseError) as failed:
        estimate_pose(f2, BBox(140, 90, 170, 110))

    assert failed.value.failure is PoseFailure.TOO_FEW_POINTS


def test_collinear_points(make_wall) -> None:
    frame, _, _ = make_wall()
    # a one-pixel-high box: the points lie on one line (the plane ∩ the row's plane of rays)
    with pytest.raises(PoseError) as failed:
        estimate_pose(frame, BBox(120.5, 99.6, 180.5, 100.4))

    assert failed.value.failure is PoseFailure.DEGENERATE


def test_non_rigid_transform_is_rejected(intrinsics: CameraIntrinsics) -> None:
    T = np.eye(4)
    T[0, 0] = 2.0
    with pytest.raises(InvalidInputError) as err:
        RGBDFrame(np.zeros((240, 320, 3), np.uint8), np.ones((240, 320), np.float32), intrinsics, T)
    assert err.value.argument == "T_world_camera"


@pytest.mark.parametrize(
    ("kwargs", "arg"),
    [
        ({"ransac_threshold": -1.0}, "ransac_threshold"),
        ({"stride": 0}, "stride"),
        ({"center_mode": "middle"}, "center_mode"),
        ({"ransac_confidence": 2.0}, "ransac_confidence"),
    ],
    ids=["threshold", "stride", "mode", "confidence"],
)
def test_bad_settings(kwargs: dict[str, object], arg: str) -> None:
    with pytest.raises(InvalidInputError, match=arg) as info:
        PoseConfig(**kwargs)  # type: ignore[arg-type]
    assert info.value.argument == arg


@pytest.mark.parametrize("config", [{"stride": 2}, None, "plane"], ids=["dict", "none", "str"])
def test_non_config_raises_naming_config(make_wall, config: object) -> None:
    frame, box, _ = make_wall()
    with pytest.raises(InvalidInputError) as info:
        estimate_pose(frame, box, config=config)  # type: ignore[arg-type]
    assert info.value.argument == "config"


def test_bad_frame_and_box(make_wall) -> None:
    frame, box, _ = make_wall()
    with pytest.raises(InvalidInputError) as err:
        estimate_pose("frame", box)  # type: ignore[arg-type]
    assert err.value.argument == "frame"
    with pytest.raises(InvalidInputError) as err:
        estimate_pose(frame, (1, 2, 3, 4))  # type: ignore[arg-type]
    assert err.value.argument == "bbox"
    with pytest.raises(InvalidInputError) as err:
        estimate_pose(frame, BBox(1000, 1000, 1100, 1100))
    assert err.value.argument == "bbox"


def test_deterministic(make_wall, rng: np.random.Generator) -> None:
    frame, box, _ = make_wall(noise=0.002, rng=rng)
    a = estimate_pose(frame, box, config=PoseConfig(seed=3))
    b = estimate_pose(frame, box, config=PoseConfig(seed=3))
    assert isinstance(a, PoseEstimate)
    assert a.pose == b.pose and a.quality == b.quality


def test_config_round_trip_drives_the_function(make_wall) -> None:
    frame, box, _ = make_wall(noise=0.001)
    cfg = PoseConfig(plane_bbox_scale=2.0, center_mode="plane", max_points=10**6)
    est = estimate_pose(frame, box, config=cfg)
    assert est.quality.center_source == "plane"
    assert est.quality.n_pixels > box.area * 3.5
    capped = estimate_pose(frame, box, config=PoseConfig(max_points=1000))
    assert capped.quality.n_pixels <= 1000


@settings(max_examples=40, deadline=None)
@given(
    x1=st.floats(-50, 330),
    y1=st.floats(-50, 250),
    w=st.floats(0.5, 200),
    h=st.floats(0.5, 200),
    drop=st.floats(0, 1),
    seed=st.integers(0, 100),
)
def test_any_box_gives_a_pose_or_a_clear_error(
    x1: float, y1: float, w: float, h: float, drop: float, seed: int
) -> None:
    intrinsics = CameraIntrinsics.from_fov(320, 240, hfov_deg=60)
    gen = np.random.default_rng(seed)
    depth = (0.5 + gen.normal(0, 0.002, (240, 320))).astype(np.float32)
    mask = gen.random((240, 320)) < drop
    depth[mask] = gen.choice(np.array([0.0, np.nan, np.inf], np.float32), mask.sum())
    frame = RGBDFrame(
        np.zeros((240, 320, 3), np.uint8), depth, intrinsics, look_at([0, 0, 1], [1, 0, 1])
    )
    try:
        est = estimate_pose(frame, BBox(x1, y1, x1 + w, y1 + h))
    except (PoseError, InvalidInputError) as exc:
        message = str(exc)
        assert message, "errors must say what was wrong"
        return
    assert isinstance(est.pose, ElementPose)
    assert np.isfinite(est.pose.center).all()
    assert est.quality.n_valid >= 3


# -- absurd depth and argument names (issue 27) ------------------------------------------------------
def _flat_frame(depth: np.ndarray) -> RGBDFrame:
    K = CameraIntrinsics.from_fov(64, 48, hfov_deg=60)
    return RGBDFrame(np.zeros((48, 64, 3), np.uint8), depth.astype(np.float32), K, np.eye(4))


def test_depth_beyond_max_depth_is_no_measurement() -> None:
    frame = _flat_frame(np.full((48, 64), 3e38))
    with pytest.raises(PoseError) as err:
        estimate_pose(frame, BBox(20, 14, 44, 34))
    assert err.value.failure is PoseFailure.NO_DEPTH
    depth = np.full((48, 64), 0.5)
    depth[20:28, 28:36] = 3e38  # a corrupt patch inside the box is ignored and counted
    est = estimate_pose(_flat_frame(depth), BBox(20, 14, 44, 34))
    assert est.pose.center[2] == pytest.approx(0.5)
    assert est.quality.n_far > 0
    assert est.quality.n_invalid >= est.quality.n_far
    with pytest.raises(PoseError) as err:  # 0.5 m is beyond a 0.3 m range
        estimate_pose(
            _flat_frame(np.full((48, 64), 0.5)),
            BBox(20, 14, 44, 34),
            config=PoseConfig(max_depth=0.3),
        )
    assert err.value.failure is PoseFailure.NO_DEPTH


def test_centre_beyond_max_depth_raises() -> None:
    frame = _flat_frame(np.full((48, 64), 0.5))
    with pytest.raises(PoseError) as err:  # box centre ~5e307 px away: the ray lands far away
        estimate_pose(frame, BBox(20, 14, 1e308, 1e308))
    assert err.value.failure is PoseFailure.MISSES_PLANE


@pytest.mark.parametrize(
    "field", ["ransac_threshold", "plane_bbox_scale", "surface_bbox_scale", "max_depth"]
)
@pytest.mark.parametrize("value", [float("inf"), float("nan"), 1e308])
def test_absurd_config_values_name_the_field(field: str, value: float) -> None:
    if field == "ransac_threshold" and value == 1e308:
        return  # a huge but finite threshold is allowed (every point is an inlier)
    with pytest.raises(InvalidInputError, match=field):
        PoseConfig(**{field: value})


def test_huge_box_scaled_names_the_users_arguments() -> None:
    frame = _flat_frame(np.full((48, 64), 0.5))
    with pytest.raises(InvalidInputError) as err:
        estimate_pose(frame, BBox(-1e308, -1e308, 1e308, 1e308))
    assert err.value.argument == "bbox"
    assert "plane_bbox_scale" in str(err.value)
