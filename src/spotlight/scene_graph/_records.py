"""Typed node and relation records of the scene graph.

A node is ``v_i = (ξ_i, c_i, Φ_i, s_i)`` of the paper plus bookkeeping: a pose (or ``None`` when
only a centroid is known), a class label, motion primitives and a state, with the centroid, an
oriented box, a confidence and where the node came from. All records are frozen dataclasses; the
graph replaces them instead of mutating them.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, TypeAlias

import numpy as np

from spotlight._checks import as_array, check_finite_number, check_in_range
from spotlight._typing import BoolArray, Mat3, PointsF64, Vec3
from spotlight.errors import InvalidInputError
from spotlight.types import ElementPose, MotionPrimitive

__all__ = [
    "LAMP_LABELS",
    "SWITCH_LABELS",
    "AttributeValue",
    "ControlEvidence",
    "NodeKind",
    "NodeState",
    "OrientedBox",
    "Relation",
    "RelationKind",
    "SceneNode",
    "kind_from_label",
]

#: Values allowed in ``SceneNode.attributes`` / ``Relation.attributes`` (JSON and GraphML scalars).
AttributeValue: TypeAlias = str | int | float | bool
#: ``"on"``/``"off"`` for lamps and switches, an opening (door angle in radians, drawer
#: extension in metres) for doors and drawers, ``None`` when unknown or not applicable.
NodeState: TypeAlias = Literal["on", "off"] | float | None


class NodeKind(str, enum.Enum):
    """What role a node plays; decides which states and relations it may have."""

    OBJECT = "object"
    LAMP = "lamp"
    SWITCH = "switch"
    DOOR = "door"
    DRAWER = "drawer"


class RelationKind(str, enum.Enum):
    """Edge types. ``controls`` is learned by interaction; ``near``/``on`` are geometric."""

    CONTROLS = "controls"
    NEAR = "near"
    ON = "on"


#: Class labels (lower case) that make a node a lamp / a switch when no kind is given.
LAMP_LABELS = frozenset(
    {"lamp", "ceiling lamp", "ceiling light", "floor lamp", "table lamp", "desk lamp", "light"}
)
SWITCH_LABELS = frozenset({"light switch", "switch", "lightswitch", "light_switch"})
_DOOR_LABELS = frozenset({"door", "swing door", "cabinet door", "refrigerator door"})
_DRAWER_LABELS = frozenset({"drawer"})


def kind_from_label(label: str) -> NodeKind:
    """The :class:`NodeKind` a class label implies (``OBJECT`` for anything unknown).

    Examples:
        >>> kind_from_label("Light Switch").value
        'switch'
    """
    key = label.strip().lower()
    if key in LAMP_LABELS:
        return NodeKind.LAMP
    if key in SWITCH_LABELS:
        return NodeKind.SWITCH
    if key in _DOOR_LABELS:
        return NodeKind.DOOR
    if key in _DRAWER_LABELS:
        return NodeKind.DRAWER
    return NodeKind.OBJECT


def _readonly(a: np.ndarray[Any, Any]) -> np.ndarray[Any, Any]:
    a.setflags(write=False)
    return a


def _check_attributes(name: str, value: Any) -> dict[str, AttributeValue]:
    if not isinstance(value, Mapping):
        raise InvalidInputError(
            f"{name}: expected a mapping, got {type(value).__name__}", argument=name
        )
    out: dict[str, AttributeValue] = {}
    for k, v in value.items():
        if not isinstance(k, str):
            raise InvalidInputError(f"{name}: keys must be str, got {k!r}", argument=name)
        if isinstance(v, (np.integer, np.floating, np.bool_)):
            v = v.item()
        if not isinstance(v, (str, int, float, bool)):
            raise InvalidInputError(
                f"{name}[{k!r}]: values must be str/int/float/bool, got {type(v).__name__}",
                argument=name,
            )
        if isinstance(v, float) and not math.isfinite(v):
            raise InvalidInputError(f"{name}[{k!r}]: must be finite, got {v}", argument=name)
        out[k] = v
    return out


def _min_area_yaw(xy: np.ndarray[Any, Any]) -> float:
    """Yaw (rad) of the minimum-area rectangle around 2-D points (rotating calipers on the hull)."""
    if len(xy) < 3 or np.ptp(xy, axis=0).min() < 1e-12:
        if len(xy) >= 2:
            d = xy[np.argmax(np.linalg.norm(xy - xy[0], axis=1))] - xy[0]
            if np.linalg.norm(d) > 1e-12:
                return float(np.arctan2(d[1], d[0]))
        return 0.0
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = xy[ConvexHull(xy).vertices]
    except QhullError:  # collinear points
        d = xy[np.argmax(np.linalg.norm(xy - xy[0], axis=1))] - xy[0]
        return float(np.arctan2(d[1], d[0]))
    edges = np.roll(hull, -1, axis=0) - hull
    angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
    c, s = np.cos(angles), np.sin(angles)
    # hull points in each candidate frame: x' = c x + s y, y' = -s x + c y
    xr = hull[:, 0][None, :] * c[:, None] + hull[:, 1][None, :] * s[:, None]
    yr = -hull[:, 0][None, :] * s[:, None] + hull[:, 1][None, :] * c[:, None]
    area = np.ptp(xr, axis=1) * np.ptp(yr, axis=1)
    return float(angles[int(np.argmin(area))])


@dataclass(frozen=True, slots=True)
class OrientedBox:
    """A box in the world frame.

    ``center`` (3,) m, full side lengths ``extent`` (3,) m and the rotation ``R_world_box``
    (3, 3) whose columns are the box axes.
    """

    center: Vec3
    extent: Vec3
    R_world_box: Mat3 = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _readonly(as_array("center", self.center, (3,)).copy()))
        extent = as_array("extent", self.extent, (3,)).copy()
        if np.any(extent < 0):
            raise InvalidInputError(
                f"extent: must be >= 0, got {extent.tolist()}", argument="extent"
            )
        object.__setattr__(self, "extent", _readonly(extent))
        R = as_array("R_world_box", self.R_world_box, (3, 3))
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
            raise InvalidInputError(
                "R_world_box: must be a rotation matrix", argument="R_world_box"
            )
        object.__setattr__(self, "R_world_box", _readonly(R.copy()))

    @classmethod
    def from_points(cls, points: Any, *, gravity_aligned: bool = True) -> OrientedBox:
        """Fit a box to (N, 3) world points.

        Args:
            points: (N, 3) world-frame points, N >= 1.
            gravity_aligned: Keep the box's z axis on world z and fit only the yaw (the usual
                choice indoors); otherwise use the points' principal axes.

        Raises:
            InvalidInputError: For an empty or non-finite point set.
        """
        pts = as_array("points", points, (None, 3))
        if len(pts) == 0:
            raise InvalidInputError("points: need at least one point", argument="points")
        mean = pts.mean(axis=0)
        centred = pts - mean
        if gravity_aligned:
            R = np.eye(3)
            yaw = _min_area_yaw(centred[:, :2])
            c, s = np.cos(yaw), np.sin(yaw)
            R[:2, :2] = [[c, -s], [s, c]]
        else:
            if len(pts) >= 3:
                _, _, vt = np.linalg.svd(centred, full_matrices=False)
                R = vt.T.copy()
                if np.linalg.det(R) < 0:
                    R[:, 2] = -R[:, 2]
            else:
                R = np.eye(3)
        local = centred @ R
        lo, hi = local.min(axis=0), local.max(axis=0)
        return cls(mean + R @ ((lo + hi) / 2), hi - lo, R)

    @property
    def volume(self) -> float:
        """m³."""
        return float(np.prod(self.extent))

    def corners(self) -> PointsF64:
        """(8, 3) world corners."""
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        out: PointsF64 = self.center + (signs * self.extent / 2) @ self.R_world_box.T
        return out

    def contains(self, points: Any, *, margin: float = 0.0) -> BoolArray:
        """(N,) bool: which (N, 3) world points lie inside (grown by ``margin`` metres)."""
        pts = as_array("points", points, (None, 3))
        local = (pts - self.center) @ self.R_world_box
        out: BoolArray = np.all(np.abs(local) <= self.extent / 2 + margin, axis=1)
        return out

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, OrientedBox):
            return NotImplemented
        return all(
            np.array_equal(a, b)
            for a, b in zip(
                (self.center, self.extent, self.R_world_box),
                (other.center, other.extent, other.R_world_box),
                strict=True,
            )
        )

    def __hash__(self) -> int:
        return hash((self.center.tobytes(), self.extent.tobytes(), self.R_world_box.tobytes()))


@dataclass(frozen=True, slots=True)
class SceneNode:
    """One vertex of the scene graph.

    Args:
        id: Unique node id (non-empty string; the simulator shares its element ids).
        label: Class name, e.g. ``"lamp"``, ``"light switch"``, ``"cabinet"``.
        centroid: (3,) world-frame centre in metres.
        kind: Role of the node; ``OBJECT`` (the default) is upgraded from ``label`` by
            :func:`kind_from_label`, so ``label="lamp"`` gives a lamp.
        class_id: Integer class id of the segmentation model, when there is one.
        box: Oriented bounding box, when known.
        pose: :class:`~spotlight.types.ElementPose` (centre + interaction normal), or ``None``.
        primitives: Motion primitives ``Φ_i`` (world frame).
        state: ``"on"``/``"off"``/``None`` for lamps and switches; a float opening (door angle
            in radians, drawer extension in metres) or ``None`` for doors and drawers; ``None``
            for other objects.
        confidence: Detection / segmentation score in [0, 1].
        provenance: Where the node came from, e.g. ``"instance_segmentation"``,
            ``"switch_detection"``, ``"simulator"``.
        attributes: Extra str/int/float/bool values (JSON and GraphML safe).
    """

    id: str
    label: str
    centroid: Vec3
    kind: NodeKind = NodeKind.OBJECT
    class_id: int | None = None
    box: OrientedBox | None = None
    pose: ElementPose | None = None
    primitives: tuple[MotionPrimitive, ...] = ()
    state: NodeState = None
    confidence: float = 1.0
    provenance: str = ""
    attributes: Mapping[str, AttributeValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id:
            raise InvalidInputError(
                f"id: must be a non-empty string, got {self.id!r}", argument="id"
            )
        if not isinstance(self.label, str) or not self.label:
            raise InvalidInputError(
                f"label: node {self.id!r} needs a non-empty string label, got {self.label!r}",
                argument="label",
            )
        try:
            kind = NodeKind(self.kind)
        except ValueError as exc:
            raise InvalidInputError(
                f"kind: node {self.id!r}: expected one of {[k.value for k in NodeKind]}, got {self.kind!r}",
                argument="kind",
            ) from exc
        if kind is NodeKind.OBJECT:
            kind = kind_from_label(self.label)
        object.__setattr__(self, "kind", kind)
        object.__setattr__(
            self, "centroid", _readonly(as_array("centroid", self.centroid, (3,)).copy())
        )
        if self.class_id is not None and (
            isinstance(self.class_id, bool) or not isinstance(self.class_id, (int, np.integer))
        ):
            raise InvalidInputError(
                f"class_id: node {self.id!r}: must be an int or None, got {self.class_id!r}",
                argument="class_id",
            )
        if self.class_id is not None:
            object.__setattr__(self, "class_id", int(self.class_id))
        if self.box is not None and not isinstance(self.box, OrientedBox):
            raise InvalidInputError(
                f"box: node {self.id!r}: expected an OrientedBox", argument="box"
            )
        if self.pose is not None and not isinstance(self.pose, ElementPose):
            raise InvalidInputError(
                f"pose: node {self.id!r}: expected an ElementPose", argument="pose"
            )
        prims = tuple(self.primitives)
        for p in prims:
            if not isinstance(p, MotionPrimitive):
                raise InvalidInputError(
                    f"primitives: node {self.id!r}: expected MotionPrimitive items, got {type(p).__name__}",
                    argument="primitives",
                )
        object.__setattr__(self, "primitives", prims)
        object.__setattr__(self, "state", _check_state(self.id, kind, self.state))
        object.__setattr__(
            self, "confidence", check_in_range("confidence", self.confidence, 0.0, 1.0)
        )
        if not isinstance(self.provenance, str):
            raise InvalidInputError("provenance: must be a string", argument="provenance")
        object.__setattr__(self, "attributes", _check_attributes("attributes", self.attributes))

    @property
    def position(self) -> Vec3:
        """The pose centre when there is a pose, else the centroid (world, m)."""
        return self.pose.center if self.pose is not None else self.centroid

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SceneNode):
            return NotImplemented
        return (
            self.id == other.id
            and self.label == other.label
            and self.kind == other.kind
            and bool(np.array_equal(self.centroid, other.centroid))
            and self.class_id == other.class_id
            and self.box == other.box
            and self.pose == other.pose
            and self.primitives == other.primitives
            and self.state == other.state
            and self.confidence == other.confidence
            and self.provenance == other.provenance
            and dict(self.attributes) == dict(other.attributes)
        )

    def __hash__(self) -> int:
        return hash((self.id, self.label, self.kind, self.centroid.tobytes()))


def _check_state(node_id: str, kind: NodeKind, state: Any) -> NodeState:
    if state is None:
        return None
    if kind in (NodeKind.LAMP, NodeKind.SWITCH):
        if state in ("on", "off"):
            return "on" if state == "on" else "off"
        raise InvalidInputError(
            f"state: {kind.value} {node_id!r} takes 'on', 'off' or None, got {state!r}",
            argument="state",
        )
    if kind in (NodeKind.DOOR, NodeKind.DRAWER):
        return check_finite_number("state", state)
    raise InvalidInputError(
        f"state: object {node_id!r} has no state (only lamps, switches, doors and drawers), got {state!r}",
        argument="state",
    )


@dataclass(frozen=True, slots=True)
class ControlEvidence:
    """Why a ``controls`` edge exists: one interaction and the VLM's verdict on the lamp.

    Args:
        interaction: Id of the interaction (a journal entry id, e.g. ``"op-0003"``).
        before_frame: Id of the lamp observation before the interaction.
        after_frame: Id of the lamp observation after it.
        verdict: The state change, e.g. ``"off_to_on"``, ``"on_to_off"``.
        confidence: Confidence of the verdict in [0, 1].
    """

    interaction: str
    before_frame: str
    after_frame: str
    verdict: str
    confidence: float = 1.0

    def __post_init__(self) -> None:
        for name in ("interaction", "before_frame", "after_frame", "verdict"):
            if not isinstance(getattr(self, name), str):
                raise InvalidInputError(f"{name}: must be a string", argument=name)
        object.__setattr__(
            self, "confidence", check_in_range("confidence", self.confidence, 0.0, 1.0)
        )


@dataclass(frozen=True, slots=True)
class Relation:
    """A typed directed edge ``source --kind--> target``.

    ``controls`` runs switch → lamp and carries :class:`ControlEvidence`; ``near`` is symmetric
    (stored in both directions) with ``attributes["distance"]``; ``on`` runs from the supported
    object to its support.
    """

    source: str
    target: str
    kind: RelationKind
    evidence: tuple[ControlEvidence, ...] = ()
    confidence: float = 1.0
    attributes: Mapping[str, AttributeValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "kind", RelationKind(self.kind))
        except ValueError as exc:
            raise InvalidInputError(
                f"kind: expected one of {[k.value for k in RelationKind]}, got {self.kind!r}",
                argument="kind",
            ) from exc
        ev = tuple(self.evidence)
        for e in ev:
            if not isinstance(e, ControlEvidence):
                raise InvalidInputError(
                    "evidence: expected ControlEvidence items", argument="evidence"
                )
        object.__setattr__(self, "evidence", ev)
        object.__setattr__(
            self, "confidence", check_in_range("confidence", self.confidence, 0.0, 1.0)
        )
        object.__setattr__(self, "attributes", _check_attributes("attributes", self.attributes))
