"""RGB-D frames of a wall with a protruding knob, from spotlight.testing's analytic ray caster."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from spotlight.geometry import CameraIntrinsics
from spotlight.testing._raycast import WALL_NORMAL, Box, camera_facing, image_box, render, to_world
from spotlight.types import BBox, ElementPose, RGBDFrame

WallFactory = Callable[..., tuple[RGBDFrame, BBox, ElementPose]]


def render_wall(
    *,
    half_size: float = 0.04,
    knob_radius: float = 0.0,
    knob_height: float = 0.0,
    noise: float = 0.0,
    dropout: float = 0.0,
    rng: np.random.Generator | None = None,
) -> tuple[RGBDFrame, BBox, ElementPose]:
    """A wall seen from 0.36 m, 8° off its normal (a disc ``knob_height`` proud in the middle),
    the box of a flush square plate of half-size ``half_size`` around the centre, and the truth
    (the wall's point at the centre, its normal). ``noise`` (m) and ``dropout`` (a fraction of
    pixels set to 0) perturb the depth."""
    K = CameraIntrinsics.from_fov(320, 240, hfov_deg=60)
    centre = to_world(np.zeros(3))
    T = camera_facing(0.36, 8.0, centre)
    gen = rng if rng is not None else np.random.default_rng(0)
    knob = [Box(knob_radius, knob_radius, knob_height, round=True)] if knob_height > 0 else []
    frame = render(knob, T, K, "ideal", gen)
    depth = frame.depth.astype(np.float64)
    if noise > 0:
        depth = depth + gen.normal(0.0, noise, depth.shape)
    if dropout > 0:
        depth = np.where(gen.random(depth.shape) < dropout, 0.0, depth)
    plate = image_box(Box(half_size, half_size, 0.0), T, K)
    truth = ElementPose(centre, WALL_NORMAL.copy())
    return RGBDFrame(frame.rgb, depth.astype(np.float32), K, T), plate, truth


@pytest.fixture
def intrinsics() -> CameraIntrinsics:
    return CameraIntrinsics.from_fov(320, 240, hfov_deg=60)


@pytest.fixture
def make_wall() -> WallFactory:
    return render_wall
