"""``SimulatedRobotConfig``: the error model and limits of :class:`~spotlight.sim.SimulatedRobot`.

The robot keeps a *true* state and a *believed* one (what its odometry and arm kinematics
report); the pipeline only ever sees the believed one. Four error sources of a real legged
manipulator (a Boston Dynamics Spot with its arm) separate the two, each a field of the config
(standard deviations; all 0 gives the ideal robot):

* **Base localisation** (``move_base``): the robot believes it stands exactly at the commanded
  pose; the true pose misses it by an SE(2) error that is *correlated along the path*, as the
  estimate of an on-board localisation against a map (Spot's) is: odometry drift builds up over
  a drive, the map bounds it. The error follows an Ornstein-Uhlenbeck process in the path length
  ``s`` (metres driven plus 0.5 m per radian turned): ``e' = a·e + sqrt(1 - a²)·σ·ξ``,
  ``a = exp(-s / drift_length)``, with stationary σ ``localization_noise`` per axis and
  ``heading_noise_deg`` (:func:`draw_base_error`). So the error is neither fresh per move nor
  compounding without bound: it carries over from move to move, a short drive changes it by
  about ``σ·sqrt(2 s / drift_length)`` (drift that grows with the distance), a long tour forgets
  it, and it never exceeds its stationary spread. While the base stays put the error is
  constant, so what the camera sees and what the gripper does agree; a drive between perceiving
  and acting (a coarse look from afar, then close-ups) shifts one against the other by that
  drive's change.
* **Hand-camera pose** (``move_camera``, ``stow``): every arm move lands with a fresh rigid error
  of the camera in its own frame — position σ ``arm_position_noise`` per axis, rotation σ
  ``arm_rotation_noise_deg`` per axis about the camera centre — from the arm's kinematics and the
  body's sway on its legs (:func:`draw_arm_error`). Frames from ``capture`` are rendered from the
  true camera pose but report the commanded one, so views from different arm poses are
  independently wrong: averaging N views shrinks the error about 1/√N, a single view keeps all
  of it.
* **Gripper execution** (``execute``, ``follow_trajectory``): the gripper lands with a fresh
  position error of σ ``gripper_noise`` per axis (the arm's tracking error and the body's
  compliance while it reaches out; :func:`draw_gripper_error`). It does not average over views.
* **Sensor**: depth and image noise of the hand camera (:class:`~spotlight.sim.SensorModel`, the
  robot's ``sensor`` argument).

The defaults are assumptions about a legged mobile manipulator of Spot's class, not
measurements of a particular robot:

* base: bounded at 2 cm per axis and 0.75° (the few-centimetre accuracy of map-based
  localisation of a legged robot), decorrelating over 5 m of path; a 0.6 m drive then changes
  the error by about 1 cm and 0.35°, a 1.2 m drive that turns 22.5° by about 1.4 cm and 0.5° —
  in line with the 1–3 % of the distance that legged kinematic-inertial odometry is commonly
  reported to drift;
* hand camera: 4 mm and 0.4° per axis per arm move. Joint encoders and a factory hand-eye
  calibration are good to about a millimetre, but the arm's joints deflect under its own weight
  at up to 1 m reach and the body, standing on compliant legs, shifts and tilts by a few tenths
  of a degree when the arm moves (0.2° at a 1 m lever is 3.5 mm); the state estimate does not
  see all of it;
* gripper: 2 mm per axis (the arm's Cartesian tracking error at contact).

Every σ 0 (and ``SensorModel.ideal()``) gives the ideal robot of the tests.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from pydantic import ConfigDict, Field, field_validator

from spotlight._config import FrozenConfig
from spotlight._typing import Mat4, Vec3

__all__ = [
    "SimulatedRobotConfig",
    "draw_arm_error",
    "draw_base_error",
    "draw_gripper_error",
    "small_rigid",
]

_Pixels = Annotated[int, Field(ge=1, le=4096)]


class SimulatedRobotConfig(FrozenConfig):
    """Error model, reach, camera size and physics tolerances of a :class:`~spotlight.sim.SimulatedRobot`.

    Pydantic, frozen; an impossible value raises an ``InvalidInputError`` naming its field. The
    error sources and the reasons for the defaults are in this module's docstring.

    Examples:
        >>> SimulatedRobotConfig(localization_noise=0.0, gripper_noise=0.0).reach
        1.0
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    localization_noise: float = Field(
        0.02, ge=0.0, description="Bound (stationary σ) of the base position error, m per axis."
    )
    heading_noise_deg: float = Field(
        0.75, ge=0.0, description="Bound (stationary σ) of the base heading error, degrees."
    )
    drift_length: float = Field(
        5.0, gt=0.0, description="Path length over which the base error decorrelates, m."
    )
    arm_position_noise: float = Field(
        0.004, ge=0.0, description="Hand-camera position error σ per arm move, m per axis."
    )
    arm_rotation_noise_deg: float = Field(
        0.4, ge=0.0, description="Hand-camera rotation error σ per arm move, degrees per axis."
    )
    gripper_noise: float = Field(
        0.002, ge=0.0, description="Gripper position error σ per execution, m per axis."
    )
    reach: float = Field(1.0, gt=0.0, description="Arm reach from the shoulder, m.")
    image_size: tuple[_Pixels, _Pixels] = Field(
        (640, 480), description="(width, height) of the hand camera, pixels (1-4096 each)."
    )
    push_tolerance_deg: float = Field(
        20.0, gt=0.0, description="Largest angle between push motion and press direction, deg."
    )
    turn_tolerance_deg: float = Field(
        15.0,
        gt=0.0,
        description="Largest angle between a rotation axis and the knob/lever axis, degrees.",
    )
    center_tolerance: float = Field(
        0.008, gt=0.0, description="Largest distance of a turn's origin from the knob axis, m."
    )

    @field_validator("*", mode="before")
    @classmethod
    def _not_a_bool(cls, value: Any) -> Any:
        """A bool is not a number here (pydantic would read ``True`` as 1)."""
        items = value if isinstance(value, (tuple, list)) else (value,)
        if any(isinstance(v, (bool, np.bool_)) for v in items):
            raise ValueError(f"expected a number, got {value!r}")
        return value


