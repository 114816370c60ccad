"""The Pipeline end to end in the simulated test rig, with a ground-truth detector."""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
from pathlib import Path

import numpy as np
import pytest

from spotlight import sim
from spotlight.detect import DetectConfig
from spotlight.errors import InvalidInputError, RobotError
from spotlight.eval import robot_placement
from spotlight.pipeline import InteractionResult, Pipeline, PipelineConfig, Stage
from spotlight.pipeline._results import Candidate, LocateResult
from spotlight.robot import InteractionOutcome, OutcomeStatus, Robot
from spotlight.types import BBox, Detection, ElementPose


@pytest.fixture
def rig(truth_detector):
    TruthDetector = truth_detector
    world = sim.make_world("test_rig", seed=0)
    robot = sim.SimulatedRobot(world, sim.SimulatedRobotConfig(image_size=(640, 480)), seed=3)
    pipe = Pipeline(PipelineConfig(), TruthDetector(robot), sim.SimulatedVLM(world, seed=0))
    base, T = robot_placement(world, 1.5, 0.0)
    assert robot.move_base(base).ok and robot.move_camera(T).ok
    return world, robot, pipe


def _believed(robot, element) -> ElementPose:
    """The element's true centre in the frame the robot believes it is in (localisation error)."""
    T = robot.base_pose.to_transform() @ robot.true_base_pose.to_transform().inverse()
    return dataclasses.replace(element.pose, center=T.apply(element.pose.center))


def _switch(world, model: str):
    return next(e for e in world.elements if e.kind == "switch" and e.model == model)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["push_double_side", "rotary_knob"])
def test_operate_switches_a_switch_in_the_test_rig(rig, model: str) -> None:
    world, robot, pipe = rig
    element = _switch(world, model)
    before = element.state
    result = pipe.operate(robot, element.pose)
    assert isinstance(result, InteractionResult)
    assert result.success, (result.failed_stage, result.reason)
    assert result.failed_stage is None
    assert _switch(world, model).state != before  # the world really changed
    assert result.refine is not None and result.refine.pose is not None
    assert sum(v.accepted for v in result.refine.views) >= 2
    assert result.afford is not None and result.afford.primitives
    assert set(result.timings_s) == {s.value for s in Stage}
    assert robot.counters["stow"] >= 1


def test_detection_failure_is_recorded_and_robot_stowed(rig) -> None:
    world, robot, pipe = rig
    stows = robot.counters["stow"]
    result = pipe.operate(robot, np.array([5.0, 5.0, 1.0]))  # nothing there
    assert not result.success
    assert result.failed_stage is Stage.DETECTION
    assert "no candidate" in result.reason
    assert robot.counters["stow"] == stows + 1
    assert "detection" in result.timings_s


def test_a_detection_cut_by_the_border_is_looked_at_again_even_if_refined_off_it(rig) -> None:
    """Box refinement may pull a cut box off the border; the detector's own box decides."""
    world, robot, pipe = rig
    element = _switch(world, "multi_gang")
    located = pipe.locate(robot)
    h, w = located.frame.shape
    cand = located.candidates[0]
    cut = Detection(BBox(100.0, 400.0, 160.0, float(h)), 0.3)  # touches the bottom border
    refined_off = BBox(100.0, 396.0, 160.0, h - 4.0)  # refinement pulled it 4 px up
    cand = dataclasses.replace(cand, detection=cut, bbox=refined_off)
    calls: list[int] = []

    def find(robot_: Robot, point: object) -> tuple[LocateResult, Candidate | None]:
        calls.append(robot.counters["move_camera"])
        return located, (cand if len(calls) == 1 else None)

    object.__setattr__(pipe, "_find", find)
    result = pipe.operate(robot, element.pose)
    assert len(calls) == 2, "the cut detection was not looked at again"
    assert calls[1] == calls[0] + 1  # the camera was re-aimed in between
    # the second look missed it: the pipeline goes on with the first look's cut candidate
    assert result.candidate is cand
    assert result.failed_stage is not Stage.DETECTION


