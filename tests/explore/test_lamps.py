"""The pure lamp-image functions: crops, glow centre, exposure, view occlusion."""

from __future__ import annotations

import numpy as np
import pytest

from spotlight import sim
from spotlight.explore._lamps import (
    LampShot,
    crop_geometry,
    cut_square,
    exposure_gain,
    match_exposure,
    pair_crops,
    shoot_lamp,
    view_shows_lamp,
)
from spotlight.geometry import CameraIntrinsics, look_at
from spotlight.scene_graph import SceneNode
from spotlight.types import RGBDFrame

K = CameraIntrinsics.from_fov(64, 48, hfov_deg=60)


def _frame(rgb: np.ndarray, depth: float = 3.0, eye: tuple[float, ...] = (0, 0, 1)) -> RGBDFrame:
    T = look_at(np.array(eye, float), np.array([0.0, 2.0, 1.0]))
    return RGBDFrame(rgb, np.full(rgb.shape[:2], depth, np.float32), K, T)


def test_match_exposure_brightens_only_the_darker() -> None:
    rng = np.random.default_rng(0)
    base = rng.integers(90, 110, (40, 40, 3)).astype(np.uint8)
    base[15:25, 15:25] = 255  # a glowing lamp in the middle
    dark = (base.astype(np.float32) * 0.8).astype(np.uint8)
    b, a = match_exposure(dark, base)
    assert a is base
    assert abs(float(np.median(b[:5])) - float(np.median(base[:5]))) <= 2
    assert (b[15:25, 15:25] >= 240).all()  # the darker image's lamp glows again
    same_b, same_a = match_exposure(dark, base, gain=1.0)
    assert same_b is dark
    assert same_a is base


def test_cut_square_stays_inside_the_image() -> None:
    rgb = np.arange(48 * 64 * 3, dtype=np.uint8).reshape(48, 64, 3)
    crop = cut_square(rgb, 1.0, 1.0, 10.0)
    assert crop.shape == (21, 21, 3)
    np.testing.assert_array_equal(crop, rgb[:21, :21])
    assert cut_square(rgb, 30, 20, 2.0) is rgb  # under 8 px: the whole image


def test_crop_geometry_scales_with_distance_and_box() -> None:
    lamp = SceneNode("l", "lamp", [0.0, 2.0, 1.0])
    f = _frame(np.zeros((48, 64, 3), np.uint8))
    u, v, half = crop_geometry(f, lamp, crop_size_m=0.4, crop_scale=1.6, min_crop_px=4)  # type: ignore[misc]
    assert (u, v) == pytest.approx((K.cx, K.cy))
    assert half == pytest.approx(K.fx * 0.4 / 2 / 2.0)
    geo = crop_geometry(f, lamp, crop_size_m=0.01, crop_scale=1.6, min_crop_px=30)
    assert geo is not None
    assert geo[2] == 15  # at least min_crop_px
    behind = _frame(np.zeros((48, 64, 3), np.uint8), eye=(0, 4, 1))
    behind = RGBDFrame(
        behind.rgb, behind.depth, K, look_at(np.array([0, 4.0, 1]), np.array([0, 6.0, 1]))
    )
    assert crop_geometry(behind, lamp, crop_size_m=None, crop_scale=1.6, min_crop_px=4) is None


def test_view_shows_lamp_uses_depth_at_the_lamp() -> None:
    lamp = SceneNode("l", "lamp", [0.0, 2.0, 1.0])
    rgb = np.zeros((48, 64, 3), np.uint8)
    assert view_shows_lamp(_frame(rgb, depth=2.5), lamp)  # the wall behind the lamp
    assert not view_shows_lamp(_frame(rgb, depth=1.0), lamp)  # something in front of it
    assert not view_shows_lamp(_frame(rgb, depth=0.0), lamp)  # facing nothing


def test_exposure_gain_from_outside_the_region() -> None:
    lamp = SceneNode("l", "lamp", [0.0, 2.0, 1.0])
    dim = np.full((48, 64, 3), 100, np.uint8)
    bright = np.full((48, 64, 3), 120, np.uint8)
    kw = {"crop_size_m": None, "crop_scale": 1.6, "min_crop_px": 8, "search_margin": 0.25}
    b, a = shoot_lamp(_frame(dim), lamp, **kw), shoot_lamp(_frame(bright), lamp, **kw)  # type: ignore[arg-type]
    assert exposure_gain(b, a) == pytest.approx(1.2)
    white = shoot_lamp(_frame(np.full((48, 64, 3), 250, np.uint8)), lamp, **kw)  # type: ignore[arg-type]
    assert exposure_gain(white, a) is None  # all clipped: nothing to measure


def test_pair_crops_centre_each_frame_on_the_lamp() -> None:
    """The reported camera pose is 20 cm off (drift): crops still centre on the lit shade."""
    world = sim.make_world("apartment", seed=0)
    graph = sim.initial_scene_graph(world, seed=0, position_noise=0.0)
    lamp = next(lp for lp in world.lamps if lp.lamp_id == "lamp_living_standing")
    Ks = sim.default_intrinsics(320, 240)
    target = np.asarray(lamp.position)
    nominal = look_at(target + np.array([1.3, -0.9, -0.2]), target)
    node = graph.node("lamp_living_standing")
    margin = 0.25

    def observe(on: bool, shift: float, seed: int) -> LampShot:
        i = next(k for k, lp in enumerate(world.lamps) if lp.lamp_id == lamp.lamp_id)
        world.lamps[i] = lamp.model_copy(update={"state": on})
        true = nominal.matrix.copy()
        true[:3, 3] += np.array([0.0, shift, 0.0])
        out = sim.render(world, true, Ks, rng=np.random.default_rng(seed))
        f = RGBDFrame(out.frame.rgb, out.frame.depth, Ks, nominal)  # the robot's belief
        return shoot_lamp(
            f, node, crop_size_m=None, crop_scale=1.6, min_crop_px=48, search_margin=margin
        )

    off, on = observe(False, 0.0, 1), observe(True, 0.2, 2)
    cb, ca = pair_crops(off, on, node, search_margin=margin)
    assert cb.shape == ca.shape
    h, w = ca.shape[:2]
    centre = ca[h // 2 - 3 : h // 2 + 4, w // 2 - 3 : w // 2 + 4]
    assert (centre.min(axis=2) >= 240).mean() > 0.8  # the shade, centred
    assert not (cb.min(axis=2) >= 240).any()
    on2 = observe(True, -0.12, 3)
    c1, c2 = pair_crops(on, on2, node, search_margin=margin)
    for c in (c1, c2):
        mid = c[h // 2 - 3 : h // 2 + 4, w // 2 - 3 : w // 2 + 4]
        assert (mid.min(axis=2) >= 240).mean() > 0.8
