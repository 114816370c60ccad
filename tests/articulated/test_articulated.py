from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from spotlight.articulated import (
    Articulation,
    ArticulationKind,
    ArticulationQuality,
    HandleAxis,
    apply_opening,
    estimate_articulation,
    gripper_frame,
    gripper_roll,
    handle_axis,
    locate_handle,
    match_handles,
    opening_trajectory,
)
from spotlight.errors import InvalidInputError, PoseError, PoseFailure
from spotlight.geometry import CameraIntrinsics, look_at, rotation_about_axis
from spotlight.types import BBox, Detection, ElementPose, MotionPrimitive, MotionType, RGBDFrame

CAM = CameraIntrinsics.from_fov(320, 240, hfov_deg=70)


def _front_scene(
    handle_lateral: float, *, width: float = 0.8, height: float = 1.2, handle_len: float = 0.2
):
    """A front in the plane x = 0 facing +x, centred at (0, 0, 1); a vertical bar handle 5 cm proud.

    Returns the frame, the front box, the handle box and the world handle centre.
    """
    T = look_at([1.6, 0.0, 1.0], [0.0, 0.0, 1.0])
    K = CAM
    v, u = np.mgrid[0 : K.height, 0 : K.width].astype(np.float64)
    rays_cam = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], axis=-1)
    rays = rays_cam @ T.rotation.T
    o = T.translation
    s = -o[0] / rays[..., 0]  # plane x = 0
    hit = o + s[..., None] * rays
    depth = s.copy()  # rays_cam has z = 1, so the ray parameter is the depth
    inside = (np.abs(hit[..., 1]) <= width / 2) & (np.abs(hit[..., 2] - 1.0) <= height / 2)
    # wall behind the front, 5 cm further back
    s_wall = -(o[0] + 0.05) / rays[..., 0]
    depth = np.where(inside, depth, s_wall)
    # handle: bar at x = 0.05, y = handle_lateral (lateral = +y is to the camera's left), vertical
    s_bar = -(o[0] - 0.05) / rays[..., 0]
    hb = o + s_bar[..., None] * rays
    on_bar = (np.abs(hb[..., 1] - handle_lateral) <= 0.015) & (
        np.abs(hb[..., 2] - 1.0) <= handle_len / 2
    )
    depth = np.where(on_bar, s_bar, depth).astype(np.float32)
    frame = RGBDFrame(np.full((K.height, K.width, 3), 128, np.uint8), depth, K, T)

    def box_of(points):
        uv = K.project(T.inverse().apply(np.asarray(points)))
        return BBox(uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max())

    front = box_of([[0, sy * width / 2, 1 + sz * height / 2] for sy in (-1, 1) for sz in (-1, 1)])
    handle = box_of(
        [
            [0.05, handle_lateral + sy * 0.015, 1 + sz * handle_len / 2]
            for sy in (-1, 1)
            for sz in (-1, 1)
        ]
    ).expand(margin=1.0)
    return frame, front, handle, np.array([0.05, handle_lateral, 1.0])


def test_eccentric_handle_is_a_door_hinged_at_the_far_edge() -> None:
    frame, front, handle, centre = _front_scene(-0.3)  # handle on the camera's right (world -y)
    art = estimate_articulation(frame, front, handle)
    assert art.kind is ArticulationKind.DOOR
    assert art.primitive.type is MotionType.ROTATION
    assert abs(art.axis[2]) > 0.999  # vertical hinge
    # hinge on the far (left, +y) edge at y = +0.4; lever = 0.7 m lateral (+5 cm proud)
    assert art.origin[1] == pytest.approx(0.4, abs=0.02)
    assert art.lever == pytest.approx(math.hypot(0.7, 0.05), abs=0.02)
    np.testing.assert_allclose(art.normal, [1, 0, 0], atol=0.01)
    np.testing.assert_allclose(art.handle_center, centre, atol=0.01)
    assert art.quality.eccentricity < -0.3
    # a vertical bar: roll π/2
    assert art.roll == pytest.approx(math.pi / 2, abs=0.05)
    assert not art.handle.is_round


def test_mirrored_door_flips_hinge_side_and_direction() -> None:
    right = estimate_articulation(*_front_scene(-0.3)[:3])
    left = estimate_articulation(*_front_scene(0.3)[:3])
    assert left.origin[1] == pytest.approx(-0.4, abs=0.02)
    assert left.direction == -right.direction


