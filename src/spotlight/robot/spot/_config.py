"""``SpotConfig``: every number the Spot adapter sends to the robot, validated once."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator, model_validator

from spotlight._config import FrozenConfig
from spotlight.errors import InvalidInputError
from spotlight.robot import HAND_CAMERA

__all__ = [
    "CLAW_OPEN_ANGLE_RAD",
    "FORCE_CAP_N",
    "SDK_DEFAULT_MAX_FORCE_N",
    "SDK_DEFAULT_MAX_TORQUE_NM",
    "TORQUE_CAP_NM",
    "CameraSources",
    "SpotConfig",
]

CLAW_OPEN_ANGLE_RAD = -1.5708
"""Claw joint angle when fully open (closed is 0), as in ``RobotCommandBuilder``."""
WRIST_TFORM_HAND_M = (0.19557, 0.0, 0.0)
"""The SDK's ``hand`` frame in ``arm0.link_wr1`` (the default ``wrist_tform_tool``)."""
WRIST_TFORM_JAW_TIP_M = (0.23589, 0.0, -0.03943)
"""The lower jaw's tip in ``arm0.link_wr1``: ``wr1_T_tool`` of the SDK's
``arm_impedance_control.py`` example (4.03 cm ahead of ``hand``, 3.94 cm below it)."""
SDK_DEFAULT_MAX_FORCE_N = 60.0
"""``ArmImpedanceCommand.Request.max_force_mag`` when it is left unset."""
SDK_DEFAULT_MAX_TORQUE_NM = 15.0
"""``ArmImpedanceCommand.Request.max_torque_mag`` when it is left unset."""
FORCE_CAP_N = 30.0
"""Highest ``max_force_n`` the config accepts: half the SDK's default."""
TORQUE_CAP_NM = 7.5
"""Highest ``max_torque_nm`` the config accepts: half the SDK's default."""

_Vec6 = tuple[float, float, float, float, float, float]
_Vec3 = tuple[float, float, float]


class CameraSources(FrozenConfig):
    """The two image sources of one logical camera: colour, and depth registered to it.

    Args:
        color: Image source name of the colour (or greyscale) image.
        depth: Image source name of the depth image registered to ``color`` (same size,
            same sensor frame), e.g. ``hand_depth_in_hand_color_frame``.
    """

    color: str = Field(min_length=1)
    depth: str = Field(min_length=1)


def _default_cameras() -> dict[str, CameraSources]:
    body = ("frontleft", "frontright", "left", "right", "back")
    cams = {
        HAND_CAMERA: CameraSources(color="hand_color_image", depth="hand_depth_in_hand_color_frame")
    }
    for name in body:
        cams[name] = CameraSources(
            color=f"{name}_fisheye_image", depth=f"{name}_depth_in_visual_frame"
        )
    return cams


