from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from spotlight.errors import InvalidInputError
from spotlight.geometry import (
    CameraIntrinsics,
    Transform,
    as_transform,
    intersect_ray_plane,
    look_at,
    orthonormal_basis,
    plane_from_points,
    points_from_depth,
    project_to_rotation,
    rotation_about_axis,
    transform_from_rt,
)

quats = arrays(np.float64, 4, elements=st.floats(-1, 1)).filter(lambda q: np.linalg.norm(q) > 1e-3)
vec3 = arrays(np.float64, 3, elements=st.floats(-10, 10))


def _T(
    q: np.ndarray, t: np.ndarray, parent: str | None = None, child: str | None = None
) -> Transform:
    return Transform(transform_from_rt(Rotation.from_quat(q).as_matrix(), t), parent, child)


@given(q=quats, t=vec3)
def test_inverse_roundtrip(q: np.ndarray, t: np.ndarray) -> None:
    T = _T(q, t)
    np.testing.assert_allclose((T @ T.inverse()).matrix, np.eye(4), atol=1e-9)
    np.testing.assert_allclose((T.inverse() @ T).matrix, np.eye(4), atol=1e-9)


@given(q1=quats, t1=vec3, q2=quats, t2=vec3, q3=quats, t3=vec3)
def test_composition_is_associative(q1, t1, q2, t2, q3, t3) -> None:
    a, b, c = _T(q1, t1), _T(q2, t2), _T(q3, t3)
    np.testing.assert_allclose(((a @ b) @ c).matrix, (a @ (b @ c)).matrix, atol=1e-9)


@given(q=quats, t=vec3, p=arrays(np.float64, (5, 3), elements=st.floats(-5, 5)))
def test_apply_matches_homogeneous_product(q, t, p) -> None:
    T = _T(q, t)
    homo = np.c_[p, np.ones(len(p))] @ T.matrix.T
    np.testing.assert_allclose(T @ p, homo[:, :3], atol=1e-9)
    np.testing.assert_allclose(T @ p[0], homo[0, :3], atol=1e-9)


def test_frame_names_are_checked_when_composing() -> None:
    T_world_body = Transform.identity("world", "body")
    T_body_camera = Transform.identity("body", "camera")
    assert (T_world_body @ T_body_camera).child == "camera"
    with pytest.raises(InvalidInputError) as err:
        T_body_camera @ T_world_body
    assert err.value.argument == "other"
    inv = T_world_body.inverse()
    assert (inv.parent, inv.child) == ("body", "world")


@pytest.mark.parametrize(
    ("matrix", "message"),
    [
        (np.full((4, 4), np.nan), "finite"),
        (np.diag([1.0, 1.0, 1.0]), "shape"),
        (np.diag([1.0, 1.0, -1.0, 1.0]), "reflection"),
        (np.diag([1.1, 1.0, 1.0, 1.0]), "orthonormal"),
        (np.r_[np.eye(4)[:3], [[0.0, 0.0, 1.0, 1.0]]], "last row"),
        ("not a matrix", "numeric"),
    ],
    ids=["nan", "wrong-shape", "det-minus-one", "scaled", "bad-last-row", "string"],
)
def test_transform_rejects_non_rigid(matrix, message) -> None:
    with pytest.raises(InvalidInputError, match=message) as info:
        Transform(matrix)
    assert info.value.argument == "matrix"


def test_barely_non_orthonormal_is_rejected_and_projection_fixes_it() -> None:
    R = rotation_about_axis([0, 0, 1], 0.3)
    noisy = R + 1e-4 * np.random.default_rng(0).standard_normal((3, 3))
    with pytest.raises(InvalidInputError):
        Transform.from_rt(noisy, np.zeros(3))
    fixed = project_to_rotation(noisy)
    T = Transform.from_rt(fixed, np.zeros(3))
    np.testing.assert_allclose(T.rotation, R, atol=1e-3)
    assert np.linalg.det(project_to_rotation(-np.eye(3))) == pytest.approx(1.0)


def test_as_transform_names_the_argument() -> None:
    with pytest.raises(InvalidInputError) as info:
        as_transform(np.zeros((4, 4)), "T_world_camera")
    assert info.value.argument == "T_world_camera"
    T = Transform.identity()
    assert as_transform(T) is T
    assert np.asarray(T).shape == (4, 4)


def test_transform_matrix_is_read_only_and_hashable() -> None:
    T = Transform.identity()
    with pytest.raises(ValueError, match="read-only"):
        T.matrix[0, 0] = 2.0
    assert hash(T) == hash(Transform.identity())
    assert T == Transform.identity()
    assert T != Transform.identity("world", "camera")


@given(
    uv=arrays(np.float64, (10, 2), elements=st.floats(0, 639)),
    z=arrays(np.float64, 10, elements=st.floats(0.05, 20)),
)
def test_project_unproject_roundtrip(uv, z) -> None:
    cam = CameraIntrinsics(500.0, 510.0, 320.0, 240.0, 640, 480)
    pts = cam.unproject(uv, z)
    np.testing.assert_allclose(cam.project(pts), uv, atol=1e-6)
    rays = cam.rays(uv)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0)
    np.testing.assert_allclose(np.cross(rays, pts), 0.0, atol=1e-9)


