"""The loopback Spot's hand cameras: a 640×480 colour image and a 224×171 time-of-flight depth image.

Both are rendered by the simulator from the hand's *true* pose. The depth camera has its own
pose (1.5 cm beside the colour camera) and its own low resolution; the depth *registered to the
colour camera* (``hand_depth_in_hand_color_frame``) is made as the robot makes it: every
time-of-flight sample is moved into the colour camera's frame and splatted onto the colour
pixels it covers (nearest surface wins), so it has the colour image's size, holes where the
depth camera saw nothing or was occluded, and no depth outside the depth camera's view.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spotlight._typing import ImageU8, Mat4
from spotlight.geometry import CameraIntrinsics
from spotlight.sim._models import World
from spotlight.sim._render import SensorModel, render
from spotlight.sim._spot_loopback_geometry import T_WR1_COLOR, T_WR1_TOF

__all__ = ["DEPTH_SCALE", "TOF_INTRINSICS", "HandShot", "register_depth", "shoot_hand"]

DEPTH_SCALE = 1000.0
"""Depth units per metre of the U16 depth images (``ImageSource.depth_scale``)."""

TOF_INTRINSICS = CameraIntrinsics(190.0, 190.0, 111.5, 85.5, 224, 171)
"""The hand time-of-flight camera: 224×171 pixels, about 61° × 48°."""

T_COLOR_TOF: Mat4 = np.linalg.inv(T_WR1_COLOR) @ T_WR1_TOF


@dataclass(frozen=True, slots=True)
class HandShot:
    """One hand capture.

    Attributes:
        rgb: (480, 640, 3) uint8 colour image.
        registered: (480, 640) uint16 depth registered to the colour camera, ``DEPTH_SCALE``
            units per metre, 0 = no return.
        tof: (171, 224) uint16 depth in the depth camera's own frame, same units.
    """

    rgb: ImageU8
    registered: np.ndarray
    tof: np.ndarray


def _units(depth_m: np.ndarray) -> np.ndarray:
    z = np.where(np.isfinite(depth_m) & (depth_m > 0), depth_m, 0.0)
    return np.clip(np.round(z * DEPTH_SCALE), 0, 65535).astype(np.uint16)


def register_depth(
    tof_m: np.ndarray, K_tof: CameraIntrinsics, K_color: CameraIntrinsics, T_color_tof: Mat4
) -> np.ndarray:
    """(H, W) float32 depth (m) in the colour camera from a time-of-flight depth image.

    Args:
        tof_m: (h, w) float32 depth of the depth camera, metres, 0 = no return.
        K_tof: Its intrinsics.
        K_color: The colour camera's intrinsics (the output's size).
        T_color_tof: (4, 4) the depth camera in the colour camera's frame.
    """
    v, u = np.nonzero(tof_m > 0)
    z = tof_m[v, u].astype(np.float64)
    pts = np.stack([(u - K_tof.cx) / K_tof.fx * z, (v - K_tof.cy) / K_tof.fy * z, z], axis=1)
    pc = pts @ T_color_tof[:3, :3].T + T_color_tof[:3, 3]
    zc = pc[:, 2]
    keep = zc > 1e-3
    pc, zc = pc[keep], zc[keep]
    uc = K_color.fx * pc[:, 0] / zc + K_color.cx
    vc = K_color.fy * pc[:, 1] / zc + K_color.cy
    # each sample covers about (fx_color / fx_tof) * (z_tof / z_color) colour pixels
    half = int(np.ceil(0.5 * K_color.fx / K_tof.fx))
    W, H = K_color.width, K_color.height
    out = np.full(H * W, np.inf)
    ui, vi = np.round(uc).astype(np.int64), np.round(vc).astype(np.int64)
    for dv in range(-half, half + 1):
        for du in range(-half, half + 1):
            uu, vv = ui + du, vi + dv
            ok = (uu >= 0) & (uu < W) & (vv >= 0) & (vv < H)
            np.minimum.at(out, vv[ok] * W + uu[ok], zc[ok])
    out[~np.isfinite(out)] = 0.0
    return out.reshape(H, W).astype(np.float32)


def shoot_hand(
    world: World,
    T_true_color: Mat4,
    K_color: CameraIntrinsics,
    *,
    rng: np.random.Generator,
    sensor: SensorModel,
    timestamp: float,
) -> HandShot:
    """Render one hand capture from the colour camera's true pose ``T_true_color`` (world frame)."""
    color = render(
        world, T_true_color, K_color, rng=rng, sensor=sensor, timestamp=timestamp, with_depth=False
    )
    tof = render(
        world, T_true_color @ T_COLOR_TOF, TOF_INTRINSICS, rng=rng, sensor=sensor,
        timestamp=timestamp,
    ).frame.depth  # fmt: skip
    registered = register_depth(tof, TOF_INTRINSICS, K_color, T_COLOR_TOF)
    return HandShot(color.frame.rgb, _units(registered), _units(tof))
