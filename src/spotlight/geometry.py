"""Rigid transforms, pinhole cameras and planes.

Conventions (see ``docs/conventions.md``): the camera frame is OpenCV's (x right, y down,
z forward); the world frame is right-handed with z up. ``T_a_b`` maps coordinates in frame
``b`` to frame ``a``: ``p_world = T_world_camera @ p_camera``. Matrices are float64.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, overload

import numpy as np
import numpy.typing as npt

from spotlight._checks import as_array, as_unit_vector, check_positive, check_positive_int
from spotlight._typing import DepthF32, FloatArray, Mat3, Mat4, PointsF64, Vec3
from spotlight.errors import InvalidInputError

__all__ = [
    "CameraIntrinsics",
    "Transform",
    "as_transform",
    "look_at",
    "rotation_about_axis",
]

WORLD = "world"
BODY = "body"
HAND = "hand"
HAND_CAMERA = "hand_camera"

ORTHONORMAL_TOL = 1e-6


def project_to_rotation(matrix: Any) -> Mat3:
    """Return the proper rotation closest (Frobenius) to a nearly orthonormal 3×3 matrix.

    Uses the SVD ``U Σ Vᵀ → U diag(1, 1, det(U Vᵀ)) Vᵀ``.

    Raises:
        InvalidInputError: If ``matrix`` is not a finite (3, 3) array.
    """
    M = as_array("matrix", matrix, (3, 3))
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(U @ Vt))) or 1.0])
    R: Mat3 = U @ D @ Vt
    return R


def _validate_rigid(name: str, value: Any) -> Mat4:
    M = as_array(name, value, (4, 4))
    if not np.allclose(M[3], [0.0, 0.0, 0.0, 1.0], atol=ORTHONORMAL_TOL):
        raise InvalidInputError(
            f"{name}: last row must be [0, 0, 0, 1], got {M[3].tolist()}", argument=name
        )
    R = M[:3, :3]
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > ORTHONORMAL_TOL:
        raise InvalidInputError(
            f"{name}: rotation part is not orthonormal (max |RᵀR − I| = {err:.3g} > {ORTHONORMAL_TOL}); "
            "use spotlight.geometry.project_to_rotation for nearly orthonormal input",
            argument=name,
        )
    det = float(np.linalg.det(R))
    if det < 0:
        raise InvalidInputError(
            f"{name}: rotation has det {det:.3g}; a reflection is not a rigid transform",
            argument=name,
        )
    out = M.copy()
    out[3] = [0.0, 0.0, 0.0, 1.0]
    out.setflags(write=False)
    return out


@dataclass(frozen=True, slots=True)
class Transform:
    """A validated SE(3) transform ``T_parent_child`` (maps ``child`` coordinates to ``parent``).

    Args:
        matrix: (4, 4) homogeneous matrix: finite, rotation orthonormal within 1e-6, det +1.
        parent: Optional name of the "to" frame; checked when composing.
        child: Optional name of the "from" frame.

    Examples:
        >>> T = Transform.from_rt(np.eye(3), [1.0, 0.0, 0.0])
        >>> (T @ np.zeros(3)).tolist()
        [1.0, 0.0, 0.0]
    """

    matrix: Mat4
    parent: str | None = None
    child: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "matrix", _validate_rigid("matrix", self.matrix))

    @classmethod
    def identity(cls, parent: str | None = None, child: str | None = None) -> Transform:
        """The identity transform."""
        return cls(np.eye(4), parent, child)

    @classmethod
    def from_rt(
        cls, R: Any, t: Any, parent: str | None = None, child: str | None = None
    ) -> Transform:
        """Build from a (3, 3) rotation and a (3,) translation."""
        return cls(transform_from_rt(R, t), parent, child)

    @property
    def rotation(self) -> Mat3:
        """(3, 3) rotation part (read-only view)."""
        return self.matrix[:3, :3]

    @property
    def translation(self) -> Vec3:
        """(3,) translation part (read-only view)."""
        return self.matrix[:3, 3]

    def inverse(self) -> Transform:
        """Return ``T_child_parent``."""
        R = self.rotation
        inv = np.eye(4)
        inv[:3, :3] = R.T
        inv[:3, 3] = -R.T @ self.translation
        return Transform(inv, self.child, self.parent)

    def apply(self, points: Any) -> PointsF64:
        """Map (3,) or (N, 3) points from ``child`` to ``parent`` coordinates."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.shape == (3,):
            out1: PointsF64 = self.rotation @ pts + self.translation
            return out1
        pts = as_array("points", pts, (None, 3))
        out: PointsF64 = pts @ self.rotation.T + self.translation
        return out

    def rotate(self, vectors: Any) -> PointsF64:
        """Rotate (3,) or (N, 3) direction vectors (no translation)."""
        vec = np.asarray(vectors, dtype=np.float64)
        if vec.shape == (3,):
            out1: PointsF64 = self.rotation @ vec
            return out1
        vec = as_array("vectors", vec, (None, 3))
        out: PointsF64 = vec @ self.rotation.T
        return out

    @overload
    def __matmul__(self, other: Transform) -> Transform: ...
    @overload
    def __matmul__(self, other: npt.NDArray[Any]) -> PointsF64: ...
    def __matmul__(self, other: Transform | npt.NDArray[Any]) -> Transform | PointsF64:
        """Compose with another transform, or apply to points."""
        if isinstance(other, Transform):
            if self.child is not None and other.parent is not None and self.child != other.parent:
                raise InvalidInputError(
                    f"frame mismatch: T_{self.parent}_{self.child} @ T_{other.parent}_{other.child}",
                    argument="other",
                )
            return Transform(self.matrix @ other.matrix, self.parent, other.child)
        return self.apply(other)

    def __array__(self, dtype: Any = None, copy: Any = None) -> Mat4:
        """Let ``np.asarray(T)`` give the 4×4 matrix."""
        return self.matrix if dtype is None else self.matrix.astype(dtype)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Transform):
            return NotImplemented
        return (self.parent, self.child) == (other.parent, other.child) and bool(
            np.array_equal(self.matrix, other.matrix)
        )

    def __hash__(self) -> int:
        return hash((self.parent, self.child, self.matrix.tobytes()))


