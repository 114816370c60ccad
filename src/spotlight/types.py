"""The values passed between modules: boxes, detections, RGB-D frames, poses and motion primitives.

All are frozen dataclasses validated once in ``__post_init__``; bad values raise
:class:`~spotlight.errors.InvalidInputError` naming the field.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from spotlight._checks import (
    as_array,
    as_rgb_image,
    as_unit_vector,
    check_finite_number,
    check_in_range,
    check_positive_int,
)
from spotlight._typing import BoolArray, DepthF32, FloatArray, ImageU8, PointsF64, Vec3
from spotlight.errors import InvalidInputError
from spotlight.geometry import CameraIntrinsics, Transform, as_transform

__all__ = [
    "BBox",
    "Detection",
    "ElementPose",
    "MotionPrimitive",
    "MotionType",
    "RGBDFrame",
    "SupportsDetect",
]


@dataclass(frozen=True, slots=True)
class BBox:
    """An axis-aligned box in full-image pixel coordinates, ``x1 < x2`` and ``y1 < y2``.

    Examples:
        >>> BBox(0, 0, 10, 20).center
        (5.0, 10.0)
    """

    x1: float
    y1: float
    x2: float
    y2: float

    def __post_init__(self) -> None:
        for name in ("x1", "y1", "x2", "y2"):
            object.__setattr__(self, name, check_finite_number(f"bbox.{name}", getattr(self, name)))
        if not (self.x1 < self.x2 and self.y1 < self.y2):
            raise InvalidInputError(
                f"bbox: need x1 < x2 and y1 < y2, got ({self.x1:g}, {self.y1:g}, {self.x2:g}, {self.y2:g})",
                argument="bbox",
            )

    # -- constructors ---------------------------------------------------------------------------
    @classmethod
    def from_xyxy(cls, xyxy: Any) -> BBox:
        """From ``(x1, y1, x2, y2)``."""
        a = as_array("xyxy", xyxy, (4,))
        return cls(*(float(v) for v in a))

    @classmethod
    def from_xywh(cls, xywh: Any) -> BBox:
        """From top-left corner and size ``(x, y, w, h)``."""
        x, y, w, h = (float(v) for v in as_array("xywh", xywh, (4,)))
        return cls(x, y, x + w, y + h)

    @classmethod
    def from_cxcywh(cls, cxcywh: Any) -> BBox:
        """From centre and size ``(cx, cy, w, h)``."""
        cx, cy, w, h = (float(v) for v in as_array("cxcywh", cxcywh, (4,)))
        return cls(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)

    @classmethod
    def from_yolo(cls, cxcywh_norm: Any, width: int, height: int) -> BBox:
        """From YOLO label values ``(cx, cy, w, h)`` normalised by the image ``width``/``height``."""
        cx, cy, w, h = (float(v) for v in as_array("cxcywh_norm", cxcywh_norm, (4,)))
        return cls.from_cxcywh((cx * width, cy * height, w * width, h * height))

    # -- properties -----------------------------------------------------------------------------
    @property
    def width(self) -> float:
        """``x2 - x1`` in pixels."""
        return self.x2 - self.x1

    @property
    def height(self) -> float:
        """``y2 - y1`` in pixels."""
        return self.y2 - self.y1

    @property
    def area(self) -> float:
        """Width × height in pixels²."""
        return self.width * self.height

    @property
    def center(self) -> tuple[float, float]:
        """``(cx, cy)`` in pixels."""
        return ((self.x1 + self.x2) / 2, (self.y1 + self.y2) / 2)

    # -- conversions ----------------------------------------------------------------------------
    def xyxy(self) -> FloatArray:
        """(4,) ``[x1, y1, x2, y2]``."""
        return np.array([self.x1, self.y1, self.x2, self.y2])

    def xywh(self) -> FloatArray:
        """(4,) ``[x1, y1, w, h]``."""
        return np.array([self.x1, self.y1, self.width, self.height])

    def cxcywh(self) -> FloatArray:
        """(4,) ``[cx, cy, w, h]``."""
        cx, cy = self.center
        return np.array([cx, cy, self.width, self.height])

    def yolo(self, width: int, height: int) -> FloatArray:
        """(4,) ``[cx, cy, w, h]`` normalised by the image size, as in YOLO label files."""
        return self.cxcywh() / np.array([width, height, width, height], dtype=np.float64)

    # -- operations -----------------------------------------------------------------------------
    def iou(self, other: BBox) -> float:
        """Intersection over union with ``other``, in [0, 1]."""
        iw = min(self.x2, other.x2) - max(self.x1, other.x1)
        ih = min(self.y2, other.y2) - max(self.y1, other.y1)
        if iw <= 0 or ih <= 0:
            return 0.0
        inter = iw * ih
        return float(min(1.0, inter / (self.area + other.area - inter)))

    def intersection_area(self, other: BBox) -> float:
        """Area of the overlap with ``other`` in pixels² (0 when disjoint)."""
        iw = min(self.x2, other.x2) - max(self.x1, other.x1)
        ih = min(self.y2, other.y2) - max(self.y1, other.y1)
        return float(max(iw, 0.0) * max(ih, 0.0))

    def contains_point(self, x: float, y: float) -> bool:
        """Whether ``(x, y)`` lies inside the box (borders included)."""
        return self.x1 <= x <= self.x2 and self.y1 <= y <= self.y2

    def clip(self, width: int, height: int) -> BBox:
        """Clip to the image ``[0, width] × [0, height]``.

        Raises:
            InvalidInputError: If the box does not overlap the image.
        """
        x1, y1 = max(self.x1, 0.0), max(self.y1, 0.0)
        x2, y2 = min(self.x2, float(width)), min(self.y2, float(height))
        if not (x1 < x2 and y1 < y2):
            raise InvalidInputError(
                f"bbox: {self} does not overlap the {width}×{height} image", argument="bbox"
            )
        return BBox(x1, y1, x2, y2)

    def expand(self, factor: float = 1.0, *, margin: float = 0.0) -> BBox:
        """Grow about the centre: size × ``factor`` plus ``margin`` pixels on every side.

        Raises:
            InvalidInputError: If the result would have zero or negative size.
        """
        f = check_finite_number("factor", factor)
        m = check_finite_number("margin", margin)
        cx, cy = self.center
        hw, hh = self.width * f / 2 + m, self.height * f / 2 + m
        if hw <= 0 or hh <= 0:
            raise InvalidInputError(
                f"factor/margin: would give an empty box (factor={f}, margin={m})",
                argument="factor",
            )
        return BBox(cx - hw, cy - hh, cx + hw, cy + hh)

    def __str__(self) -> str:
        return f"BBox({self.x1:.1f}, {self.y1:.1f}, {self.x2:.1f}, {self.y2:.1f})"


@dataclass(frozen=True, slots=True)
class Detection:
    """One detector output: a box, a confidence in [0, 1], a class id and its name."""

    bbox: BBox
    score: float
    class_id: int = 0
    label: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.bbox, BBox):
            raise InvalidInputError(
                f"bbox: expected a BBox, got {type(self.bbox).__name__}", argument="bbox"
            )
        object.__setattr__(self, "score", check_in_range("score", self.score, 0.0, 1.0))
        if (
            isinstance(self.class_id, bool)
            or not isinstance(self.class_id, (int, np.integer))
            or self.class_id < 0
        ):
            raise InvalidInputError(
                f"class_id: must be a non-negative integer, got {self.class_id!r}",
                argument="class_id",
            )
        object.__setattr__(self, "class_id", int(self.class_id))


class SupportsDetect(Protocol):
    """Anything with a detector's ``detect`` (e.g. :class:`spotlight.detect.YoloDetector`)."""

    def detect(
        self, rgb: Any, *, conf: float = ..., iou: float = ..., imgsz: int = ..., max_det: int = ...
    ) -> list[Detection]:
        """Detections in one (H, W, 3) uint8 RGB image."""
        ...


