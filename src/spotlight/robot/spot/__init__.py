"""Boston Dynamics Spot adapter: :class:`SpotRobot` implements :class:`spotlight.robot.Robot`.

Needs the ``spot`` extra (``pip install 'spotlight[spot]'``, which brings ``bosdyn-client``).
Importing this module does not import bosdyn; building a proto or a :class:`SpotRobot` does,
and raises :class:`~spotlight.errors.MissingDependencyError` naming the extra when it is absent.

The parts:

- :func:`connect_spot`: an authenticated, time-synced ``bosdyn.client.Robot``.
- :class:`SpotConfig`: every gain, limit, stand-off and timeout, validated.
- :func:`plan_primitive`: pure numpy tool poses for a push, turn, toggle, pull or swing.
- :func:`snapshot_transform`, :func:`hand_tform_sensor`: frames through the chains a robot reports.
- ``build_*``: pure functions returning the SDK's protos (``RobotCommand``, ``ImageRequest``).
- :func:`frame_from_image_responses`: ``ImageResponse`` protos → :class:`~spotlight.types.RGBDFrame`.
- :func:`read_feedback`: command feedback → :class:`StepState`.
- :class:`SpotRobot`: sends the protos through injected clients and waits on feedback.
"""

from __future__ import annotations

from spotlight.robot.spot._builders import (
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
    with_body_assist,
)
from spotlight.robot.spot._config import (
    CLAW_OPEN_ANGLE_RAD,
    FORCE_CAP_N,
    SDK_DEFAULT_MAX_FORCE_N,
    SDK_DEFAULT_MAX_TORQUE_NM,
    TORQUE_CAP_NM,
    WRIST_TFORM_HAND_M,
    WRIST_TFORM_JAW_TIP_M,
    CameraSources,
    SpotConfig,
)
from spotlight.robot.spot._connect import connect_spot
from spotlight.robot.spot._feedback import (
    FEEDBACK_TABLES,
    GENERIC_STATUS,
    Contact,
    StepState,
    read_contact,
    read_feedback,
)
from spotlight.robot.spot._frames import hand_tform_sensor, snapshot_transform
from spotlight.robot.spot._images import (
    IMAGE_STATUS_FAILURES,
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
    turn_about_tool_x,
)
from spotlight.robot.spot._robot import SpotClients, SpotRobot

__all__ = [
    "CLAW_OPEN_ANGLE_RAD",
    "FEEDBACK_TABLES",
    "FORCE_CAP_N",
    "GENERIC_STATUS",
    "IMAGE_STATUS_FAILURES",
    "SDK_DEFAULT_MAX_FORCE_N",
    "SDK_DEFAULT_MAX_TORQUE_NM",
    "TORQUE_CAP_NM",
    "WRIST_TFORM_HAND_M",
    "WRIST_TFORM_JAW_TIP_M",
    "CameraSources",
    "CommandStep",
    "Contact",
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
    "connect_spot",
    "decode_color",
    "decode_depth",
    "frame_from_image_responses",
    "hand_tform_sensor",
    "intrinsics_from_source",
    "plan_primitive",
    "plan_trajectory",
    "reach_violations",
    "read_contact",
    "read_feedback",
    "snapshot_transform",
    "tool_pose_facing",
    "turn_about_tool_x",
    "with_body_assist",
]