def test_centred_handle_is_a_drawer() -> None:
    frame, front, handle, _ = _front_scene(0.0, width=0.5, height=0.3, handle_len=0.1)
    art = estimate_articulation(frame, front, handle)
    assert art.kind is ArticulationKind.DRAWER
    assert art.primitive.type is MotionType.TRANSLATION
    np.testing.assert_allclose(art.axis, [1, 0, 0], atol=0.01)
    assert art.lever == 0.0


@pytest.mark.parametrize("lateral", [-0.3, 0.3], ids=["hinge-left", "hinge-right"])
def test_door_trajectory_turns_the_grasp_about_the_hinge(lateral: float) -> None:
    frame, front, handle, _ = _front_scene(lateral)
    art = estimate_articulation(frame, front, handle)
    waypoints = opening_trajectory(art, angle=math.pi / 2, steps=4)
    T0 = gripper_frame(art.handle_pose, roll=art.roll)
    r = art.handle_center - art.origin
    for k, T in enumerate(waypoints, 1):
        alpha = math.pi / 2 * k / 4
        R = rotation_about_axis(art.axis, alpha)
        np.testing.assert_allclose(T.translation, art.origin + R @ r, atol=1e-9)
        np.testing.assert_allclose(T.rotation, R @ T0.rotation, atol=1e-9)
    # the handle moves out of the front (towards +normal)
    assert (waypoints[-1].translation - art.handle_center) @ art.normal > 0.5 * art.lever


@pytest.mark.parametrize("direction", [1, -1], ids=["plus", "minus"])
def test_door_trajectory_equals_the_paper_tau_for_a_flush_handle(direction: int) -> None:
    """τ(α) = −l·[sin α, ±(1 − cos α), 0] in the initial handle frame (x = approach, into the door)."""
    lever, normal = 0.7, np.array([1.0, 0.0, 0.0])
    hinge_y = 0.4 * direction
    axis = np.array([0.0, 0.0, 1.0]) * (1 if hinge_y > 0 else -1)
    art = Articulation(
        ArticulationKind.DOOR,
        MotionPrimitive(MotionType.ROTATION, axis, [0.0, hinge_y, 1.0]),
        np.array([0.0, hinge_y - direction * lever, 1.0]),
        normal,
        lever,
        direction,
        HandleAxis(np.array([0.0, 0.0, 1.0]), 0.2, 0.03, False),
        0.0,
        ArticulationQuality(1.0, 100, 20, -0.4 * direction),
    )
    T0 = gripper_frame(art.handle_pose)
    for k, T in enumerate(opening_trajectory(art, angle=math.pi / 2, steps=3), 1):
        alpha = math.pi / 2 * k / 3
        p_G = T0.inverse().apply(T.translation)
        np.testing.assert_allclose(p_G[[0, 2]], [-lever * math.sin(alpha), 0.0], atol=1e-9)
        assert abs(p_G[1]) == pytest.approx(lever * (1 - math.cos(alpha)), abs=1e-9)


def test_drawer_trajectory_is_a_straight_pull() -> None:
    frame, front, handle, _ = _front_scene(0.0, width=0.5, height=0.3, handle_len=0.1)
    art = estimate_articulation(frame, front, handle)
    waypoints = opening_trajectory(art, steps=3, distance=0.3)
    steps = np.array([T.translation for T in waypoints]) - art.handle_center
    np.testing.assert_allclose(steps, np.outer([0.1, 0.2, 0.3], art.axis), atol=1e-9)
    np.testing.assert_allclose(waypoints[-1].rotation, waypoints[0].rotation)


@pytest.mark.parametrize(
    "angle", [0.0, -1.0, 4.0, float("nan")], ids=["zero", "negative", "above-pi", "nan"]
)
def test_opening_trajectory_rejects_bad_angles(angle: float) -> None:
    art = estimate_articulation(*_front_scene(-0.3)[:3])
    with pytest.raises(InvalidInputError) as err:
        opening_trajectory(art, angle=angle)
    assert err.value.argument == "angle"
    with pytest.raises(InvalidInputError) as err:
        opening_trajectory(art, steps=0)
    assert err.value.argument == "steps"


