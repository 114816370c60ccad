"""World data: switches, handles, doors, drawers, lamps, static boxes; plain pydantic models.

Every vector is a world-frame tuple (metres); the world frame is z-up. A world serialises to
JSON with :meth:`World.to_json` and back with :meth:`World.from_json`, so users can write their
own worlds by hand.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, model_validator

from spotlight.errors import InvalidInputError
from spotlight.geometry import orthonormal_basis, rotation_about_axis
from spotlight.types import ElementPose

__all__ = [
    "Button",
    "Decor",
    "Drawer",
    "HandleElement",
    "Lamp",
    "Material",
    "StaticBox",
    "SwingDoor",
    "SwitchElement",
    "SwitchModel",
    "World",
]

Vec3T = tuple[float, float, float]
Vec2T = tuple[float, float]
RGB = tuple[float, float, float]

SwitchModel = Literal[
    "push_single",
    "push_double_side",
    "push_double_stacked",
    "rocker_arrows",
    "rotary_knob",
    "toggle_lever",
    "push_black",
    "push_small",
    "multi_gang",
]

ButtonAction = Literal["toggle", "rocker", "turn", "lever"]

_CFG = ConfigDict(extra="forbid", validate_assignment=True)


def _unit(v: Any) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    return a / float(np.linalg.norm(a))


def _tup(v: Any) -> Vec3T:
    a = np.asarray(v, dtype=np.float64)
    return (float(a[0]), float(a[1]), float(a[2]))


class Material(BaseModel):
    """A surface: albedo colour in [0, 1], a procedural texture and an emissive colour."""

    model_config = _CFG
    color: RGB
    texture: Literal["plain", "paint", "wood", "tiles", "fabric", "metal"] = "plain"
    texture_strength: float = 0.06
    texture_scale: float = 1.0


class StaticBox(BaseModel):
    """A box of ``size`` (local x, y, z) centred at ``center`` and rotated ``yaw`` about +z."""

    model_config = _CFG
    name: str
    center: Vec3T
    size: Vec3T
    yaw: float = 0.0
    material: Material


class Button(BaseModel):
    """One actuated part of a switch: a push button, a rocker, a knob or a lever.

    Attributes:
        button_id: Unique id, ``"<switch_id>/b<k>"``.
        action: ``toggle`` (press anywhere toggles), ``rocker`` (top half on, bottom half off),
            ``turn`` (a rotary knob, turned about ``press_direction``) or ``lever`` (a toggle
            lever, rotated about the switch's horizontal axis).
        center: World point on the front face of the part (for a lever: its pivot).
        size: (lateral, vertical) extent in metres (knob: diameter, diameter).
        protrusion: How far the front face stands out of the plate, metres.
        press_direction: World unit vector the gripper moves along to press (= -normal).
        state: On (True) or off.
    """

    model_config = _CFG
    button_id: str
    action: ButtonAction
    center: Vec3T
    size: Vec2T
    protrusion: float
    press_direction: Vec3T
    state: bool = False
    symbol: Literal["none", "arrows", "dot", "line"] = "none"

    def press_points(self, vertical: Any) -> list[Vec3T]:
        """World points where a press actuates this part (rocker: centres of both halves)."""
        c = np.asarray(self.center)
        if self.action == "rocker":
            v = np.asarray(vertical, dtype=np.float64)
            q = self.size[1] / 4
            return [_tup(c + q * v), _tup(c - q * v)]
        return [self.center]


class SwitchElement(BaseModel):
    """A wall switch: a casing plate with one or more actuated parts.

    ``center`` is the centre of the casing's front face (the annotation target), ``normal``
    the outward unit normal; ``plate_size`` is (lateral, vertical) and ``plate_depth`` how far
    the plate stands out of its mounting surface.
    """

    model_config = _CFG
    element_id: str
    kind: Literal["switch"] = "switch"
    model: SwitchModel
    center: Vec3T
    normal: Vec3T
    plate_size: Vec2T
    plate_depth: float = 0.01
    plate_color: RGB = (0.92, 0.92, 0.9)
    button_color: RGB = (0.95, 0.95, 0.93)
    buttons: list[Button]

    @property
    def pose(self) -> ElementPose:
        """Ground-truth :class:`ElementPose` (casing centre, outward normal)."""
        return ElementPose(np.asarray(self.center), np.asarray(self.normal))

    @property
    def state(self) -> tuple[bool, ...]:
        """On/off state of every button, in order."""
        return tuple(b.state for b in self.buttons)

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lateral, vertical, normal) unit vectors of the casing (world frame)."""
        return orthonormal_basis(np.asarray(self.normal))

    def casing_corners(self) -> np.ndarray:
        """(8, 3) world corners of the casing plate (front face and back face)."""
        lat, ver, n = self.axes()
        c = np.asarray(self.center)
        hw, hh = self.plate_size[0] / 2, self.plate_size[1] / 2
        pts = [
            c + sx * hw * lat + sy * hh * ver + dz * n
            for sx in (-1, 1)
            for sy in (-1, 1)
            for dz in (-self.plate_depth, 0.0)
        ]
        return np.array(pts)

    def outline_points(self) -> np.ndarray:
        """(N, 3) world points whose image hull is the element's silhouette (plate and parts)."""
        lat, ver, n = self.axes()
        pts = [self.casing_corners()]
        for b in self.buttons:
            bc = np.asarray(b.center)
            if b.action == "turn":
                ang = np.linspace(0, 2 * np.pi, 48, endpoint=False)
                ring = np.cos(ang)[:, None] * lat + np.sin(ang)[:, None] * ver
                r = b.size[0] / 2
                pts += [bc + r * ring, bc - b.protrusion * n + r * ring]
            elif b.action == "lever":
                tilt = np.deg2rad(25.0 if b.state else -25.0)
                d = np.cos(tilt) * n + np.sin(tilt) * ver
                for sx in (-1, 1):
                    for sy in (-1, 1):
                        off = sx * 0.0035 * lat + sy * 0.0035 * np.cross(d, lat)
                        pts.append(np.stack([bc + off, bc + off + b.protrusion * d]))
            else:
                hw, hh = b.size[0] / 2, b.size[1] / 2
                pts.append(
                    np.array(
                        [
                            bc + sx * hw * lat + sy * hh * ver + dz * n
                            for sx in (-1, 1)
                            for sy in (-1, 1)
                            for dz in (-b.protrusion, 0.0)
                        ]
                    )
                )
        return np.concatenate(pts)


class HandleElement(BaseModel):
    """A door or drawer handle (bar). ``center``/``normal`` follow the articulation's state."""

    model_config = _CFG
    element_id: str
    kind: Literal["door_handle", "drawer_handle"]
    articulation_id: str
    center: Vec3T
    normal: Vec3T
    axis: Vec3T  # unit, along the bar
    length: float
    bar_radius: float = 0.01
    standoff: float = 0.05  # bar distance from the front surface
    color: RGB = (0.75, 0.75, 0.78)

    @property
    def pose(self) -> ElementPose:
        """Ground-truth :class:`ElementPose` (bar centre, outward normal of the front)."""
        return ElementPose(np.asarray(self.center), np.asarray(self.normal))


Element = Annotated[SwitchElement | HandleElement, Field(discriminator="kind")]


class SwingDoor(BaseModel):
    """A door leaf rotating about a hinge axis.

    Attributes:
        hinge_origin: World point at the bottom of the hinge axis.
        hinge_axis: Unit hinge axis (usually +z).
        closed_direction: Unit horizontal vector from the hinge to the latch edge when closed.
        front_normal: Unit normal of the front face (the handle side) when closed; the door
            opens towards it (a pull door seen from the front).
        width, height, thickness: Leaf size, metres.
        angle: Opening angle, radians (0 = closed, up to ``max_angle``).
        handle_offset: (distance from the hinge along the leaf, height above the bottom) of
            the handle centre, metres.
    """

    model_config = _CFG
    door_id: str
    hinge_origin: Vec3T
    hinge_axis: Vec3T = (0.0, 0.0, 1.0)
    closed_direction: Vec3T
    front_normal: Vec3T
    width: float = 0.8
    height: float = 2.0
    thickness: float = 0.04
    angle: float = 0.0
    max_angle: float = math.radians(100)
    handle_id: str
    handle_offset: Vec2T = (0.72, 1.0)
    color: RGB = (0.85, 0.82, 0.76)

    @property
    def opening_sign(self) -> float:
        """+1 or -1: the sign of the rotation about ``hinge_axis`` that opens the door."""
        s = float(np.dot(np.cross(self.closed_direction, self.front_normal), self.hinge_axis))
        return 1.0 if s >= 0 else -1.0

    def leaf_frame(self, angle: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(along, normal, axis) unit vectors of the leaf at ``angle`` (default: current)."""
        a = self.angle if angle is None else angle
        R = rotation_about_axis(self.hinge_axis, self.opening_sign * a)
        return (
            R @ _unit(self.closed_direction),
            R @ _unit(self.front_normal),
            _unit(self.hinge_axis),
        )

    def leaf_box(self, angle: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(center, size, R) of the leaf: size along (leaf, normal, axis), R columns = those axes."""
        along, nrm, ax = self.leaf_frame(angle)
        c = (
            np.asarray(self.hinge_origin)
            + along * self.width / 2
            + ax * self.height / 2
            - nrm * self.thickness / 2
        )
        return c, np.array([self.width, self.thickness, self.height]), np.stack([along, nrm, ax], 1)

    def handle_pose(self, angle: float | None = None) -> tuple[Vec3T, Vec3T]:
        """World (center, outward normal) of the handle bar at ``angle``."""
        along, nrm, ax = self.leaf_frame(angle)
        c = (
            np.asarray(self.hinge_origin)
            + along * self.handle_offset[0]
            + ax * self.handle_offset[1]
            + nrm * 0.05
        )
        return _tup(c), _tup(nrm)


class Drawer(BaseModel):
    """A drawer sliding along ``axis`` (unit, pointing out of the cabinet = pull direction).

    ``closed_front_center`` is the centre of the front panel's outer face when closed;
    ``front_size`` is (width, height) and ``body_depth`` the depth of the drawer box.
    """

    model_config = _CFG
    drawer_id: str
    closed_front_center: Vec3T
    axis: Vec3T
    front_size: Vec2T = (0.5, 0.18)
    front_thickness: float = 0.02
    body_depth: float = 0.45
    extension: float = 0.0
    max_extension: float = 0.4
    handle_id: str
    color: RGB = (0.7, 0.55, 0.38)

    def front_center(self, extension: float | None = None) -> np.ndarray:
        """World centre of the front's outer face at ``extension`` (default: current)."""
        e = self.extension if extension is None else extension
        out: np.ndarray = np.asarray(self.closed_front_center) + e * _unit(self.axis)
        return out

    def handle_pose(self, extension: float | None = None) -> tuple[Vec3T, Vec3T]:
        """World (center, outward normal) of the handle bar."""
        return _tup(self.front_center(extension) + 0.035 * _unit(self.axis)), _tup(_unit(self.axis))


class Lamp(BaseModel):
    """A ceiling or standing lamp; ``position`` is the centre of its shade (bulb)."""

    model_config = _CFG
    lamp_id: str
    kind: Literal["ceiling", "standing"]
    position: Vec3T
    state: bool = False
    intensity: float = 1.0
    light_color: RGB = (1.0, 0.92, 0.78)
    shade_color: RGB = (0.86, 0.78, 0.6)
    shade_radius: float = 0.17
    shade_height: float = 0.16


class Decor(BaseModel):
    """A wall-mounted distractor that is not a switch: socket, picture frame or thermostat."""

    model_config = _CFG
    decor_id: str
    kind: Literal["socket", "frame", "thermostat", "vent"]
    center: Vec3T
    normal: Vec3T
    size: Vec2T
    depth: float = 0.01
    color: RGB = (0.92, 0.92, 0.9)


class World(BaseModel):
    """A complete simulated world: static geometry, elements, articulations, lamps, wiring.

    Attributes:
        wiring: Hidden ground truth: ``(switch_id, lamp_id)`` pairs. Operating any button of
            a switch toggles every lamp wired to it, unless ``button_wiring`` names lamps for
            that button, in which case only those toggle.
        ambient: Ambient light level (≈ daylight) in [0, 1].
        robot_start: (x, y, yaw) where a simulated robot starts.
    """

    model_config = ConfigDict(extra="forbid", validate_assignment=False)
    name: str
    seed: int = 0
    boxes: list[StaticBox] = Field(default_factory=list)
    elements: list[Element] = Field(default_factory=list)
    doors: list[SwingDoor] = Field(default_factory=list)
    drawers: list[Drawer] = Field(default_factory=list)
    lamps: list[Lamp] = Field(default_factory=list)
    decor: list[Decor] = Field(default_factory=list)
    wiring: set[tuple[str, str]] = Field(default_factory=set)
    button_wiring: set[tuple[str, str]] = Field(default_factory=set)
    ambient: float = 0.4
    key_light: Vec3T = (0.35, -0.25, 0.9)
    key_strength: float = 0.3
    sky_color: RGB = (0.0, 0.0, 0.0)
    floor_bounds: list[tuple[float, float, float, float]] = Field(default_factory=list)
    robot_start: Vec3T = (0.0, 0.0, 0.0)
    _cache: dict[str, Any] = PrivateAttr(default_factory=dict)

    @model_validator(mode="after")
    def _check_refs(self) -> World:
        ids = [e.element_id for e in self.elements]
        if len(set(ids)) != len(ids):
            raise ValueError("element ids must be unique")
        switches = {e.element_id for e in self.elements if isinstance(e, SwitchElement)}
        lamps = {lp.lamp_id for lp in self.lamps}
        for s, lamp in self.wiring:
            if s not in switches or lamp not in lamps:
                raise ValueError(f"wiring ({s!r}, {lamp!r}) names an unknown switch or lamp")
        buttons = {b.button_id: e.element_id for e in self.switches for b in e.buttons}
        for b, lamp in self.button_wiring:
            if b not in buttons or (buttons[b], lamp) not in self.wiring:
                raise ValueError(f"button_wiring ({b!r}, {lamp!r}) is not covered by wiring")
        return self

    # -- look-ups -------------------------------------------------------------------------------
    @property
    def switches(self) -> list[SwitchElement]:
        """The switch elements."""
        return [e for e in self.elements if isinstance(e, SwitchElement)]

    @property
    def handles(self) -> list[HandleElement]:
        """The door and drawer handle elements."""
        return [e for e in self.elements if isinstance(e, HandleElement)]

    def element(self, element_id: str) -> SwitchElement | HandleElement:
        """The element with ``element_id``.

        Raises:
            InvalidInputError: For an unknown id (the message lists the known ones).
        """
        for e in self.elements:
            if e.element_id == element_id:
                return e
        raise InvalidInputError(
            f"element_id: unknown {element_id!r}; known: {[e.element_id for e in self.elements]}",
            argument="element_id",
        )

    def lamp(self, lamp_id: str) -> Lamp:
        """The lamp with ``lamp_id``.

        Raises:
            InvalidInputError: For an unknown id.
        """
        for lp in self.lamps:
            if lp.lamp_id == lamp_id:
                return lp
        raise InvalidInputError(
            f"lamp_id: unknown {lamp_id!r}; known: {[lp.lamp_id for lp in self.lamps]}",
            argument="lamp_id",
        )

    def door(self, door_id: str) -> SwingDoor:
        """The swing door with ``door_id``."""
        for d in self.doors:
            if d.door_id == door_id:
                return d
        raise InvalidInputError(f"door_id: unknown {door_id!r}", argument="door_id")

    def drawer(self, drawer_id: str) -> Drawer:
        """The drawer with ``drawer_id``."""
        for d in self.drawers:
            if d.drawer_id == drawer_id:
                return d
        raise InvalidInputError(f"drawer_id: unknown {drawer_id!r}", argument="drawer_id")

    def lamps_of(self, switch_id: str, button_id: str | None = None) -> list[str]:
        """Lamp ids toggled by ``switch_id`` (by its button ``button_id`` when given)."""
        wired = sorted(lamp for s, lamp in self.wiring if s == switch_id)
        if button_id is None:
            return wired
        sw = self.element(switch_id)
        own = {b.button_id for b in sw.buttons} if isinstance(sw, SwitchElement) else set()
        specific = sorted(lamp for b, lamp in self.button_wiring if b == button_id)
        any_specific = any(b in own for b, _ in self.button_wiring)
        return specific if any_specific else wired

    # -- state changes --------------------------------------------------------------------------
    def operate_button(self, button_id: str, new_state: bool) -> list[str]:
        """Set a button's state; when it changes, toggle its wired lamps. Returns the toggled lamps."""
        for sw in self.switches:
            for b in sw.buttons:
                if b.button_id == button_id:
                    if b.state == new_state:
                        return []
                    b.state = new_state
                    toggled = self.lamps_of(sw.element_id, button_id)
                    for lamp_id in toggled:
                        lp = self.lamp(lamp_id)
                        lp.state = not lp.state
                    self._cache.clear()
                    return toggled
        raise InvalidInputError(f"button_id: unknown {button_id!r}", argument="button_id")

    def set_door_angle(self, door_id: str, angle: float) -> None:
        """Open a door to ``angle`` radians (clipped to [0, max_angle]); moves its handle."""
        d = self.door(door_id)
        d.angle = float(np.clip(angle, 0.0, d.max_angle))
        h = self.element(d.handle_id)
        c, n = d.handle_pose()
        along, _, _ = d.leaf_frame()
        if isinstance(h, HandleElement):
            h.center, h.normal, h.axis = c, n, _tup(along)
        self._cache.clear()

    def set_drawer_extension(self, drawer_id: str, extension: float) -> None:
        """Pull a drawer out to ``extension`` metres (clipped to [0, max_extension])."""
        d = self.drawer(drawer_id)
        d.extension = float(np.clip(extension, 0.0, d.max_extension))
        h = self.element(d.handle_id)
        if isinstance(h, HandleElement):
            h.center, h.normal = d.handle_pose()
        self._cache.clear()

    def state_key(self) -> tuple[Any, ...]:
        """Hashable summary of everything that changes geometry or lighting."""
        return (
            tuple(b.state for s in self.switches for b in s.buttons),
            tuple(lp.state for lp in self.lamps),
            tuple(d.angle for d in self.doors),
            tuple(d.extension for d in self.drawers),
        )

    # -- persistence ----------------------------------------------------------------------------
    def to_json(self, path: str | Path | None = None) -> str:
        """Serialise to JSON (and write it to ``path`` when given)."""
        text = self.model_dump_json(indent=1)
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text

    @classmethod
    def from_json(cls, source: str | Path) -> World:
        """Load a world from a JSON file path or a JSON string.

        Raises:
            InvalidInputError: If the JSON does not describe a valid world.
        """
        text = str(source)
        if not text.lstrip().startswith("{"):
            text = Path(source).read_text(encoding="utf-8")
        try:
            return cls.model_validate(json.loads(text))
        except (ValueError, TypeError) as exc:
            raise InvalidInputError(f"source: not a valid world: {exc}", argument="source") from exc

    def copy_world(self) -> World:
        """A deep, independent copy (state included; render caches are not copied)."""
        return type(self).model_validate(self.model_dump())

    def __deepcopy__(self, memo: dict[int, Any] | None = None) -> World:
        return self.copy_world()
