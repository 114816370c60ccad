"""The loopback Spot's fixed geometry and the pose/proto conversions it needs (numpy only).

Frame names and the kinematic chain are the ones a Spot with an arm reports: the body is the
root of every transforms snapshot; ``odom``, ``vision``, ``gpe`` and ``flat_body`` hang off it;
the robot-state snapshot carries ``hand``; image snapshots chain the camera sensors to the
wrist link ``arm0.link_wr1``. The numbers are plausible for Spot, not measured on one:

* ``hand`` is 0.19557 m along the wrist's x axis (the SDK's default ``wrist_tform_tool``);
* the fixed (lower) jaw's tip, the point that touches a switch, is at (0.23589, 0, -0.03943) in
  the wrist frame (the tool frame of the SDK's impedance example);
* the hand colour camera sits in the palm, 0.12 m along the wrist and 2 cm up, looking along
  the wrist's x axis, with a small mounting rotation; the time-of-flight depth camera 1.5 cm to
  its right.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from spotlight._typing import Mat4
from spotlight.sim._robot_config import small_rigid

__all__ = [
    "BODY",
    "BODY_HEIGHT_M",
    "FLAT_BODY",
    "GPE",
    "HAND",
    "HAND_COLOR_SENSOR",
    "HAND_DEPTH_SENSOR",
    "ODOM",
    "T_ODOM_VISION",
    "T_WR1_COLOR",
    "T_WR1_HAND",
    "T_WR1_JAW_TIP",
    "T_WR1_TOF",
    "VISION",
    "WR1",
    "matrix_from_se3",
    "se3_fields",
    "translation",
]

BODY, VISION, ODOM, GPE, FLAT_BODY = "body", "vision", "odom", "gpe", "flat_body"
HAND, WR1 = "hand", "arm0.link_wr1"
HAND_COLOR_SENSOR, HAND_DEPTH_SENSOR = "hand_color_image_sensor", "hand_depth_sensor"

BODY_HEIGHT_M = 0.52
"""Height of the body frame above the floor while standing (m)."""


def translation(x: float, y: float, z: float) -> Mat4:
    """(4, 4) pure translation."""
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _rz(yaw: float) -> Mat4:
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


T_WR1_HAND = translation(0.19557, 0.0, 0.0)
T_WR1_JAW_TIP = translation(0.23589, 0.0, -0.03943)
_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # cols: cam x, y, z
_color = np.eye(4)
_color[:3, :3] = _OPTICAL
_color[:3, 3] = (0.12, 0.0, 0.02)
T_WR1_COLOR: Mat4 = _color @ small_rigid(np.array([0.004, -0.006, 0.003]), np.zeros(3))
T_WR1_TOF: Mat4 = T_WR1_COLOR @ translation(0.015, 0.0, 0.0)
T_ODOM_VISION: Mat4 = translation(1.25, -0.4, 0.0) @ _rz(0.3)
"""Where the vision frame sits in odom (the two odometries started apart)."""


def _quat_from_matrix(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z), w >= 0."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    q = np.array([w, x, y, z])
    q = -q if q[0] < 0 else q
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def se3_fields(T: Mat4) -> dict[str, Any]:
    """Keyword arguments of ``bosdyn.api.SE3Pose`` (position, rotation as plain dicts)."""
    w, x, y, z = _quat_from_matrix(T[:3, :3])
    p = T[:3, 3]
    return {
        "position": {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])},
        "rotation": {"w": w, "x": x, "y": y, "z": z},
    }


def matrix_from_se3(pose: Any) -> Mat4:
    """(4, 4) from a ``bosdyn.api.SE3Pose``; an unset (all-zero) quaternion is the identity."""
    q = pose.rotation
    n = math.sqrt(q.w**2 + q.x**2 + q.y**2 + q.z**2)
    T = np.eye(4)
    if n > 1e-12:
        from scipy.spatial.transform import Rotation

        T[:3, :3] = Rotation.from_quat([q.x / n, q.y / n, q.z / n, q.w / n]).as_matrix()
    T[:3, 3] = (pose.position.x, pose.position.y, pose.position.z)
    return T
