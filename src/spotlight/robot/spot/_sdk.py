"""Lazy access to bosdyn (extra ``spot``) and conversions between its protos and ours."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from spotlight._deps import require
from spotlight._typing import Mat4
from spotlight.errors import RobotError, RobotFailure
from spotlight.geometry import Transform, project_to_rotation

__all__ = ["Sdk", "call_sdk", "failure_of", "sdk", "se3_pose_proto", "transform_from_se3_proto"]

_T = TypeVar("_T")


@dataclass(frozen=True)
class Sdk:
    """The bosdyn modules the adapter uses, imported once on first need."""

    arm_command_pb2: Any
    basic_command_pb2: Any
    geometry_pb2: Any
    gripper_command_pb2: Any
    image_pb2: Any
    mobility_command_pb2: Any
    robot_command_pb2: Any
    spot_command_pb2: Any
    synchronized_command_pb2: Any
    trajectory_pb2: Any
    frame_helpers: Any
    errors: tuple[type[BaseException], ...]
    lease_errors: tuple[type[BaseException], ...] = ()
    refused_errors: tuple[type[BaseException], ...] = ()
    estop_errors: tuple[type[BaseException], ...] = ()


@functools.cache
def sdk() -> Sdk:
    """Import bosdyn or raise :class:`~spotlight.errors.MissingDependencyError` naming ``spot``."""
    require("bosdyn.client", extra="spot")
    api = "bosdyn.api."
    exceptions = require("bosdyn.client.exceptions", extra="spot")
    lease = require("bosdyn.client.lease", extra="spot")
    rc = require("bosdyn.client.robot_command", extra="spot")
    return Sdk(
        arm_command_pb2=require(api + "arm_command_pb2", extra="spot"),
        basic_command_pb2=require(api + "basic_command_pb2", extra="spot"),
        geometry_pb2=require(api + "geometry_pb2", extra="spot"),
        gripper_command_pb2=require(api + "gripper_command_pb2", extra="spot"),
        image_pb2=require(api + "image_pb2", extra="spot"),
        mobility_command_pb2=require(api + "mobility_command_pb2", extra="spot"),
        robot_command_pb2=require(api + "robot_command_pb2", extra="spot"),
        spot_command_pb2=require(api + "spot.robot_command_pb2", extra="spot"),
        synchronized_command_pb2=require(api + "synchronized_command_pb2", extra="spot"),
        trajectory_pb2=require(api + "trajectory_pb2", extra="spot"),
        frame_helpers=require("bosdyn.client.frame_helpers", extra="spot"),
        errors=(exceptions.Error, lease.Error),
        lease_errors=(exceptions.LeaseUseError, lease.Error, lease.LeaseResponseError),
        refused_errors=(
            exceptions.InvalidRequestError,
            rc.UnsupportedError,
            rc.TooDistantError,
            rc.UnknownFrameError,
            rc.ExpiredError,
            rc.DockedError,
            rc.NoTimeSyncError,
        ),
        estop_errors=(rc.NotPoweredOnError, rc.BehaviorFaultError, rc.NotClearedError),
    )


def failure_of(exc: BaseException) -> RobotFailure:
    """The :class:`RobotFailure` an SDK exception stands for (``SDK`` when none fits)."""
    s = sdk()
    if isinstance(exc, s.lease_errors):
        return RobotFailure.LEASE
    if isinstance(exc, s.estop_errors):
        return RobotFailure.ESTOPPED
    if isinstance(exc, s.refused_errors):
        return RobotFailure.REFUSED
    return RobotFailure.SDK


def call_sdk(what: str, fn: Callable[..., _T], *args: Any, **kwargs: Any) -> _T:
    """Call an SDK client method; an SDK error becomes a :class:`RobotError` naming ``what``."""
    try:
        return fn(*args, **kwargs)
    except sdk().errors as exc:
        raise RobotError(f"{what}: {exc}", failure=failure_of(exc)) from exc


def _quat_wxyz(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix, w >= 0 (Shepperd's method)."""
    m = R
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    arr = np.asarray(q, dtype=np.float64)
    arr /= np.linalg.norm(arr)
    if arr[0] < 0:
        arr = -arr
    return (float(arr[0]), float(arr[1]), float(arr[2]), float(arr[3]))


def _matrix_from_quat(w: float, x: float, y: float, z: float) -> np.ndarray:
    n = np.sqrt(w * w + x * x + y * y + z * z)
    if n < 1e-12:
        return np.eye(3)  # an unset proto quaternion (all zero) means identity in bosdyn
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def se3_pose_proto(T: Transform | Mat4) -> Any:
    """A ``bosdyn.api.SE3Pose`` (position + unit quaternion) equal to ``T``."""
    M = T.matrix if isinstance(T, Transform) else np.asarray(T, dtype=np.float64)
    g = sdk().geometry_pb2
    w, x, y, z = _quat_wxyz(M[:3, :3])
    t = M[:3, 3]
    return g.SE3Pose(
        position=g.Vec3(x=float(t[0]), y=float(t[1]), z=float(t[2])),
        rotation=g.Quaternion(w=w, x=x, y=y, z=z),
    )


def transform_from_se3_proto(
    pose: Any, parent: str | None = None, child: str | None = None
) -> Transform:
    """A :class:`Transform` from a ``bosdyn.api.SE3Pose`` (or ``math_helpers.SE3Pose``)."""
    rot = pose.rotation if hasattr(pose, "rotation") else pose.rot
    pos = pose.position if hasattr(pose, "position") else pose
    R = _matrix_from_quat(float(rot.w), float(rot.x), float(rot.y), float(rot.z))
    t = np.array([float(pos.x), float(pos.y), float(pos.z)])
    return Transform.from_rt(project_to_rotation(R), t, parent, child)