@pytest.mark.slow
def test_close_ups_that_agree_off_a_drifted_coarse_pose_are_re_anchored(rig) -> None:
    """Drift shifts the coarse pose 7 cm: the paper's gate rejects every close-up, the fallback not."""
    world, robot, pipe = rig
    element = _switch(world, "push_double_side")
    located = pipe.locate(robot)
    cand = min(located.candidates, key=lambda c: c.pose.distance_to(_believed(robot, element)))
    assert cand.pose.distance_to(_believed(robot, element)) < 0.03
    lateral = np.cross(element.pose.normal, [0.0, 0.0, 1.0])
    drifted = dataclasses.replace(
        cand, pose=dataclasses.replace(cand.pose, center=cand.pose.center + 0.07 * lateral)
    )
    refined = pipe.refine(robot, drifted)
    assert refined.pose is not None
    assert refined.pose.distance_to(_believed(robot, element)) < 0.02  # not the drifted pose
    assert sum(v.accepted for v in refined.views) >= 2
    assert len(refined.views) == pipe.config.viewpoints  # found in the first round of views

    paper_gate = Pipeline(
        pipe.config.model_copy(update={"reanchor_radius": None, "max_tries": 1}),
        pipe.detector,
        pipe.vlm,
    )
    assert paper_gate.refine(robot, drifted).pose is None


class _BrokenRobot:
    """Wraps a robot; its close-up moves raise RobotError (a lost lease mid-run)."""

    def __init__(self, robot) -> None:
        self.robot = robot
        self.stowed = 0

    def capture(self, camera):
        return self.robot.capture(camera)

    def move_base(self, pose, *, timeout_s=30.0):
        return self.robot.move_base(pose, timeout_s=timeout_s)

    def move_camera(self, T_world_camera, *, timeout_s=10.0):
        raise RobotError("lease lost")

    def execute(self, primitive, *, at, timeout_s=15.0):  # pragma: no cover - never reached
        return InteractionOutcome(OutcomeStatus.FAILED, "unexpected")

    def stow(self):
        self.stowed += 1
        return InteractionOutcome(OutcomeStatus.SUCCESS)


def test_robot_error_mid_run_names_the_stage_and_stows(rig) -> None:
    world, robot, pipe = rig
    broken = _BrokenRobot(robot)
    _: Robot = broken
    result = pipe.operate(broken, _switch(world, "push_double_side").pose)
    assert result.failed_stage is Stage.REFINEMENT
    assert "lease lost" in result.reason
    assert broken.stowed == 1


def test_simulated_robot_is_a_robot() -> None:
    _: Robot = sim.SimulatedRobot(sim.make_world("test_rig"))
    assert isinstance(_, Robot)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("viewpoints", 0),
        ("stand_off", -1.0),
        ("view_radius", 0.0),
        ("max_tries", 0),
        ("averaging", "median"),
        ("reanchor_radius", -0.1),
    ],
    ids=[
        "zero-views",
        "negative-distance",
        "zero-radius",
        "zero-tries",
        "unknown-averaging",
        "negative-reanchor-radius",
    ],
)
def test_config_rejects_impossible_values(field: str, value) -> None:
    with pytest.raises(ValueError, match=field):
        PipelineConfig(**{field: value})


def test_detect_config_rejects_thresholds_outside_unit_interval() -> None:
    with pytest.raises(ValueError, match="conf"):
        DetectConfig(conf=1.5)


def test_config_from_file(tmp_path: Path) -> None:
    path = tmp_path / "cfg.json"
    path.write_text(json.dumps({"viewpoints": 2, "detect": {"conf": 0.4}}))
    cfg = PipelineConfig.from_file(path)
    assert cfg.viewpoints == 2 and cfg.detect.conf == 0.4
    path.write_text(json.dumps({"viewpoints": -2}))
    with pytest.raises(InvalidInputError, match="viewpoints"):
        PipelineConfig.from_file(path)
    with pytest.raises(InvalidInputError, match="no config file"):
        PipelineConfig.from_file(tmp_path / "missing.json")


def test_detect_config_matches_detector_signature() -> None:
    from spotlight.detect import YoloDetector

    params = inspect.signature(YoloDetector.detect).parameters
    for name, field in DetectConfig.model_fields.items():
        assert name in params, f"DetectConfig.{name} is not a detect() argument"
        if name != "max_det":
            assert params[name].default == field.default, name


def test_approach_needs_a_pose(rig) -> None:
    _, robot, pipe = rig
    with pytest.raises(InvalidInputError, match="target"):
        pipe.approach(robot, np.zeros(3))


def test_approach_then_operate_from_far(rig) -> None:
    world, robot, pipe = rig
    element = _switch(world, "push_single")
    assert pipe.approach(robot, element.pose).ok
    # the camera now looks at the element from about approach_distance
    d = np.linalg.norm(robot.T_world_camera.translation - element.pose.center)
    assert 0.8 < d < 1.6
    assert math.isfinite(d)
