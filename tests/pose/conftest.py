"""Synthetic RGB-D frames of a wall with a protruding knob, ray-cast analytically."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from spotlight.geometry import CameraIntrinsics, Transform, look_at
from spotlight.types import BBox, ElementPose, RGBDFrame

WallFactory = Callable[..., tuple[RGBDFrame, BBox, ElementPose]]


def render_wall(
    pose: ElementPose,
    T_world_camera: Transform,
    K: CameraIntrinsics,
    *,
    half_size: float = 0.04,
    knob_radius: float = 0.0,
    knob_height: float = 0.0,
    noise: float = 0.0,
    dropout: float = 0.0,
    rng: np.random.Generator | None = None,
) -> tuple[RGBDFrame, BBox]:
    """Depth of the plane through ``pose`` (plus a disc ``knob_height`` in front), and the box of a
    square plate of half-size ``half_size`` around the centre."""
    H, W = K.height, K.width
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    d_cam = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], axis=-1)
    T_cw = T_world_camera.inverse()
    n_c = T_cw.rotate(pose.normal)
    c_c = T_cw.apply(pose.center)
    denom = d_cam @ n_c
    z = (c_c @ n_c) / denom
    if knob_height > 0:
        zk = ((c_c + knob_height * n_c) @ n_c) / denom
        hit = d_cam * zk[..., None]
        off = hit - (c_c + knob_height * n_c)
        radial = np.linalg.norm(off - (off @ n_c)[..., None] * n_c, axis=-1)
        z = np.where(radial <= knob_radius, zk, z)
    gen = rng if rng is not None else np.random.default_rng(0)
    if noise > 0:
        z = z + gen.normal(0.0, noise, z.shape)
    if dropout > 0:
        z = np.where(gen.random(z.shape) < dropout, 0.0, z)
    # plate box: project the plate corners
    from spotlight.geometry import orthonormal_basis

    lat, ver, _ = orthonormal_basis(pose.normal)
    corners = np.array(
        [pose.center + a * half_size * lat + b * half_size * ver for a in (-1, 1) for b in (-1, 1)]
    )
    uv = K.project(T_cw.apply(corners))
    box = BBox(uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max())
    frame = RGBDFrame(np.zeros((H, W, 3), np.uint8), z.astype(np.float32), K, T_world_camera)
    return frame, box


@pytest.fixture
def intrinsics() -> CameraIntrinsics:
    return CameraIntrinsics.from_fov(320, 240, hfov_deg=60)


@pytest.fixture
def wall_pose() -> ElementPose:
    return ElementPose(np.array([1.0, 0.5, 1.1]), np.array([-1.0, 0.0, 0.0]))


@pytest.fixture
def make_wall(intrinsics: CameraIntrinsics, wall_pose: ElementPose) -> WallFactory:
    def factory(
        *, eye_offset: tuple[float, float, float] = (-0.35, 0.03, -0.05), **kw: object
    ) -> tuple[RGBDFrame, BBox, ElementPose]:
        eye = wall_pose.center + np.asarray(eye_offset)
        T = look_at(eye, wall_pose.center)
        frame, box = render_wall(wall_pose, T, intrinsics, **kw)  # type: ignore[arg-type]
        return frame, box, wall_pose

    return factory