def as_transform(value: Transform | Any, name: str = "transform") -> Transform:
    """Accept a :class:`Transform` or a plain 4×4 array; validate the latter.

    Raises:
        InvalidInputError: Naming ``name`` if the array is not a rigid transform.
    """
    if isinstance(value, Transform):
        return value
    try:
        return Transform(value)
    except InvalidInputError as exc:
        raise InvalidInputError(str(exc).replace("matrix:", f"{name}:", 1), argument=name) from exc


def transform_from_rt(R: Any, t: Any) -> Mat4:
    """Return the (4, 4) matrix ``[[R, t], [0, 1]]`` (not validated; wrap in Transform for that)."""
    Rm = as_array("R", R, (3, 3))
    tv = as_array("t", t, (3,))
    M = np.eye(4)
    M[:3, :3] = Rm
    M[:3, 3] = tv
    return M


def rotation_about_axis(axis: Any, angle: float) -> Mat3:
    """Rodrigues' rotation matrix for ``angle`` radians about the unit ``axis`` (right-hand rule)."""
    k = as_unit_vector("axis", axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    R: Mat3 = np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)
    return R


def orthonormal_basis(normal: Any, up: Any = (0.0, 0.0, 1.0)) -> tuple[Vec3, Vec3, Vec3]:
    """Return ``(lateral, vertical, normal)``: a right-handed frame attached to a surface.

    ``lateral = normalise(up × normal)`` and ``vertical = normal × lateral``, so on a wall
    ``vertical`` points up and ``lateral`` to the viewer's right when looking at the wall. When ``normal``
    is parallel to ``up`` the world x axis stands in for ``up``.
    """
    n = as_unit_vector("normal", normal)
    u = as_unit_vector("up", up)
    lateral = np.cross(u, n)
    if np.linalg.norm(lateral) < 1e-6:
        lateral = np.cross(np.array([1.0, 0.0, 0.0]), n)
        if np.linalg.norm(lateral) < 1e-6:
            lateral = np.cross(np.array([0.0, 1.0, 0.0]), n)
    lateral = lateral / np.linalg.norm(lateral)
    vertical = np.cross(n, lateral)
    return lateral, vertical, n


