"""Wiring discovery's default operate: Pipeline.actuate with re-localisation and remembered bases."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from spotlight import sim
from spotlight.explore import pipeline_operate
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
        robot = sim.SimulatedRobot(world, sim.SimulatedRobotConfig(localization_noise=0.04), seed=3)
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
    robot = sim.SimulatedRobot(world, sim.SimulatedRobotConfig(image_size=(160, 120)), seed=0)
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
