"""Pipeline.open: a door in the simulated apartment, with the oracle front/handle detector."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from spotlight import sim
from spotlight.errors import InvalidInputError
from spotlight.pipeline import (
    ActuateConfig,
    InteractionResult,
    OpenConfig,
    Pipeline,
    PipelineConfig,
    Stage,
)
from spotlight.robot import HAND_CAMERA, InteractionOutcome, OutcomeStatus
from spotlight.types import ElementPose


@pytest.fixture
def apartment(truth_detector):
    world = sim.make_world("apartment", seed=0)
    robot = sim.SimulatedRobot(world, seed=0)
    graph = sim.initial_scene_graph(world, seed=0, primitives=False)
    pipe = Pipeline(
        PipelineConfig(),
        truth_detector(robot),
        sim.SimulatedVLM(world, seed=0),
        sim.OracleArticulatedDetector(robot),
    )
    return world, robot, graph, pipe


@pytest.mark.slow
def test_open_swings_a_door_from_the_mapped_handle(apartment) -> None:
    world, robot, graph, pipe = apartment
    door = world.doors[0]
    handle = graph.node(door.handle_id).pose
    result = pipe.open(robot, handle)
    assert isinstance(result, InteractionResult)
    assert result.success, (result.failed_stage, result.reason)
    assert result.articulation is not None and result.articulation.kind.value == "door"
    assert math.degrees(world.door(door.door_id).angle) > 80.0  # the world really changed
    assert set(result.timings_s) == {"detection", "refinement", "interaction"}
    assert robot.counters["stow"] >= 1


def test_open_without_a_visible_handle_fails_at_detection(apartment) -> None:
    world, robot, _, pipe = apartment
    door = world.doors[0]
    above = np.asarray(world.element(door.handle_id).pose.center) + np.array([0.0, 0.0, 5.0])
    nowhere = ElementPose(above, [1.0, 0.0, 0.0])
    result = pipe.open(robot, nowhere)
    assert not result.success and result.failed_stage is Stage.DETECTION
    assert world.door(door.door_id).angle == door.angle  # nothing moved


def test_open_needs_a_detector_a_trajectory_robot_and_a_pose(apartment) -> None:
    world, robot, graph, pipe = apartment
    handle = graph.node(world.doors[0].handle_id).pose
    with pytest.raises(InvalidInputError) as err:
        dataclasses.replace(pipe, articulated_detector=None).open(robot, handle)
    assert err.value.argument == "articulated_detector"

    class NoTrajectory:
        def capture(self, camera: str): ...
        def move_base(self, pose, *, timeout_s=30.0): ...
        def move_camera(self, T, *, timeout_s=10.0): ...
        def execute(self, primitive, *, at, timeout_s=15.0): ...
        def stow(self) -> InteractionOutcome:
            return InteractionOutcome(OutcomeStatus.SUCCESS)

    with pytest.raises(InvalidInputError) as err:
        pipe.open(NoTrajectory(), handle)  # type: ignore[arg-type]
    assert err.value.argument == "robot"
    with pytest.raises(InvalidInputError) as err:
        pipe.open(robot, np.zeros(3))
    assert err.value.argument == "target"


@pytest.mark.parametrize(
    ("config", "field", "value"),
    [
        (ActuateConfig, "stand_off", 0.0),
        (ActuateConfig, "max_base_tries", 0),
        (ActuateConfig, "max_normal_deg", 120.0),
        (OpenConfig, "angle", 4.0),
        (OpenConfig, "steps", 0),
        (OpenConfig, "handle_context", 1.0),
    ],
)
def test_configs_reject_impossible_values(config, field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        config(**{field: value})


def test_oracle_detects_only_the_last_capture(apartment) -> None:
    _, robot, _, pipe = apartment
    robot.capture(HAND_CAMERA)
    with pytest.raises(InvalidInputError) as err:
        pipe.articulated_detector.detect(np.zeros((4, 4, 3), np.uint8))
    assert err.value.argument == "rgb"