def test_handle_outside_front_and_missing_points_are_reported() -> None:
    frame, front, _, _ = _front_scene(-0.3)
    with pytest.raises(InvalidInputError) as err:
        estimate_articulation(frame, front, BBox(0, 0, 5, 5))
    assert err.value.argument == "handle_bbox"
    blank = RGBDFrame(frame.rgb, np.zeros_like(frame.depth), frame.intrinsics, frame.T_world_camera)
    inner = BBox(front.x1 + 10, front.y1 + 10, front.x1 + 20, front.y1 + 20)
    with pytest.raises(PoseError) as failed:
        estimate_articulation(blank, front, inner)

    assert failed.value.failure is PoseFailure.TOO_FEW_POINTS


def test_handle_axis_by_pca(rng: np.random.Generator) -> None:
    t = rng.uniform(-0.1, 0.1, 500)
    bar = np.c_[
        0.02 * rng.standard_normal(500) * 0.1,
        t * 0.6 + 0.001 * rng.standard_normal(500),
        1 + t * 0.8,
    ]
    info = handle_axis(bar)
    np.testing.assert_allclose(np.abs(info.axis), [0, 0.6, 0.8], atol=0.01)
    assert info.axis[2] > 0
    assert info.extent == pytest.approx(0.18, abs=0.02)
    knob = rng.standard_normal((300, 3)) * [0.002, 0.02, 0.02]
    assert handle_axis(knob).is_round
    with pytest.raises(PoseError) as failed:
        handle_axis(bar[:3])
    assert failed.value.failure is PoseFailure.TOO_FEW_POINTS
    with pytest.raises(InvalidInputError) as err:
        handle_axis(np.full((20, 3), np.nan))
    assert err.value.argument == "points"


def test_gripper_roll_follows_the_authors_rule() -> None:
    assert gripper_roll([1, 0, 0]) == pytest.approx(0.0)
    assert gripper_roll([0, 0, -1]) == pytest.approx(math.pi / 2)
    assert gripper_roll([0, 1, 1]) == pytest.approx(math.pi / 4)


def test_gripper_frame_is_right_handed_and_approaches_the_front() -> None:
    T = gripper_frame(ElementPose([0, 0, 1], [1, 0, 0]), roll=0.3)
    np.testing.assert_allclose(T.rotation[:, 0], [-1, 0, 0], atol=1e-12)
    assert np.linalg.det(T.rotation) == pytest.approx(1.0)


def test_match_handles_pairs_by_containment() -> None:
    doors = [Detection(BBox(0, 0, 100, 200), 0.9), Detection(BBox(150, 0, 250, 200), 0.8)]
    handles = [BBox(200, 90, 210, 120), BBox(80, 90, 90, 120), BBox(400, 0, 410, 10)]
    pairs = match_handles(doors, handles)
    assert [(d.bbox.x1, h.x1) for d, h in pairs] == [(150.0, 200.0), (0.0, 80.0)] or [
        (d.bbox.x1, h.x1) for d, h in pairs
    ] == [(0.0, 80.0), (150.0, 200.0)]
    assert len(pairs) == 2
    assert match_handles([], handles) == []
    # a handle half outside every front is not matched
    assert match_handles([BBox(0, 0, 100, 100)], [BBox(90, 0, 110, 10)]) == []
    with pytest.raises(InvalidInputError) as err:
        match_handles(doors, handles, min_ioa=2.0)
    assert err.value.argument == "min_ioa"


def test_include_grasp_prepends_the_grasp_pose() -> None:
    art = estimate_articulation(*_front_scene(-0.3)[:3])
    with_grasp = opening_trajectory(art, steps=3, include_grasp=True)
    assert len(with_grasp) == 4
    assert with_grasp[0] == gripper_frame(art.handle_pose, roll=art.roll)
    assert with_grasp[1:] == opening_trajectory(art, steps=3)


