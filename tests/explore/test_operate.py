"""Wiring discovery's default operate: Pipeline.actuate with re-localisation, remembered bases; lamp images."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from spotlight import sim
from spotlight.errors import InvalidInputError
from spotlight.explore import discover_wiring, pipeline_operate
from spotlight.explore._explorer import match_exposure
from spotlight.pipeline import Pipeline
from spotlight.robot import SE2Pose
from spotlight.scene_graph import OrientedBox


@pytest.fixture(scope="module")
def pipe() -> Pipeline:
    world = sim.make_world("apartment", seed=0)
    return Pipeline.default(vlm=sim.SimulatedVLM(world))


def test_operate_relocalises_under_drift(pipe: Pipeline) -> None:
    """With a large localisation error, the stored pose misses; re-localisation presses it."""
    results = {}
    for relocalize in (False, True):
        world = sim.make_world("apartment", seed=0)
        graph = sim.initial_scene_graph(world, seed=0)
        robot = sim.SimulatedRobot(world, seed=3, localization_noise=0.04)
        for k in range(6):  # drive around: the error accumulates
            robot.move_base(SE2Pose(1.5 + 0.2 * k, 2.0, 0.3 * k))
        sw = graph.node("sw_kitchen")
        cfg = pipe.config.model_copy(
            update={"actuate": pipe.config.actuate.model_copy(update={"relocalize": relocalize})}
        )
        operate = pipeline_operate(replace(pipe, config=cfg), graph)
        results[relocalize] = operate(robot, sw, sw.primitives[0])
        if relocalize:
            assert operate.offsets["sw_kitchen"] > 0.01  # it saw the drift
    assert not results[False].ok
    assert results[True].ok, results[True].reason


def test_unreachable_switch_is_remembered(pipe: Pipeline) -> None:
    world = sim.make_world("apartment", seed=0)
    graph = sim.initial_scene_graph(world, seed=0)
    robot = sim.SimulatedRobot(world, seed=0, image_size=(160, 120))
    sw = graph.node("sw_kitchen")
    assert sw.pose is not None
    wall = OrientedBox(sw.pose.center + 1.0 * sw.pose.normal, np.array([1.8, 8.0, 1.0]))
    operate = pipeline_operate(pipe, graph)
    operate.obstacles = (wall,)
    first = operate(robot, sw, sw.primitives[0])
    assert first.status.value == "unreachable"
    n = robot.action_count
    again = operate(robot, sw, sw.primitives[0])
    assert again.status.value == "unreachable" and robot.action_count == n


def test_match_exposure_brightens_only_the_darker() -> None:
    rng = np.random.default_rng(0)
    base = rng.integers(90, 110, (40, 40, 3)).astype(np.uint8)
    base[15:25, 15:25] = 255  # a glowing lamp in the middle
    dark = (base.astype(np.float32) * 0.8).astype(np.uint8)
    b, a = match_exposure(dark, base)
    assert a is base
    assert abs(float(np.median(b[:5])) - float(np.median(base[:5]))) <= 2
    assert (b[15:25, 15:25] >= 240).all()  # the darker image's lamp glows again


def test_discover_wiring_rejects_bad_precheck() -> None:
    world = sim.make_world("apartment", seed=0)
    graph = sim.initial_scene_graph(world, seed=0)
    robot = sim.SimulatedRobot(world, seed=0, image_size=(160, 120))
    with pytest.raises(InvalidInputError, match="precheck_threshold"):
        discover_wiring(robot, graph, sim.SimulatedVLM(world), precheck_threshold=2.0)


def test_pair_crops_centre_each_frame_on_the_lamp() -> None:
    """The reported camera pose is 20 cm off (drift): crops still centre on the lit shade."""
    from types import MethodType, SimpleNamespace

    from spotlight.explore._explorer import _Explorer, _Obs
    from spotlight.geometry import look_at
    from spotlight.types import RGBDFrame

    world = sim.make_world("apartment", seed=0)
    graph = sim.initial_scene_graph(world, seed=0, position_noise=0.0)
    lamp = next(lp for lp in world.lamps if lp.lamp_id == "lamp_living_standing")
    K = sim.default_intrinsics(320, 240)
    target = np.asarray(lamp.position)
    nominal = look_at(target + np.array([1.3, -0.9, -0.2]), target)
    ns = SimpleNamespace(
        graph=graph, search_margin=0.25, crop_size_m=None, crop_scale=1.6, min_crop_px=48
    )
    for name in ("_crop_geometry", "_lamp_region", "glow_centre", "pair_crops"):
        setattr(ns, name, MethodType(getattr(_Explorer, name), ns))
    ns._cut = _Explorer._cut
    node = graph.node("lamp_living_standing")

    def observe(on: bool, shift: float, seed: int) -> _Obs:
        i = next(k for k, lp in enumerate(world.lamps) if lp.lamp_id == lamp.lamp_id)
        world.lamps[i] = lamp.model_copy(update={"state": on})
        true = nominal.matrix.copy()
        true[:3, 3] += np.array([0.0, shift, 0.0])
        out = sim.render(world, true, K, rng=np.random.default_rng(seed))
        f = RGBDFrame(out.frame.rgb, out.frame.depth, K, nominal)  # the robot's belief
        geo = ns._crop_geometry(f, node)
        crop = _Explorer._cut(f.rgb, *geo)
        return _Obs("o", crop, True, f.rgb, ns._lamp_region(f, node), geo, f, node.id)

    off, on = observe(False, 0.0, 1), observe(True, 0.2, 2)
    cb, ca = ns.pair_crops(off, on)
    assert cb.shape == ca.shape
    h, w = ca.shape[:2]
    centre = ca[h // 2 - 3 : h // 2 + 4, w // 2 - 3 : w // 2 + 4]
    assert (centre.min(axis=2) >= 240).mean() > 0.8  # the shade, centred
    assert not (cb.min(axis=2) >= 240).any()
    on2 = observe(True, -0.12, 3)
    c1, c2 = ns.pair_crops(on, on2)
    for c in (c1, c2):
        mid = c[h // 2 - 3 : h // 2 + 4, w // 2 - 3 : w // 2 + 4]
        assert (mid.min(axis=2) >= 240).mean() > 0.8