class FramePoints(NamedTuple):
    """Valid 3D points of an :class:`RGBDFrame` (or of a box in it)."""

    points_world: PointsF64  # (M, 3) metres, world frame
    uv: FloatArray  # (M, 2) pixel (u, v) of each point
    valid: BoolArray  # (H, W) or (h, w) for a box: which pixels had a depth measurement


def _readonly(a: npt.NDArray[Any]) -> npt.NDArray[Any]:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, slots=True)
class RGBDFrame:
    """A posed RGB-D image.

    Args:
        rgb: (H, W, 3) uint8 RGB (grayscale and RGBA are converted).
        depth: (H, W) depth. float32/float64 in metres (0 or NaN = missing), or an unsigned integer
            image (e.g. uint16 millimetres) together with ``depth_scale`` (metres per unit).
        intrinsics: Pinhole camera of both images (they are registered), size (W, H).
        T_world_camera: Camera pose, a :class:`~spotlight.geometry.Transform` or (4, 4) array.
        timestamp: Optional capture time in seconds.
        depth_scale: Metres per depth unit; required for integer depth and ignored for float depth.

    After construction ``depth`` is always (H, W) float32 metres.
    """

    rgb: ImageU8
    depth: DepthF32
    intrinsics: CameraIntrinsics
    T_world_camera: Transform
    timestamp: float | None = None
    depth_scale: float | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        rgb = as_rgb_image("rgb", self.rgb)
        depth = self.depth
        if not isinstance(depth, np.ndarray) or depth.ndim != 2:
            got = depth.shape if isinstance(depth, np.ndarray) else type(depth).__name__
            raise InvalidInputError(f"depth: expected an (H, W) array, got {got}", argument="depth")
        if np.issubdtype(depth.dtype, np.integer):
            if self.depth_scale is None:
                raise InvalidInputError(
                    f"depth: integer depth ({depth.dtype}) needs depth_scale (metres per unit, e.g. 0.001 for mm)",
                    argument="depth_scale",
                )
            scale = check_in_range("depth_scale", self.depth_scale, 1e-9, 1e3)
            depth = depth.astype(np.float32) * np.float32(scale)
        elif np.issubdtype(depth.dtype, np.floating):
            depth = depth.astype(np.float32, copy=True)
        else:
            raise InvalidInputError(
                f"depth: expected float metres or integer units, got {depth.dtype}",
                argument="depth",
            )
        if depth.shape != rgb.shape[:2]:
            raise InvalidInputError(
                f"depth: shape {depth.shape} does not match rgb {rgb.shape[:2]}", argument="depth"
            )
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise InvalidInputError(
                "intrinsics: expected a CameraIntrinsics", argument="intrinsics"
            )
        if self.intrinsics.shape != depth.shape:
            raise InvalidInputError(
                f"intrinsics: size {self.intrinsics.width}×{self.intrinsics.height} does not match the "
                f"{depth.shape[1]}×{depth.shape[0]} images",
                argument="intrinsics",
            )
        if self.timestamp is not None:
            object.__setattr__(self, "timestamp", check_finite_number("timestamp", self.timestamp))
        object.__setattr__(self, "rgb", _readonly(rgb.copy() if rgb is self.rgb else rgb))
        object.__setattr__(self, "depth", _readonly(depth))
        object.__setattr__(
            self, "T_world_camera", as_transform(self.T_world_camera, "T_world_camera")
        )

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return (int(self.depth.shape[0]), int(self.depth.shape[1]))

    def valid_depth(self) -> BoolArray:
        """(H, W) bool: finite, positive depth."""
        d = self.depth
        out: BoolArray = np.isfinite(d) & (d > 0)
        return out

    def points(self, *, bbox: BBox | None = None, stride: int = 1) -> FramePoints:
        """World-frame points of all valid pixels, or of those inside ``bbox``.

        Args:
            bbox: Restrict to pixels whose centres (integer coordinates) lie in this box, borders
                included (clipped to the image).
            stride: Keep every ``stride``-th pixel along both axes.

        Returns:
            :class:`FramePoints` with (M, 3) world points, their (M, 2) pixels and the validity
            mask of the (cropped, strided) region.
        """
        stride = check_positive_int("stride", stride)
        H, W = self.shape
        u0, v0, u1, v1 = 0, 0, W, H
        if bbox is not None:
            b = bbox.clip(W, H)
            u0, v0 = int(np.ceil(b.x1)), int(np.ceil(b.y1))
            u1, v1 = min(W, int(np.floor(b.x2)) + 1), min(H, int(np.floor(b.y2)) + 1)
        z = self.depth[v0:v1:stride, u0:u1:stride]
        valid = np.isfinite(z) & (z > 0)
        vv, uu = np.nonzero(valid)
        u = (uu * stride + u0).astype(np.float64)
        v = (vv * stride + v0).astype(np.float64)
        zz = z[valid].astype(np.float64)
        K = self.intrinsics
        pts_cam = np.stack([(u - K.cx) / K.fx * zz, (v - K.cy) / K.fy * zz, zz], axis=1)
        return FramePoints(self.T_world_camera.apply(pts_cam), np.stack([u, v], axis=1), valid)


