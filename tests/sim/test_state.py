"""Simulator snapshots: save the state a run changed, restore it into a fresh world."""

from __future__ import annotations

import json

import numpy as np
import pytest

from spotlight.errors import InvalidInputError
from spotlight.sim import (
    SimulatedRobot,
    SimulatedVLM,
    make_world,
)
from spotlight.sim._state import restore_sim_state, sim_state


def test_snapshot_round_trip_restores_world_robot_and_noise() -> None:
    world = make_world("test_rig", seed=0)
    robot = SimulatedRobot(world, seed=3)
    vlm = SimulatedVLM(world, seed=3)
    button = world.switches[0].buttons[0]
    toggled = world.operate_button(button.button_id, not button.state)
    if world.doors:
        world.set_door_angle(world.doors[0].door_id, 0.5)
    robot.stow()
    vlm._rng.random()
    snap = json.loads(json.dumps(sim_state(world, robot, vlm)))  # JSON-ready

    fresh = make_world("test_rig", seed=0)
    robot2 = SimulatedRobot(fresh, seed=3)
    vlm2 = SimulatedVLM(fresh, seed=3)
    restore_sim_state(snap, fresh, robot2, vlm2)
    assert fresh.state_key() == world.state_key()
    for lamp_id in toggled:
        assert fresh.lamp(lamp_id).state == world.lamp(lamp_id).state
    assert robot2.counters == robot.counters
    assert robot2.sim_time_s == robot.sim_time_s
    np.testing.assert_allclose(robot2.T_world_camera.matrix, robot.T_world_camera.matrix)
    np.testing.assert_allclose(robot2.true_T_world_camera.matrix, robot.true_T_world_camera.matrix)
    assert robot2._rng.random() == robot._rng.random()  # the same noise from here on
    assert vlm2._rng.random() == vlm._rng.random()


def test_snapshot_of_another_world_is_refused() -> None:
    snap = sim_state(make_world("test_rig", seed=0))
    with pytest.raises(InvalidInputError, match="another world"):
        restore_sim_state(snap, make_world("apartment", seed=0))
    with pytest.raises(InvalidInputError, match="version"):
        restore_sim_state({"version": 99}, make_world("test_rig", seed=0))
    world = make_world("test_rig", seed=0)
    with pytest.raises(InvalidInputError, match="robot"):
        restore_sim_state(snap, world, SimulatedRobot(world))