class SpotConfig(FrozenConfig):
    """Parameters of :class:`~spotlight.robot.spot.SpotRobot` and of the proto builders.

    Distances are metres, angles degrees, durations seconds, forces newtons, torques N·m.
    Defaults follow the SpotLight authors' light-switch demo where they are known
    (``../shared/reference/original-implementation.md`` §7) and the SDK's own figures for the
    gripper. Building with a bad value raises :class:`~spotlight.errors.InvalidInputError`
    naming the field.

    The *tool* of every primitive is the lower jaw's tip (``wrist_tform_tool_m``): every contact
    distance below is measured from that point, so a press lands where the jaw touches. Camera
    moves use the SDK's ``hand`` frame (``wrist_tform_hand_m``), the frame the robot-state
    snapshot relates to the hand camera.

    Attributes:
        world_frame: The Spot frame that plays the role of spotlight's world frame: ``"vision"``
            (visual odometry, default) or ``"odom"`` (kinematic odometry). Every pose the
            adapter reports or accepts is in this frame.
        cameras: Camera name of :mod:`spotlight.robot`'s vocabulary (what ``capture(camera)``
            takes; :data:`~spotlight.robot.HAND_CAMERA` is required) → image sources.
        image_quality_percent: JPEG quality requested for colour images.
        color_format: ``"jpeg"`` (smaller) or ``"raw"`` (lossless) colour images.
        wrist_tform_tool_m: Tool origin in ``arm0.link_wr1`` (x forward, z up when level), axes
            aligned with the wrist; default the lower jaw tip of the SDK's impedance example.
        wrist_tform_hand_m: The ``hand`` frame in ``arm0.link_wr1`` (SDK: 0.19557 m forward).
        stiffness: Impedance diagonal stiffness ``[x, y, z, rx, ry, rz]`` in the desired-tool
            frame (N/m and N·m/rad), non-negative; tool x points into the surface.
        damping: Impedance diagonal damping ``[x, y, z, rx, ry, rz]`` (N·s/m, N·m·s/rad),
            non-negative.
        max_force_n: ``max_force_mag`` of every impedance command; at most ``FORCE_CAP_N``
            (the SDK default is 60 N).
        max_torque_nm: ``max_torque_mag`` of every impedance command; at most ``TORQUE_CAP_NM``.
        push_force_n: Force on the plate while the jaw tip rests on the estimated surface
            (the paper's 8 N): the feed-forward plus the spring's pull
            ``push_stiffness_n_per_m · push_depth_m``.
        push_stiffness_n_per_m: Stiffness along the push axis (tool x) during a press; the other
            five axes keep ``stiffness``. Low, so a pose error of a centimetre changes the force
            by ``push_stiffness_n_per_m × 0.01`` N and never reaches ``max_force_n``.
        push_approach_m: Stand-off of the jaw tip in front of the contact point (authors: 0.05).
        push_depth_m: How far past the surface the press target lies (authors: 0.04).
        push_retreat_m: Stand-off to retreat to after a press (authors: 0.10).
        push_duration_s: Duration of the impedance press trajectory (authors: 6).
        push_gripper_open_fraction: Claw opening during a press, 0 closed … 1 open (authors: 1,
            so the upper jaw is out of the way and the lower jaw's tip presses).
        contact_force_n: Measured force along the push axis (impedance feedback) that counts as
            resistance met; below it, and with the tool where it was sent, a press is
            ``NO_EFFECT`` and a turn or pull has lost contact.
        contact_tracking_m: A tool held this far short of its impedance target also counts as
            resistance met.
        contact_offset_z_m: Added to the world z of every contact point (0 with the jaw-tip
            tool frame; the authors' +0.045 put their hand frame's lower jaw on the switch).
        turn_approach_m: Stand-off of the jaw tip before a knob turn (authors: 0.045 from the
            hand frame, about 0.5 cm from the jaw tip).
        turn_depth_m: The turn's impedance target lies this far past the knob face, so the
            closed claw presses on the knob with ``stiffness[0] · turn_depth_m`` while it turns.
        turn_angle_deg: Knob rotation, right-handed about the approach axis (tool x, into the
            surface): the authors' roll of +70°.
        turn_retreat_m: Retreat after a turn (authors: 0.15).
        turn_duration_s: Duration of the impedance turn trajectory (authors: 6).
        toggle_lever_m: Distance from the lever pivot (primitive origin) to where the tool
            touches the lever, along the surface normal.
        toggle_lead_deg: The sweep starts this far before the lever's rest angle.
        toggle_angle_deg: Sweep angle about the primitive axis past the rest angle.
        toggle_approach_m: Stand-off before a toggle sweep.
        toggle_retreat_m: Retreat after a toggle sweep.
        toggle_duration_s: Duration of the impedance sweep.
        pull_distance_m: How far :meth:`SpotRobot.execute` pulls a drawer (a translation away
            from the surface) along the primitive axis.
        pull_angle_deg: How far :meth:`SpotRobot.execute` swings a door (a rotation about a
            hinge away from the handle).
        pull_steps: Waypoints of the pull's impedance trajectory.
        grasp_approach_m: Stand-off behind a handle before grasping it.
        trajectory_speed_mps: Tool speed along a pull (the simulator's is 0.2).
        gripper_max_velocity_rps: Claw opening/closing speed limit (authors: 0.75 when closing);
            a full open or close takes ``CLAW_OPEN_ANGLE_RAD / gripper_max_velocity_rps``
            (2.1 s), which is each gripper step's nominal duration.
        gripper_max_torque_nm: Claw torque once contact is detected (SDK default 5.5).
        arm_move_duration_s: Duration of each Cartesian (approach / retreat / camera) move.
        arm_max_linear_velocity_mps: Cartesian tool speed limit.
        arm_max_angular_velocity_rps: Cartesian tool angular speed limit.
        arm_max_pos_tracking_error_m: Cartesian moves are cancelled by the robot beyond this
            position tracking error (they meet an obstacle).
        arm_max_rot_tracking_error_rad: Likewise for the orientation (rad).
        body_assist: Send a stand command with hip-height and body-yaw assist beside every arm
            command, so the body helps the arm reach (the authors' ``body_assist=True``).
        base_max_linear_velocity_mps: Base speed limit for ``move_base``.
        base_max_angular_velocity_rps: Base yaw-rate limit for ``move_base``.
        base_require_settled: ``move_base`` succeeds only once the body has settled at the goal.
        shoulder_in_body: Arm base position in the body frame, used by the reach check.
        min_reach_m: Targets closer than this to the shoulder are unreachable.
        max_reach_m: Targets farther than this from the shoulder are unreachable.
        feedback_period_s: Interval between feedback polls.
        feedback_slack_s: Extra time each step may take beyond its nominal duration; a step's
            budget is its nominal duration plus this.
        stow_timeout_s: Time budget for ``stow``.
    """

    world_frame: Literal["vision", "odom"] = "vision"
    cameras: dict[str, CameraSources] = Field(default_factory=_default_cameras, min_length=1)
    image_quality_percent: int = Field(75, ge=1, le=100)
    color_format: Literal["jpeg", "raw"] = "jpeg"

    wrist_tform_tool_m: _Vec3 = WRIST_TFORM_JAW_TIP_M
    wrist_tform_hand_m: _Vec3 = WRIST_TFORM_HAND_M
    stiffness: _Vec6 = (200.0, 500.0, 500.0, 60.0, 60.0, 60.0)
    damping: _Vec6 = (2.5, 2.5, 2.5, 1.0, 1.0, 1.0)
    max_force_n: float = Field(20.0, gt=0.0, le=FORCE_CAP_N)
    max_torque_nm: float = Field(5.0, gt=0.0, le=TORQUE_CAP_NM)

    push_force_n: float = Field(8.0, ge=0.0)
    push_stiffness_n_per_m: float = Field(100.0, ge=0.0, le=500.0)
    push_approach_m: float = Field(0.05, gt=0.0, le=0.5)
    push_depth_m: float = Field(0.04, ge=0.0, le=0.10)
    push_retreat_m: float = Field(0.10, gt=0.0, le=0.5)
    push_duration_s: float = Field(6.0, gt=0.0, le=30.0)
    push_gripper_open_fraction: float = Field(1.0, ge=0.0, le=1.0)
    contact_force_n: float = Field(3.0, gt=0.0, le=FORCE_CAP_N)
    contact_tracking_m: float = Field(0.015, gt=0.0, le=0.1)
    contact_offset_z_m: float = Field(0.0, ge=-0.2, le=0.2)

    turn_approach_m: float = Field(0.045, gt=0.0, le=0.5)
    turn_depth_m: float = Field(0.02, ge=0.0, le=0.05)
    turn_angle_deg: float = Field(70.0, gt=0.0, le=180.0)
    turn_retreat_m: float = Field(0.15, gt=0.0, le=0.5)
    turn_duration_s: float = Field(6.0, gt=0.0, le=30.0)

    toggle_lever_m: float = Field(0.015, ge=0.0, le=0.10)
    toggle_lead_deg: float = Field(20.0, ge=0.0, le=90.0)
    toggle_angle_deg: float = Field(40.0, gt=0.0, le=120.0)
    toggle_approach_m: float = Field(0.05, gt=0.0, le=0.5)
    toggle_retreat_m: float = Field(0.10, gt=0.0, le=0.5)
    toggle_duration_s: float = Field(4.0, gt=0.0, le=30.0)

    pull_distance_m: float = Field(0.3, gt=0.0, le=0.8)
    pull_angle_deg: float = Field(60.0, gt=0.0, le=120.0)
    pull_steps: int = Field(4, ge=1, le=20)
    grasp_approach_m: float = Field(0.10, gt=0.0, le=0.5)
    trajectory_speed_mps: float = Field(0.2, gt=0.0, le=1.0)

    gripper_max_velocity_rps: float = Field(0.75, gt=0.0, le=10.0)
    gripper_max_torque_nm: float = Field(5.5, gt=0.0, le=10.0)

    arm_move_duration_s: float = Field(2.0, gt=0.0, le=30.0)
    arm_max_linear_velocity_mps: float = Field(0.5, gt=0.0, le=2.0)
    arm_max_angular_velocity_rps: float = Field(1.5, gt=0.0, le=6.0)
    arm_max_pos_tracking_error_m: float = Field(0.05, gt=0.0, le=0.5)
    arm_max_rot_tracking_error_rad: float = Field(0.3, gt=0.0, le=3.2)
    body_assist: bool = True

    base_max_linear_velocity_mps: float = Field(0.5, gt=0.0, le=1.6)
    base_max_angular_velocity_rps: float = Field(0.8, gt=0.0, le=2.0)
    base_require_settled: bool = True

    shoulder_in_body: _Vec3 = (0.292, 0.0, 0.188)
    min_reach_m: float = Field(0.15, ge=0.0)
    max_reach_m: float = Field(0.85, gt=0.0, le=1.0)

    feedback_period_s: float = Field(0.1, gt=0.0, le=5.0)
    feedback_slack_s: float = Field(2.0, ge=0.0, le=60.0)
    stow_timeout_s: float = Field(6.0, gt=0.0, le=60.0)

    @property
    def gripper_duration_s(self) -> float:
        """Nominal duration of one full claw open or close: travel over speed limit (s)."""
        return abs(CLAW_OPEN_ANGLE_RAD) / self.gripper_max_velocity_rps

    @property
    def push_feed_forward_n(self) -> float:
        """Feed-forward along tool x during a press: ``push_force_n`` less the spring's pull (N)."""
        return self.push_force_n - self.push_stiffness_n_per_m * self.push_depth_m

    @field_validator("stiffness", "damping")
    @classmethod
    def _non_negative_finite(cls, value: _Vec6) -> _Vec6:
        bad = [v for v in value if not (v >= 0.0 and v < float("inf"))]
        if bad:
            raise ValueError(f"every entry must be finite and >= 0, got {list(value)}")
        return value

    @field_validator("shoulder_in_body", "wrist_tform_tool_m", "wrist_tform_hand_m")
    @classmethod
    def _finite(cls, value: _Vec3) -> _Vec3:
        if not all(abs(v) < float("inf") for v in value):
            raise ValueError(f"must be finite, got {list(value)}")
        return value

    @model_validator(mode="after")
    def _consistent(self) -> SpotConfig:
        if self.push_force_n > self.max_force_n:
            raise InvalidInputError(
                f"push_force_n ({self.push_force_n} N) exceeds max_force_n ({self.max_force_n} N)",
                argument="push_force_n",
            )
        if self.push_feed_forward_n < 0.0:
            raise InvalidInputError(
                f"push_stiffness_n_per_m ({self.push_stiffness_n_per_m} N/m) pulls harder than "
                f"push_force_n ({self.push_force_n} N) at push_depth_m ({self.push_depth_m} m)",
                argument="push_stiffness_n_per_m",
            )
        if HAND_CAMERA not in self.cameras:
            raise InvalidInputError(
                f"cameras: must name the {HAND_CAMERA!r} camera, got {sorted(self.cameras)}",
                argument="cameras",
            )
        if self.min_reach_m >= self.max_reach_m:
            raise InvalidInputError(
                f"min_reach_m ({self.min_reach_m}) must be below max_reach_m ({self.max_reach_m})",
                argument="min_reach_m",
            )
        return self

    @classmethod
    def from_file(cls, path: str | Path) -> SpotConfig:
        """Load from a ``.json`` or ``.yaml``/``.yml`` file.

        Raises:
            InvalidInputError: If the file is missing, unreadable, or holds bad values.
        """
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise InvalidInputError(f"path: cannot read {p}: {exc}", argument="path") from exc
        import yaml

        try:
            data = (
                yaml.safe_load(text) if p.suffix.lower() in {".yaml", ".yml"} else json.loads(text)
            )
        except (ValueError, yaml.YAMLError) as exc:
            raise InvalidInputError(f"path: {p} is not valid: {exc}", argument="path") from exc
        if not isinstance(data, dict):
            raise InvalidInputError(f"path: {p} must hold a mapping", argument="path")
        return cls(**data)