def look_at(eye: Any, target: Any, up: Any = (0.0, 0.0, 1.0)) -> Transform:
    """Return ``T_world_camera`` for an OpenCV camera at ``eye`` looking at ``target``.

    The camera's z axis points at the target and its y axis (image down) is as close to
    ``-up`` as possible.

    Raises:
        InvalidInputError: If ``eye == target``.
    """
    e = as_array("eye", eye, (3,))
    t = as_array("target", target, (3,))
    d = t - e
    if np.linalg.norm(d) < 1e-9:
        raise InvalidInputError("target: must differ from eye", argument="target")
    z = d / np.linalg.norm(d)
    u = as_unit_vector("up", up)
    x = np.cross(z, u)
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, np.array([1.0, 0.0, 0.0]))
        if np.linalg.norm(x) < 1e-6:
            x = np.cross(z, np.array([0.0, 1.0, 0.0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=1)
    return Transform(transform_from_rt(R, e), "world", "camera")


@dataclass(frozen=True, slots=True)
class CameraIntrinsics:
    """A pinhole camera (OpenCV convention; no distortion).

    Args:
        fx: Focal length along x, pixels (> 0).
        fy: Focal length along y, pixels (> 0).
        cx: Principal point x, pixels.
        cy: Principal point y, pixels.
        width: Image width, pixels (> 0).
        height: Image height, pixels (> 0).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        for name in ("cx", "cy"):
            val = getattr(self, name)
            if (
                isinstance(val, bool)
                or not isinstance(val, (int, float, np.integer, np.floating))
                or not np.isfinite(val)
            ):
                raise InvalidInputError(
                    f"{name}: must be a finite number, got {val!r}", argument=name
                )
            object.__setattr__(self, name, float(val))
        for name in ("width", "height"):
            object.__setattr__(self, name, check_positive_int(name, getattr(self, name)))

    @classmethod
    def from_matrix(cls, K: Any, width: int, height: int) -> CameraIntrinsics:
        """Build from a (3, 3) matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``."""
        Km = as_array("K", K, (3, 3))
        return cls(
            float(Km[0, 0]), float(Km[1, 1]), float(Km[0, 2]), float(Km[1, 2]), width, height
        )

    @classmethod
    def from_fov(cls, width: int, height: int, *, hfov_deg: float) -> CameraIntrinsics:
        """A centred camera with the given horizontal field of view (degrees) and square pixels."""
        fov = check_positive("hfov_deg", hfov_deg)
        if fov >= 180:
            raise InvalidInputError(f"hfov_deg: must be < 180, got {fov}", argument="hfov_deg")
        f = 0.5 * width / np.tan(np.deg2rad(fov) / 2)
        return cls(f, f, width / 2.0, height / 2.0, width, height)

    @property
    def K(self) -> Mat3:
        """(3, 3) intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape ``(height, width)``."""
        return (self.height, self.width)

    def scaled(self, sx: float, sy: float | None = None) -> CameraIntrinsics:
        """Intrinsics for the image resized by ``sx`` (and ``sy``; default ``sx``).

        Pixel centres map as ``u' + 0.5 = sx (u + 0.5)``, as ``cv2.resize`` does.
        """
        sx = check_positive("sx", sx)
        sy = sx if sy is None else check_positive("sy", sy)
        return CameraIntrinsics(
            self.fx * sx,
            self.fy * sy,
            (self.cx + 0.5) * sx - 0.5,
            (self.cy + 0.5) * sy - 0.5,
            max(1, round(self.width * sx)),
            max(1, round(self.height * sy)),
        )

    def resized(self, width: int, height: int) -> CameraIntrinsics:
        """Intrinsics for the image resized to ``width × height`` pixels."""
        return self.scaled(width / self.width, height / self.height)

    def project(self, points_camera: Any) -> FloatArray:
        """Project (N, 3) camera-frame points to (N, 2) pixels ``(u, v)``.

        Points with z ≤ 0 project to NaN (they are behind the camera).
        """
        pts = as_array(
            "points_camera",
            np.atleast_2d(np.asarray(points_camera, dtype=np.float64)),
            (None, 3),
            finite=False,
        )
        z = pts[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(z > 0, self.fx * pts[:, 0] / z + self.cx, np.nan)
            v = np.where(z > 0, self.fy * pts[:, 1] / z + self.cy, np.nan)
        return np.stack([u, v], axis=1)

    def unproject(self, uv: Any, depth: Any) -> PointsF64:
        """Back-project (N, 2) pixels with (N,) depths (metres along z) to (N, 3) camera points."""
        px = as_array("uv", np.atleast_2d(np.asarray(uv, dtype=np.float64)), (None, 2))
        z = as_array("depth", np.atleast_1d(np.asarray(depth, dtype=np.float64)), (px.shape[0],))
        x = (px[:, 0] - self.cx) / self.fx * z
        y = (px[:, 1] - self.cy) / self.fy * z
        return np.stack([x, y, z], axis=1)

    def rays(self, uv: Any) -> PointsF64:
        """Unit ray directions (N, 3) in the camera frame through pixels ``uv`` (N, 2)."""
        px = as_array("uv", np.atleast_2d(np.asarray(uv, dtype=np.float64)), (None, 2))
        d = np.stack(
            [(px[:, 0] - self.cx) / self.fx, (px[:, 1] - self.cy) / self.fy, np.ones(len(px))],
            axis=1,
        )
        out: PointsF64 = d / np.linalg.norm(d, axis=1, keepdims=True)
        return out


def points_from_depth(depth: DepthF32, K: Any, *, stride: int = 1) -> PointsF64:
    """Back-project a depth image to 3D points in the camera frame.

    Args:
        depth: (H, W) float depth in metres; 0, negative or NaN marks missing pixels.
        K: (3, 3) pinhole intrinsics, OpenCV convention.
        stride: Keep every ``stride``-th pixel along both axes.

    Returns:
        (N, 3) float64 points in the camera frame; missing pixels dropped.

    Raises:
        InvalidInputError: If ``depth`` is not 2-D or ``K`` is not (3, 3).

    Examples:
        >>> points_from_depth(np.ones((2, 2), np.float32), np.eye(3)).shape
        (4, 3)
    """
    d = as_array("depth", depth, (None, None), finite=False)
    Km = as_array("K", K, (3, 3))
    stride = check_positive_int("stride", stride)
    v, u = np.mgrid[0 : d.shape[0] : stride, 0 : d.shape[1] : stride]
    z = d[::stride, ::stride]
    valid = np.isfinite(z) & (z > 0)
    z, u, v = z[valid], u[valid].astype(np.float64), v[valid].astype(np.float64)
    x = (u - Km[0, 2]) / Km[0, 0] * z
    y = (v - Km[1, 2]) / Km[1, 1] * z
    return np.stack([x, y, z], axis=1)


def plane_from_points(points: Any) -> tuple[Vec3, float]:
    """Least-squares plane through (N ≥ 3, 3) points: ``(unit normal n, offset d)`` with ``n·p + d = 0``.

    Raises:
        InvalidInputError: With fewer than 3 points or collinear points.
    """
    pts = as_array("points", points, (None, 3))
    if len(pts) < 3:
        raise InvalidInputError(f"points: need at least 3, got {len(pts)}", argument="points")
    centroid = pts.mean(axis=0)
    _, s, Vt = np.linalg.svd(pts - centroid, full_matrices=False)
    if s[1] < 1e-9 * max(1.0, s[0]):
        raise InvalidInputError("points: are collinear; no unique plane", argument="points")
    n = Vt[2]
    return n, float(-n @ centroid)


def intersect_ray_plane(origin: Any, direction: Any, normal: Any, offset: float) -> Vec3 | None:
    """Point where the ray ``origin + s·direction`` (s > 0) meets the plane ``n·p + d = 0``.

    Returns:
        (3,) point, or ``None`` when the ray is parallel to the plane or points away from it.
    """
    o = as_array("origin", origin, (3,))
    dvec = as_array("direction", direction, (3,))
    n = as_unit_vector("normal", normal)
    denom = float(n @ dvec)
    if abs(denom) < 1e-12:
        return None
    s = -(float(n @ o) + offset) / denom
    if s <= 0:
        return None
    out: Vec3 = o + s * dvec
    return out