@dataclass(frozen=True, slots=True)
class ElementPose:
    """A functional element's world-frame centre (m) and unit interaction normal.

    The normal points out of the surface, towards free space. A non-unit (non-zero) normal is
    normalised.
    """

    center: Vec3
    normal: Vec3

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _readonly(as_array("center", self.center, (3,)).copy()))
        object.__setattr__(self, "normal", _readonly(as_unit_vector("normal", self.normal).copy()))

    def distance_to(self, other: ElementPose) -> float:
        """Euclidean distance between centres, metres."""
        return float(np.linalg.norm(self.center - other.center))

    def angle_to(self, other: ElementPose) -> float:
        """Angle between normals, radians in [0, π]."""
        return float(np.arccos(np.clip(self.normal @ other.normal, -1.0, 1.0)))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ElementPose):
            return NotImplemented
        return bool(
            np.array_equal(self.center, other.center) and np.array_equal(self.normal, other.normal)
        )

    def __hash__(self) -> int:
        return hash((self.center.tobytes(), self.normal.tobytes()))


class MotionType(str, enum.Enum):
    """Kind of motion a primitive asks for."""

    TRANSLATION = "translation"
    ROTATION = "rotation"


_SCENEFUN3D_TYPES = {MotionType.TRANSLATION: "trans", MotionType.ROTATION: "rot"}


