"""Test helpers for code built on spotlight: inputs with their truth, fakes, assertions.

Factories return an input together with its ground truth (:func:`switch_image`,
:func:`rgbd_frame`, :func:`door_frame`, :func:`drawer_frame`, :func:`plane_points`,
:func:`plate_points`, :func:`vlm_answer`); :class:`FakeRobot` and :class:`ScriptedVLM` stand
in for a robot and a VLM endpoint and record every call; the ``assert_*`` helpers compare with tolerances in metres, degrees and pixels and say what differs.
Hypothesis strategies live in :mod:`spotlight.testing.strategies` (needs ``hypothesis``).

Importing this module is light: no torch, no open3d, no simulator.

Examples:
    >>> from spotlight.pose import estimate_pose
    >>> frame, truth, box = rgbd_frame(distance_m=0.4, angle_deg=30, depth="noisy", seed=1)
    >>> assert_pose_close(estimate_pose(frame, box).pose, truth, center_m=0.01, angle_deg=2)
"""

from __future__ import annotations

from spotlight.testing._answers import AnswerStyle, vlm_answer
from spotlight.testing._articulated import HandleShape, door_frame, drawer_frame
from spotlight.testing._assertions import (
    assert_boxes_close,
    assert_pose_close,
    assert_primitives_equal,
)
from spotlight.testing._fakes import FakeRobot, RobotCall, ScriptedVLM, VLMCall
from spotlight.testing._frames import DepthModel, plane_points, plate_points, rgbd_frame
from spotlight.testing._switch_image import switch_image

__all__ = [
    "AnswerStyle",
    "DepthModel",
    "FakeRobot",
    "HandleShape",
    "RobotCall",
    "ScriptedVLM",
    "VLMCall",
    "assert_boxes_close",
    "assert_pose_close",
    "assert_primitives_equal",
    "door_frame",
    "drawer_frame",
    "plane_points",
    "plate_points",
    "rgbd_frame",
    "switch_image",
    "vlm_answer",
]