@pytest.mark.parametrize("lateral", [-0.3, 0.0], ids=["door", "drawer"])
def test_apply_opening_moves_the_handle_with_the_front(lateral: float) -> None:
    art = estimate_articulation(*_front_scene(lateral)[:3])
    amount = math.pi / 3 if art.kind is ArticulationKind.DOOR else 0.2
    moved = apply_opening(art, amount)
    if art.kind is ArticulationKind.DOOR:
        last = opening_trajectory(art, angle=amount, steps=1)[-1]
    else:
        last = opening_trajectory(art, steps=1, distance=amount)[-1]
    np.testing.assert_allclose(moved.handle_center, last.translation, atol=1e-9)
    # the grasp pose of the moved front is the last waypoint
    np.testing.assert_allclose(
        gripper_frame(moved.handle_pose, roll=moved.roll).matrix, last.matrix, atol=1e-9
    )
    assert moved.lever == art.lever
    back = apply_opening(moved, -amount)
    np.testing.assert_allclose(back.handle_center, art.handle_center, atol=1e-9)
    with pytest.raises(InvalidInputError) as err:
        apply_opening(art, float("nan"))
    assert err.value.argument == "opened"
    with pytest.raises(InvalidInputError) as err:
        apply_opening("door", 0.1)  # type: ignore[arg-type]
    assert err.value.argument == "articulation"


@settings(max_examples=30, deadline=None)
@given(
    x1=st.floats(-50, 330),
    y1=st.floats(-50, 250),
    w=st.floats(0.5, 200),
    h=st.floats(0.5, 200),
)
@example(x1=123.35, y1=147.39, w=0.58, h=8.86)  # a 0.58 px wide box once failed
def test_any_handle_box_gives_an_articulation_or_a_named_error(
    x1: float, y1: float, w: float, h: float
) -> None:
    frame, front, _, _ = _SCENE
    error: Exception | None = None
    try:
        art = estimate_articulation(frame, front, BBox(x1, y1, x1 + w, y1 + h))
    except (InvalidInputError, PoseError) as exc:
        error = exc
    if isinstance(error, InvalidInputError):
        assert error.argument == "handle_bbox"
    elif isinstance(error, PoseError):
        assert isinstance(error.failure, PoseFailure)
    else:
        assert art.kind in (ArticulationKind.DOOR, ArticulationKind.DRAWER)
        assert np.all(np.isfinite(art.axis))
        assert abs(float(np.linalg.norm(art.axis)) - 1.0) < 1e-9
        assert art.lever >= 0


_SCENE = _front_scene(-0.3)


def test_noisy_depth_and_a_loose_box_keep_the_handle_centre_on_the_bar(
    rng: np.random.Generator,
) -> None:
    frame, front, handle, centre = _front_scene(-0.3, handle_len=0.3)
    noisy = frame.depth + rng.normal(0.0, 0.012, frame.depth.shape).astype(np.float32)
    loose = handle.expand(margin=8.0)  # mostly front pixels: a fixed 5 mm cut is 3 cm off
    art = estimate_articulation(
        RGBDFrame(frame.rgb, noisy, frame.intrinsics, frame.T_world_camera), front, loose
    )
    assert abs(float((art.handle_center - centre) @ art.normal)) < 0.01
    assert float(np.linalg.norm(art.handle_center - centre)) < 0.015
    assert art.kind is ArticulationKind.DOOR


def test_locate_handle_from_the_front_around_the_handle_matches_the_articulation() -> None:
    frame, front, handle, centre = _front_scene(-0.3)
    art = estimate_articulation(frame, front, handle)
    around = handle.expand(3.0).clip(frame.intrinsics.width, frame.intrinsics.height)
    seen = locate_handle(frame, around, handle)
    # the bar's centre 5 cm proud of the front, like the whole-front estimate, not the front
    assert float(np.linalg.norm(seen.center - centre)) < 0.005
    assert float(np.linalg.norm(seen.center - art.handle_center)) < 0.005
    assert float(seen.normal @ art.normal) > 0.999


def test_locate_handle_reports_a_handle_outside_its_front_and_a_bad_threshold() -> None:
    frame, front, handle, _ = _front_scene(-0.3)
    elsewhere = BBox(0, 0, 10, 10)
    with pytest.raises(InvalidInputError) as err:
        locate_handle(frame, elsewhere, handle)
    assert err.value.argument == "handle_bbox"
    with pytest.raises(InvalidInputError) as err:
        locate_handle(frame, front, handle, plane_threshold=0.0)
    assert err.value.argument == "plane_threshold"
