"""Hypothesis strategies for spotlight's core types, valid by construction, with invalid twins.

Each ``invalid_*`` twin draws the raw arguments its type must refuse with ``InvalidInputError``.

Needs ``hypothesis`` (``pip install 'spotlight[testing]'``). Every strategy is built from
hypothesis' own number strategies, so failures shrink towards small, round values.

Examples:
    >>> from hypothesis import given
    >>> @given(bboxes(within=(640, 480)))
    ... def test_box_is_inside(box):
    ...     assert 0 <= box.x1 < box.x2 <= 640
"""

from __future__ import annotations

from typing import Any

import numpy as np

from spotlight._deps import require

require("hypothesis", extra="testing")

from hypothesis import strategies as st  # noqa: E402

from spotlight.geometry import CameraIntrinsics, Transform  # noqa: E402
from spotlight.types import BBox, ElementPose, RGBDFrame  # noqa: E402

__all__ = [
    "bboxes",
    "element_poses",
    "intrinsics",
    "invalid_bboxes",
    "invalid_element_poses",
    "invalid_intrinsics",
    "invalid_rgbd_frames",
    "invalid_transforms",
    "rgbd_frames",
    "transforms",
]

_COORD = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


@st.composite
def bboxes(
    draw: st.DrawFn, *, within: tuple[float, float] | None = None, min_size: float = 1.0
) -> BBox:
    """Boxes at least ``min_size`` pixels on a side (to rounding); inside ``within`` (W, H) if given."""
    if within is None:
        x1, y1 = draw(_COORD), draw(_COORD)
        w = draw(st.floats(min_size, 1e3))
        h = draw(st.floats(min_size, 1e3))
        return BBox(x1, y1, x1 + w, y1 + h)
    width, height = within
    x1 = draw(st.floats(0.0, width - min_size))
    y1 = draw(st.floats(0.0, height - min_size))
    x2 = draw(st.floats(x1 + min_size, width))
    y2 = draw(st.floats(y1 + min_size, height))
    return BBox(x1, y1, x2, y2)


def _unit_vectors() -> st.SearchStrategy[np.ndarray]:
    """Unit 3-vectors from a direction whose largest component is not tiny."""
    component = st.floats(-1.0, 1.0)
    return (
        st.tuples(component, component, component)
        .map(np.array)
        .filter(lambda v: float(np.linalg.norm(v)) > 0.1)
        .map(lambda v: v / np.linalg.norm(v))
    )


@st.composite
def element_poses(draw: st.DrawFn, *, extent_m: float = 5.0) -> ElementPose:
    """Element poses with centres in a cube of half-side ``extent_m`` and unit normals."""
    coord = st.floats(-extent_m, extent_m)
    centre = np.array([draw(coord), draw(coord), draw(coord)])
    return ElementPose(centre, draw(_unit_vectors()))


@st.composite
def transforms(draw: st.DrawFn, *, extent_m: float = 5.0) -> Transform:
    """Rigid transforms: a rotation from a unit quaternion, a translation within ``extent_m``."""
    q = draw(
        st.tuples(*[st.floats(-1.0, 1.0)] * 4)
        .map(np.array)
        .filter(lambda v: float(np.linalg.norm(v)) > 0.1)
    )
    w, x, y, z = q / np.linalg.norm(q)
    rotation = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    coord = st.floats(-extent_m, extent_m)
    return Transform.from_rt(rotation, [draw(coord), draw(coord), draw(coord)])


@st.composite
def intrinsics(
    draw: st.DrawFn, *, max_size: tuple[int, int] = (1920, 1080), min_size: int = 8
) -> CameraIntrinsics:
    """Pinhole intrinsics of images up to ``max_size`` (width, height), fields of view 30–120°."""
    width = draw(st.integers(min_size, max_size[0]))
    height = draw(st.integers(min_size, max_size[1]))
    return CameraIntrinsics.from_fov(width, height, hfov_deg=draw(st.floats(30.0, 120.0)))


