"""Boston Dynamics Spot adapter: :class:`SpotRobot` implements :class:`spotlight.robot.Robot`.

Needs the ``spot`` extra (``pip install 'spotlight[spot]'``, which brings ``bosdyn-client``).
Importing this module does not import bosdyn; building a proto or a :class:`SpotRobot` does,
and raises :class:`~spotlight.errors.MissingDependencyError` naming the extra when it is absent.

The parts:

- :class:`SpotConfig`: every gain, limit, stand-off and timeout, validated.
- :func:`plan_primitive`: pure numpy tool poses for a push, turn or toggle.
- ``build_*``: pure functions returning the SDK's protos (``RobotCommand``, ``ImageRequest``).
- :func:`frame_from_image_responses`: ``ImageResponse`` protos → :class:`~spotlight.types.RGBDFrame`.
- :func:`read_feedback`: command feedback → :class:`StepState`.
- :class:`SpotRobot`: sends the protos through injected clients and waits on feedback.
"""

from __future__ import annotations

from spotlight.robot.spot._builders import (
    CLAW_OPEN_ANGLE_RAD,
    CommandStep,
    build_arm_cartesian_command,
    build_gripper_command,
    build_hand_camera_command,
    build_image_requests,
    build_impedance_command,
    build_plan_commands,
    build_primitive_commands,
    build_se2_trajectory_command,
    build_stop_command,
    build_stow_command,
)
from spotlight.robot.spot._config import (
    FORCE_CAP_N,
    SDK_DEFAULT_MAX_FORCE_N,
    SDK_DEFAULT_MAX_TORQUE_NM,
    TORQUE_CAP_NM,
    CameraSources,
    SpotConfig,
)
from spotlight.robot.spot._feedback import StepState, read_feedback
from spotlight.robot.spot._images import (
    decode_color,
    decode_depth,
    frame_from_image_responses,
    intrinsics_from_source,
)
from spotlight.robot.spot._plan import (
    PlanStep,
    PrimitiveKind,
    PrimitivePlan,
    StepKind,
    UnsupportedPrimitiveError,
    classify_primitive,
    plan_primitive,
    plan_trajectory,
    reach_violations,
    tool_pose_facing,
)
from spotlight.robot.spot._robot import SpotClients, SpotRobot

__all__ = [
    "CLAW_OPEN_ANGLE_RAD",
    "FORCE_CAP_N",
    "SDK_DEFAULT_MAX_FORCE_N",
    "SDK_DEFAULT_MAX_TORQUE_NM",
    "TORQUE_CAP_NM",
    "CameraSources",
    "CommandStep",
    "PlanStep",
    "PrimitiveKind",
    "PrimitivePlan",
    "SpotClients",
    "SpotConfig",
    "SpotRobot",
    "StepKind",
    "StepState",
    "UnsupportedPrimitiveError",
    "build_arm_cartesian_command",
    "build_gripper_command",
    "build_hand_camera_command",
    "build_image_requests",
    "build_impedance_command",
    "build_plan_commands",
    "build_primitive_commands",
    "build_se2_trajectory_command",
    "build_stop_command",
    "build_stow_command",
    "classify_primitive",
    "decode_color",
    "decode_depth",
    "frame_from_image_responses",
    "intrinsics_from_source",
    "plan_primitive",
    "plan_trajectory",
    "reach_violations",
    "read_feedback",
    "tool_pose_facing",
]