@dataclass(frozen=True, slots=True)
class MotionPrimitive:
    """``φ(t, a, o)``: a motion type, a unit axis and an origin, all in the world frame.

    For a push (``TRANSLATION``) the gripper moves along ``-axis`` through ``origin`` (the contact
    point); for a turn (``ROTATION``) it rotates about ``axis`` through ``origin``.

    Args:
        type: :class:`MotionType`.
        axis: (3,) unit vector (normalised if not unit).
        origin: (3,) point, metres.
        label: Optional human-readable tag, e.g. ``"top push"``.
    """

    type: MotionType
    axis: Vec3
    origin: Vec3
    label: str = ""

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "type", MotionType(self.type))
        except ValueError as exc:
            raise InvalidInputError(
                f"type: expected one of {[m.value for m in MotionType]}, got {self.type!r}",
                argument="type",
            ) from exc
        object.__setattr__(self, "axis", _readonly(as_unit_vector("axis", self.axis).copy()))
        object.__setattr__(self, "origin", _readonly(as_array("origin", self.origin, (3,)).copy()))

    def to_scenefun3d(self) -> dict[str, Any]:
        """A SceneFun3D-style record: ``motion_type`` ("trans"/"rot"), ``motion_dir``, ``motion_origin``."""
        return {
            "motion_type": _SCENEFUN3D_TYPES[self.type],
            "motion_dir": self.axis.tolist(),
            "motion_origin": self.origin.tolist(),
        }

    @classmethod
    def from_scenefun3d(cls, record: dict[str, Any]) -> MotionPrimitive:
        """Inverse of :meth:`to_scenefun3d`.

        Raises:
            InvalidInputError: For a missing key or an unknown ``motion_type``.
        """
        inverse = {v: k for k, v in _SCENEFUN3D_TYPES.items()}
        for key in ("motion_type", "motion_dir", "motion_origin"):
            if key not in record:
                raise InvalidInputError(f"record: missing key {key!r}", argument=f"record.{key}")
        if record["motion_type"] not in inverse:
            raise InvalidInputError(
                f"record: motion_type must be 'trans' or 'rot', got {record['motion_type']!r}",
                argument="record.motion_type",
            )
        return cls(inverse[record["motion_type"]], record["motion_dir"], record["motion_origin"])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MotionPrimitive):
            return NotImplemented
        return (
            self.type == other.type
            and self.label == other.label
            and bool(
                np.array_equal(self.axis, other.axis) and np.array_equal(self.origin, other.origin)
            )
        )

    def __hash__(self) -> int:
        return hash((self.type, self.label, self.axis.tobytes(), self.origin.tobytes()))