@st.composite
def rgbd_frames(
    draw: st.DrawFn, *, max_size: tuple[int, int] = (64, 48), max_depth_m: float = 5.0
) -> RGBDFrame:
    """Small registered RGB-D frames with a random pose; depth in (0.1, ``max_depth_m``] m, some 0."""
    K = draw(intrinsics(max_size=max_size))
    seed = draw(st.integers(0, 2**32 - 1))
    missing = draw(st.floats(0.0, 0.5))
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (K.height, K.width, 3), dtype=np.uint8)
    depth = rng.uniform(0.1, max_depth_m, (K.height, K.width)).astype(np.float32)
    depth[rng.random(depth.shape) < missing] = 0.0
    return RGBDFrame(rgb, depth, K, draw(transforms()))


def invalid_bboxes() -> st.SearchStrategy[tuple[float, float, float, float]]:
    """``(x1, y1, x2, y2)`` that :class:`~spotlight.types.BBox` refuses: empty, inverted, not finite."""
    bad = st.sampled_from([float("nan"), float("inf"), -float("inf")])
    inverted = st.tuples(_COORD, _COORD, _COORD, _COORD).filter(
        lambda b: not (b[0] < b[2] and b[1] < b[3])
    )
    not_finite = st.tuples(bad, _COORD, _COORD, _COORD).flatmap(
        lambda b: st.permutations(list(b)).map(lambda p: (p[0], p[1], p[2], p[3]))
    )
    return st.one_of(inverted, not_finite)


def invalid_element_poses() -> st.SearchStrategy[tuple[Any, Any]]:
    """``(center, normal)`` that :class:`~spotlight.types.ElementPose` refuses (zero, NaN, shape)."""
    good = st.just(np.array([0.0, 0.0, 1.0]))
    broken = [np.array([np.nan, 0, 1]), np.array([np.inf, 0, 0]), np.ones(2), "up"]
    bad_centre = st.sampled_from(broken)
    bad_normal = st.sampled_from([np.zeros(3), *broken])
    return st.one_of(st.tuples(good, bad_normal), st.tuples(bad_centre, good))


def invalid_intrinsics() -> st.SearchStrategy[dict[str, Any]]:
    """Keyword arguments of :class:`~spotlight.geometry.CameraIntrinsics` it refuses."""
    base = {"fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0, "width": 640, "height": 480}
    bad: dict[str, list[Any]] = {
        "fx": [0.0, -1.0, float("nan")],
        "fy": [0.0, float("inf")],
        "cx": [float("nan")],
        "width": [0, -5, 1.5],
        "height": [0, True],
    }
    cases = [{**base, key: value} for key, values in bad.items() for value in values]
    return st.sampled_from(cases)


def invalid_transforms() -> st.SearchStrategy[np.ndarray]:
    """(4, 4) arrays that :class:`~spotlight.geometry.Transform` refuses (not rigid, NaN, bad row)."""
    reflected = np.diag([1.0, 1.0, -1.0, 1.0])
    scaled = np.diag([2.0, 2.0, 2.0, 1.0])
    bad_row = np.eye(4)
    bad_row[3, 0] = 1.0
    nan = np.eye(4)
    nan[0, 3] = np.nan
    sheared = np.eye(4)
    sheared[0, 1] = 0.5
    return st.sampled_from([reflected, scaled, bad_row, nan, sheared])


def invalid_rgbd_frames() -> st.SearchStrategy[dict[str, Any]]:
    """Keyword arguments of :class:`~spotlight.types.RGBDFrame` it refuses.

    Mismatched sizes, a 3-D or boolean depth, integer depth without ``depth_scale``, a float
    colour image, a non-rigid pose.
    """
    K = CameraIntrinsics.from_fov(8, 6, hfov_deg=60)
    rgb = np.zeros((6, 8, 3), np.uint8)
    depth = np.ones((6, 8), np.float32)
    base = {"rgb": rgb, "depth": depth, "intrinsics": K, "T_world_camera": np.eye(4)}
    bad: dict[str, list[Any]] = {
        "depth": [
            np.ones((6, 7), np.float32),
            np.ones((6, 8, 1), np.float32),
            np.ones((6, 8), bool),
            np.ones((6, 8), np.uint16),
        ],
        "rgb": [np.zeros((5, 8, 3), np.uint8), np.zeros((6, 8, 3), np.float64)],
        "intrinsics": [CameraIntrinsics.from_fov(16, 12, hfov_deg=60), "K"],
        "T_world_camera": [np.diag([2.0, 2.0, 2.0, 1.0]), np.eye(3)],
    }
    return st.sampled_from([{**base, key: v} for key, values in bad.items() for v in values])
