"""Simulated world, RGB-D renderer, robot and VLM, and a loopback Spot: everything runs without hardware.

Examples:
    >>> import numpy as np
    >>> from spotlight import sim
    >>> world = sim.make_world("test_rig")
    >>> T = sim.look_at_element(world, "s1_push_single", distance=0.6)
    >>> out = sim.render(world, T, sim.default_intrinsics(), rng=np.random.default_rng(0))
    >>> [t.element_id for t in out.truth][:1]
    ['s1_push_single']
"""

from __future__ import annotations

from spotlight.sim._articulation import front_bbox, update_articulated_node
from spotlight.sim._dataset import random_wall_world, write_yolo_dataset
from spotlight.sim._models import World
from spotlight.sim._oracle import OracleArticulatedDetector
from spotlight.sim._render import RenderedFrame, SensorModel, default_intrinsics, render
from spotlight.sim._robot import SimulatedRobot
from spotlight.sim._robot_config import SimulatedRobotConfig
from spotlight.sim._scene_graph import initial_scene_graph
from spotlight.sim._spot_loopback import SpotLoopback
from spotlight.sim._views import look_at_element
from spotlight.sim._vlm import SimulatedVLM
from spotlight.sim._worlds import make_world

__all__ = [
    "OracleArticulatedDetector",
    "RenderedFrame",
    "SensorModel",
    "SimulatedRobot",
    "SimulatedRobotConfig",
    "SimulatedVLM",
    "SpotLoopback",
    "World",
    "default_intrinsics",
    "front_bbox",
    "initial_scene_graph",
    "look_at_element",
    "make_world",
    "random_wall_world",
    "render",
    "update_articulated_node",
    "write_yolo_dataset",
]
