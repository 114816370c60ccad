"""The adaptive ray caster gives the same first hits as one ray per pixel, with fewer rays."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spotlight import sim
from spotlight.geometry import CameraIntrinsics, Transform, look_at
from spotlight.sim._dataset import random_wall_world
from spotlight.sim._raycast import _outline_cells, _outline_pixels, cast_image
from spotlight.sim._scene import Scene, build_scene
from spotlight.sim._views import random_camera_pose


def _poses(world: sim.World, n: int, seed: int) -> list[Transform]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        e = world.switches[int(rng.integers(len(world.switches)))]
        out.append(
            random_camera_pose(e.center, e.normal, rng, distance=(0.3, 2.5), max_angle_deg=60)
        )
    return out


def _compare(scene: Scene, T: np.ndarray, K: CameraIntrinsics, *, coplanar: bool = False) -> float:
    """Checks adaptive vs per-pixel casting; returns the adaptive rays per pixel.

    Where two faces are hit at the same depth (a pixel centre on a shared edge, or coplanar
    overlapping faces with ``coplanar``), either answer is right.
    """
    a = cast_image(scene, T, K)
    b = cast_image(scene, T, K, stride=1)
    assert a.tri.shape == b.tri.shape == (K.height, K.width)
    assert b.rays == K.width * K.height
    fa, fb = scene.face_of_tri[a.tri], scene.face_of_tri[b.tri]
    diff = fa != fb
    if not coplanar:
        assert diff.mean() < 1e-3
    both = ~diff & (fb >= 0)
    rel = np.abs(a.inv_z - b.inv_z) / np.maximum(b.inv_z, 1e-12)
    assert rel[both].max(initial=0.0) < 1e-4
    assert rel[diff].max(initial=0.0) < 1e-4
    assert np.all(a.inv_z[fb < 0] == 0)
    return float(a.rays / (K.width * K.height))


@pytest.mark.parametrize("name", ["test_rig", "apartment"])
def test_adaptive_cast_matches_one_ray_per_pixel(name: str) -> None:
    world = sim.make_world(name)
    scene = build_scene(world)
    K = sim.default_intrinsics(320, 240)
    fractions = [_compare(scene, T.matrix, K) for T in _poses(world, 6, 1)]
    assert np.mean(fractions) < 0.6  # the point of it


def test_adaptive_cast_matches_at_640_and_on_a_random_wall() -> None:
    rng = np.random.default_rng(5)
    world = random_wall_world(rng)
    scene = build_scene(world)
    K = sim.default_intrinsics(640, 480)
    T = random_camera_pose(world.switches[0].center, (1.0, 0.0, 0.0), rng)
    assert _compare(scene, T.matrix, K) < 0.5


def test_adaptive_cast_inside_geometry_and_at_the_sky() -> None:
    world = sim.make_world("test_rig")
    scene = build_scene(world)
    K = sim.default_intrinsics(160, 120)
    e = world.switches[0]
    c, n = np.asarray(e.center), np.asarray(e.normal)
    # inside the casing, where the buttons' back faces lie on the casing's front face
    inside = look_at(c - 0.003 * n, c + n + np.array([0.0, 0.0, 0.3]))
    _compare(scene, inside.matrix, K, coplanar=True)
    sky = look_at(np.array([3.0, 0.0, 1.5]), np.array([3.0, 5.0, 9.0]))
    assert _compare(scene, sky.matrix, K) < 0.1


def _cells_met(a: np.ndarray, b: np.ndarray, s: int, shape: tuple[int, int]) -> np.ndarray:
    """Cells whose closed square [i s, (i+1) s] × [j s, (j+1) s] meets segment ab (exact)."""
    jj, ii = np.mgrid[0 : shape[0], 0 : shape[1]].astype(float)
    lo = np.stack([ii * s, jj * s])
    hi = lo + s
    d = b - a
    t0 = np.zeros(shape)
    t1 = np.ones(shape)
    ok = np.ones(shape, bool)
    for k in range(2):
        if abs(d[k]) < 1e-12:
            ok &= (a[k] >= lo[k]) & (a[k] <= hi[k])
        else:
            ta, tb = (lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]
            t0 = np.maximum(t0, np.minimum(ta, tb))
            t1 = np.minimum(t1, np.maximum(ta, tb))
    return ok & (t0 <= t1)


_coord = st.floats(-6.0, 70.0, allow_nan=False)
_delta = st.floats(-40.0, 40.0, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(_coord, _coord, _delta, _delta, st.sampled_from([2, 4, 8, 16]))
def test_outline_cells_cover_every_cell_a_segment_meets(
    x: float, y: float, dx: float, dy: float, s: int
) -> None:
    a, b = np.array([x, y]), np.array([x + dx, y + dy])
    shape = (64 // s, 64 // s)
    marked = _outline_cells(np.array([[a, b]]), s, shape) != 0
    assert not np.any(_cells_met(a, b, s, shape) & ~marked)


@settings(max_examples=150, deadline=None)
@given(_coord, _coord, _delta, _delta)
def test_outline_pixels_cover_every_pixel_within_one_pixel(
    x: float, y: float, dx: float, dy: float
) -> None:
    a, b = np.array([x, y]), np.array([x + dx, y + dy])
    marked = _outline_pixels(np.array([[a, b]]), (48, 64)) != 0
    yy, xx = np.mgrid[0:48, 0:64].astype(float)
    d = b - a
    t = np.clip(((xx - a[0]) * d[0] + (yy - a[1]) * d[1]) / max(d @ d, 1e-18), 0.0, 1.0)
    dist = np.hypot(xx - a[0] - t * d[0], yy - a[1] - t * d[1])
    assert not np.any((dist <= 1.0) & ~marked)


def test_render_is_deterministic_and_follows_lighting() -> None:
    world = sim.make_world("test_rig")
    K = sim.default_intrinsics(320, 240)
    T = sim.look_at_element(world, world.switches[4].element_id, distance=0.8, yaw_deg=20)
    a = sim.render(world, T, K, rng=np.random.default_rng(3))
    b = sim.render(world, T, K, rng=np.random.default_rng(3))
    assert np.array_equal(a.frame.rgb, b.frame.rgb)
    assert np.array_equal(a.frame.depth, b.frame.depth)
    ambient = world.ambient
    world.ambient = ambient * 0.5  # a lighting change refreshes the cached scene tables
    darker = sim.render(world, T, K, rng=np.random.default_rng(3))
    world.ambient = ambient
    again = sim.render(world, T, K, rng=np.random.default_rng(3))
    assert darker.frame.rgb.mean() < a.frame.rgb.mean() - 5
    assert np.array_equal(again.frame.rgb, a.frame.rgb)
    assert np.array_equal(darker.instance, a.instance)
