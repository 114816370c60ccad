"""The simulated robot's error model: odometry drift, hand-camera pose error, gripper error."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from spotlight import sim
from spotlight.errors import InvalidInputError
from spotlight.geometry import look_at, orthonormal_basis
from spotlight.robot import HAND_CAMERA, SE2Pose
from spotlight.types import MotionPrimitive, MotionType

OFF: dict[str, Any] = {
    "localization_noise": 0.0,
    "heading_noise_deg": 0.0,
    "arm_position_noise": 0.0,
    "arm_rotation_noise_deg": 0.0,
    "gripper_noise": 0.0,
}


@pytest.fixture(scope="module")
def rig() -> sim.World:
    return sim.make_world("test_rig")


def _robot(world: sim.World, seed: int = 0, **errors: Any) -> sim.SimulatedRobot:
    return sim.SimulatedRobot(world, sim.SimulatedRobotConfig(**(OFF | errors)), seed=seed)


def _base_error(robot: sim.SimulatedRobot) -> np.ndarray:
    """(dx, dy, dyaw) of the true base pose against the believed one."""
    t, b = robot.true_base_pose, robot.base_pose
    return np.array([t.x - b.x, t.y - b.y, math.remainder(t.yaw - b.yaw, 2 * math.pi)])


def test_all_errors_off_is_ideal(rig: sim.World) -> None:
    robot = _robot(rig)
    assert robot.move_base(SE2Pose(2.2, 0.3, math.pi)).ok
    np.testing.assert_allclose(_base_error(robot), 0.0, atol=1e-12)
    T = look_at((1.8, 0.3, 1.1), (0.3, 0.3, 1.1))
    assert robot.move_camera(T).ok
    np.testing.assert_allclose(robot.true_T_world_camera.matrix, T.matrix, atol=1e-12)


def test_base_error_carries_over_and_a_zero_move_keeps_it(rig: sim.World) -> None:
    robot = _robot(rig, seed=1, localization_noise=0.05, heading_noise_deg=2.0)
    start = _base_error(robot)
    assert np.abs(start).max() > 1e-4  # the robot starts with a (stationary) error
    assert robot.move_base(robot.base_pose).ok  # zero path: the error is kept exactly
    np.testing.assert_allclose(_base_error(robot), start, atol=1e-12)
    # a short drive changes it a little; the old error is not replaced by a fresh one
    assert robot.move_base(SE2Pose(1.25, 0.0, math.pi)).ok
    after = _base_error(robot)
    assert 0.0 < np.abs(after - start).max() < np.abs(start).max()


def _spread(world: sim.World, moves: list[SE2Pose], **errors: float) -> tuple[float, float]:
    """Std over seeds of the change of the position error over ``moves``, and of the error itself."""
    change, final = [], []
    for seed in range(300):
        robot = _robot(world, seed=seed, **errors)
        e0 = _base_error(robot)
        for m in moves:
            assert robot.move_base(m).ok
        change.append((_base_error(robot) - e0)[:2])
        final.append(_base_error(robot)[:2])
    return float(np.std(change)), float(np.std(final))


def test_drift_grows_with_distance_and_stays_bounded(rig: sim.World) -> None:
    sigma, length = 0.03, 5.0
    kw = {"localization_noise": sigma, "drift_length": length}

    def expected(path: float) -> float:  # std of e' - e for a stationary OU process
        return sigma * math.sqrt(2.0 * (1.0 - math.exp(-path / length)))

    short, _ = _spread(rig, [SE2Pose(1.7, 0.0, math.pi)], **kw)  # 0.5 m
    long, _ = _spread(rig, [SE2Pose(3.2, 0.0, math.pi)], **kw)  # 2 m
    assert short == pytest.approx(expected(0.5), rel=0.15)
    assert long == pytest.approx(expected(2.0), rel=0.15)
    assert long > 1.5 * short
    # a 40 m tour (20 drives of 2 m) does not compound: the error keeps its stationary spread
    far, back = SE2Pose(3.2, 0.0, math.pi), SE2Pose(1.2, 0.0, math.pi)
    _, final = _spread(rig, [far, back] * 10, **kw)
    assert final == pytest.approx(sigma, rel=0.15)


def test_turning_counts_as_path(rig: sim.World) -> None:
    def heading_change(yaw: float) -> float:
        out = []
        for seed in range(200):
            robot = _robot(rig, seed=seed, heading_noise_deg=2.0)
            e0 = _base_error(robot)[2]
            assert robot.move_base(SE2Pose(1.2, 0.0, yaw)).ok  # turn in place
            out.append(_base_error(robot)[2] - e0)
        return float(np.std(out))

    assert heading_change(math.pi) == 0.0  # no turn, no path, no change
    assert heading_change(math.pi / 2) > math.radians(0.5)


def test_hand_camera_error_is_fresh_per_arm_move(rig: sim.World) -> None:
    sigma_t, sigma_r = 0.004, 0.5
    robot = _robot(rig, seed=2, arm_position_noise=sigma_t, arm_rotation_noise_deg=sigma_r)
    T = look_at((0.8, 0.0, 1.1), (0.3, 0.0, 1.1))
    dt, dr = [], []
    for _ in range(200):
        assert robot.move_camera(T).ok
        # the robot reports the commanded pose; the truth misses it
        np.testing.assert_allclose(robot.T_world_camera.matrix, T.matrix, atol=1e-12)
        E = np.linalg.inv(T.matrix) @ robot.true_T_world_camera.matrix
        dt.append(E[:3, 3])
        dr.append(math.degrees(math.acos(min(1.0, (np.trace(E[:3, :3]) - 1) / 2))))
    dt_a = np.asarray(dt)
    assert np.std(dt_a, axis=0) == pytest.approx([sigma_t] * 3, rel=0.2)
    # rotation angle of a 3-D isotropic error: Maxwell, rms = sqrt(3) sigma
    assert math.sqrt(np.mean(np.square(dr))) == pytest.approx(math.sqrt(3) * sigma_r, rel=0.15)
    assert len({round(float(x), 9) for x in dt_a[:, 0]}) == len(dt_a)  # never the same twice


def test_capture_renders_from_the_erroneous_camera(rig: sim.World) -> None:
    T = look_at((0.8, 0.0, 1.1), (0.3, 0.0, 1.1))
    ideal = _robot(rig, seed=3, arm_position_noise=0.0)
    noisy = _robot(rig, seed=3, arm_position_noise=0.01, arm_rotation_noise_deg=1.0)
    for r in (ideal, noisy):
        assert r.move_camera(T).ok
    f0, f1 = ideal.capture(HAND_CAMERA), noisy.capture(HAND_CAMERA)
    np.testing.assert_allclose(f0.T_world_camera.matrix, f1.T_world_camera.matrix)
    # same reported pose, different true pose: the depth images differ beyond the noise
    valid = (f0.depth > 0) & (f1.depth > 0)
    assert float(np.median(np.abs(f0.depth[valid] - f1.depth[valid]))) > 0.002


def _push_at(world: sim.World, element_id: str, dx: float) -> tuple[MotionPrimitive, object]:
    e = world.element(element_id)
    lat, _, n = orthonormal_basis(np.asarray(e.normal))
    return MotionPrimitive(MotionType.TRANSLATION, n, np.asarray(e.center) + dx * lat), e.pose


def test_gripper_error_moves_the_contact_point() -> None:
    # 4 mm inside the edge of the 56 mm button: always a hit without gripper error,
    # sometimes a miss with 5 mm
    world = sim.make_world("test_rig")
    e = world.element("s1_push_single")
    n = np.asarray(e.normal)
    base = SE2Pose(
        float(e.center[0] + 0.8 * n[0]), float(e.center[1] + 0.8 * n[1]), math.atan2(-n[1], -n[0])
    )
    prim, at = _push_at(world, "s1_push_single", 0.024)
    results = {}
    for sigma in (0.0, 0.005):
        hits = 0
        for seed in range(20):
            robot = _robot(world, seed=seed, gripper_noise=sigma)
            assert robot.move_base(base).ok
            hits += robot.execute(prim, at=at).ok  # type: ignore[arg-type]
        results[sigma] = hits
    assert results[0.0] == 20
    assert 0 < results[0.005] < 20


@pytest.mark.parametrize(
    "argument",
    [
        "localization_noise",
        "heading_noise_deg",
        "arm_position_noise",
        "arm_rotation_noise_deg",
        "gripper_noise",
    ],
)
def test_negative_error_is_rejected(argument: str) -> None:
    with pytest.raises(InvalidInputError, match=argument) as info:
        sim.SimulatedRobotConfig(**{argument: -0.001})
    assert info.value.argument == argument


def test_drift_length_must_be_positive() -> None:
    with pytest.raises(InvalidInputError, match="drift_length"):
        sim.SimulatedRobotConfig(drift_length=0.0)


@pytest.mark.parametrize(
    ("argument", "value"),
    [
        ("reach", 0.0),
        ("push_tolerance_deg", 0.0),
        ("turn_tolerance_deg", -1.0),
        ("center_tolerance", 0.0),
        ("gripper_noise", float("nan")),
        ("localization_noise", float("inf")),
        ("image_size", (0, 480)),
        ("image_size", (640, 5000)),
        ("image_size", (True, 480)),
        ("reach", True),
        ("reach", "far"),
    ],
)
def test_impossible_setting_names_its_field(argument: str, value: Any) -> None:
    with pytest.raises(InvalidInputError, match=argument) as info:
        sim.SimulatedRobotConfig(**{argument: value})
    assert info.value.argument == argument


def test_config_is_frozen_and_rejects_unknown_fields() -> None:
    cfg = sim.SimulatedRobotConfig()
    with pytest.raises(InvalidInputError, match="frozen"):
        cfg.reach = 2.0  # type: ignore[misc]
    with pytest.raises(InvalidInputError, match="reach_m"):
        sim.SimulatedRobotConfig(reach_m=2.0)  # type: ignore[call-arg]


def test_robot_rejects_a_config_of_the_wrong_type(rig: sim.World) -> None:
    with pytest.raises(InvalidInputError, match="config"):
        sim.SimulatedRobot(rig, {"reach": 1.0})  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="world"):
        sim.SimulatedRobot("apartment")  # type: ignore[arg-type]