def small_rigid(rotvec: np.ndarray, translation: np.ndarray) -> Mat4:
    """(4, 4) rigid transform from a (3,) rotation vector (rad) and a (3,) translation (m)."""
    T = np.eye(4)
    theta = float(np.linalg.norm(rotvec))
    if theta > 0.0:
        k = rotvec / theta
        K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        T[:3, :3] = np.eye(3) + math.sin(theta) * K + (1.0 - math.cos(theta)) * K @ K
    T[:3, 3] = translation
    return T


def draw_base_error(
    rng: np.random.Generator,
    config: SimulatedRobotConfig,
    previous: Vec3,
    path: float | None,
) -> Vec3:
    """The (3,) base error (dx m, dy m, dyaw rad) after ``path`` m from ``previous``; one draw of 3.

    ``path=None`` draws a fresh, stationary error (``previous`` is ignored); otherwise the
    Ornstein-Uhlenbeck step ``e' = a·e + sqrt(1 - a²)·σ·ξ`` with ``a = exp(-path / drift_length)``.
    """
    sigma = np.array(
        [
            config.localization_noise,
            config.localization_noise,
            math.radians(config.heading_noise_deg),
        ]
    )
    xi = rng.normal(0.0, 1.0, 3)
    if path is None:
        fresh: Vec3 = sigma * xi
        return fresh
    a = math.exp(-path / config.drift_length)
    step: Vec3 = a * previous + math.sqrt(max(0.0, 1.0 - a * a)) * sigma * xi
    return step


def draw_arm_error(rng: np.random.Generator, config: SimulatedRobotConfig) -> Mat4:
    """A fresh (4, 4) rigid error ``T_commanded_true`` of the hand camera, camera frame; one draw of 6."""
    e = rng.normal(0.0, 1.0, 6)
    return small_rigid(
        e[:3] * math.radians(config.arm_rotation_noise_deg), e[3:] * config.arm_position_noise
    )


def draw_gripper_error(rng: np.random.Generator, config: SimulatedRobotConfig) -> Vec3:
    """A fresh (3,) position error of the gripper, world frame, m; one draw of 3."""
    out: Vec3 = rng.normal(0.0, 1.0, 3) * config.gripper_noise
    return out