def test_points_behind_camera_project_to_nan() -> None:
    cam = CameraIntrinsics.from_fov(640, 480, hfov_deg=60)
    uv = cam.project([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    assert np.isnan(uv[0]).all()
    np.testing.assert_allclose(uv[1], [320.0, 240.0])


def test_intrinsics_scaling_matches_resize_convention() -> None:
    cam = CameraIntrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    half = cam.scaled(0.5)
    assert (half.width, half.height) == (320, 240)
    assert half.cx == pytest.approx(159.5)
    np.testing.assert_allclose(cam.resized(1280, 960).K[0], [1000.0, 0.0, 639.5])
    np.testing.assert_allclose(CameraIntrinsics.from_matrix(cam.K, 640, 480).K, cam.K)


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"fx": 0.0}, "fx"),
        ({"fy": -1.0}, "fy"),
        ({"cx": float("nan")}, "cx"),
        ({"width": 0}, "width"),
        ({"height": 2.5}, "height"),
    ],
    ids=["fx-zero", "fy-negative", "cx-nan", "width-zero", "height-float"],
)
def test_intrinsics_reject_bad_values(kwargs, argument) -> None:
    base = {"fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0, "width": 640, "height": 480}
    with pytest.raises(InvalidInputError) as info:
        CameraIntrinsics(**{**base, **kwargs})
    assert info.value.argument == argument


def test_from_fov_rejects_impossible_angles() -> None:
    with pytest.raises(InvalidInputError) as err:
        CameraIntrinsics.from_fov(640, 480, hfov_deg=180)
    assert err.value.argument == "hfov_deg"


def test_points_from_depth_drops_missing_and_matches_unproject() -> None:
    cam = CameraIntrinsics(100.0, 100.0, 2.0, 1.0, 4, 3)
    depth = np.full((3, 4), 2.0, np.float32)
    depth[0, 0] = 0
    depth[1, 1] = np.nan
    pts = points_from_depth(depth, cam.K)
    assert pts.shape == (10, 3)
    np.testing.assert_allclose(pts[-1], cam.unproject([[3.0, 2.0]], [2.0])[0])
    assert points_from_depth(depth, cam.K, stride=2).shape == (3, 3)
    with pytest.raises(InvalidInputError) as err:
        points_from_depth(depth, cam.K, stride=0)
    assert err.value.argument == "stride"
    with pytest.raises(InvalidInputError) as err:
        points_from_depth(np.ones(3), cam.K)
    assert err.value.argument == "depth"


def test_look_at_points_optical_axis_at_target_with_image_down_along_minus_up() -> None:
    T = look_at([1.0, 2.0, 1.5], [3.0, 2.0, 1.0])
    z_cam = T.rotation[:, 2]
    d = np.array([2.0, 0.0, -0.5])
    np.testing.assert_allclose(z_cam, d / np.linalg.norm(d))
    assert T.rotation[:, 1] @ np.array([0.0, 0.0, 1.0]) < 0
    # straight down still works
    T2 = look_at([0, 0, 2], [0, 0, 0])
    np.testing.assert_allclose(T2.rotation[:, 2], [0, 0, -1], atol=1e-12)
    with pytest.raises(InvalidInputError) as err:
        look_at([0, 0, 0], [0, 0, 0])
    assert err.value.argument == "target"


@settings(max_examples=50)
@given(
    n=arrays(np.float64, 3, elements=st.floats(-1, 1)).filter(lambda v: np.linalg.norm(v) > 1e-2)
)
def test_orthonormal_basis_is_right_handed(n) -> None:
    lateral, vertical, normal = orthonormal_basis(n)
    R = np.stack([lateral, vertical, normal], axis=1)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_orthonormal_basis_on_a_wall_has_vertical_up() -> None:
    lateral, vertical, _ = orthonormal_basis([1.0, 0.0, 0.0])
    np.testing.assert_allclose(vertical, [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(lateral, [0, 1, 0], atol=1e-12)


def test_rotation_about_axis_rotates_by_the_right_hand_rule() -> None:
    R = rotation_about_axis([0, 0, 2.0], np.pi / 2)
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    with pytest.raises(InvalidInputError) as err:
        rotation_about_axis([0, 0, 0], 1.0)
    assert err.value.argument == "axis"


def test_plane_from_points_and_ray_intersection() -> None:
    pts = np.array([[0, 0, 1.0], [1, 0, 1.0], [0, 1, 1.0], [1, 1, 1.0]])
    n, d = plane_from_points(pts)
    assert abs(n[2]) == pytest.approx(1.0)
    hit = intersect_ray_plane([0.2, 0.3, 0.0], [0, 0, 1.0], n, d)
    assert hit is not None
    np.testing.assert_allclose(hit, [0.2, 0.3, 1.0])
    assert intersect_ray_plane([0, 0, 0.0], [1.0, 0, 0], n, d) is None
    assert intersect_ray_plane([0, 0, 2.0], [0, 0, 1.0], n, d) is None
    with pytest.raises(InvalidInputError) as err:
        plane_from_points([[0, 0, 0], [1, 1, 1], [2, 2, 2.0]])
    assert err.value.argument == "points"  # collinear
    with pytest.raises(InvalidInputError) as err:
        plane_from_points(pts[:2])
    assert err.value.argument == "points"
