"""The built-in worlds: the paper's switch test rig and a small apartment."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from spotlight.errors import InvalidInputError
from spotlight.geometry import orthonormal_basis
from spotlight.sim._catalog import make_switch
from spotlight.sim._models import (
    RGB,
    Decor,
    Drawer,
    HandleElement,
    Lamp,
    Material,
    StaticBox,
    SwingDoor,
    World,
)

__all__ = ["WORLD_NAMES", "make_world"]

WALL_H = 2.6
WALL_T = 0.1


def _tup3(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _jit(rng: np.random.Generator, color: RGB, amount: float = 0.03) -> RGB:
    c = np.clip(np.asarray(color) + rng.uniform(-amount, amount, 3), 0.0, 1.0)
    return (float(c[0]), float(c[1]), float(c[2]))


def _paint(rng: np.random.Generator, color: RGB) -> Material:
    return Material(color=_jit(rng, color), texture="paint", texture_strength=0.05)


def _wall(
    name: str,
    start: tuple[float, float],
    end: tuple[float, float],
    mat: Material,
    openings: list[tuple[float, float, float]] = (),  # type: ignore[assignment]
) -> list[StaticBox]:
    """A straight wall (centred on the segment) with door openings (offset, width, height)."""
    (x0, y0), (x1, y1) = start, end
    L = math.hypot(x1 - x0, y1 - y0)
    yaw = math.atan2(y1 - y0, x1 - x0)
    ux, uy = (x1 - x0) / L, (y1 - y0) / L
    pieces: list[tuple[float, float, float, float]] = []  # (s0, s1, z0, z1)
    s = 0.0
    for off, w, h in sorted(openings):
        if off > s:
            pieces.append((s, off, 0.0, WALL_H))
        pieces.append((off, off + w, h, WALL_H))
        s = off + w
    if s < L:
        pieces.append((s, L, 0.0, WALL_H))
    out = []
    for k, (a, b, z0, z1) in enumerate(pieces):
        m = (a + b) / 2
        out.append(
            StaticBox(
                name=f"{name}_{k}",
                center=(x0 + ux * m, y0 + uy * m, (z0 + z1) / 2),
                size=(b - a, WALL_T, z1 - z0),
                yaw=yaw,
                material=mat,
            )
        )
    return out


def _test_rig(seed: int) -> World:
    rng = np.random.default_rng(seed)
    wood = Material(color=_jit(rng, (0.9, 0.89, 0.86), 0.02), texture="wood", texture_strength=0.04)
    panel = Material(
        color=_jit(rng, (0.62, 0.6, 0.57), 0.03), texture="wood", texture_strength=0.05
    )
    boxes = [
        StaticBox(
            name="floor",
            center=(0.0, 0.0, -0.05),
            size=(8.0, 8.0, 0.1),
            material=Material(color=(0.5, 0.48, 0.45), texture="tiles", texture_strength=0.08),
        ),
        StaticBox(
            name="wall_back",
            center=(-1.2, 0.0, 1.3),
            size=(0.1, 8.0, 2.6),
            material=_paint(rng, (0.82, 0.82, 0.8)),
        ),
    ]
    # IKEA KALLAX 4×4: front plane x = 0, depth 0.39, outer 1.465 m, cubes 0.335 m
    depth, outer, inner, cube = 0.39, 0.04, 0.015, 0.335
    total = 2 * outer + 4 * cube + 3 * inner
    y0, z0 = -total / 2, 0.06
    xc = -depth / 2
    boxes += [
        StaticBox(
            name="rig_left",
            center=(xc, y0 + outer / 2, z0 + total / 2),
            size=(depth, outer, total),
            material=wood,
        ),
        StaticBox(
            name="rig_right",
            center=(xc, -y0 - outer / 2, z0 + total / 2),
            size=(depth, outer, total),
            material=wood,
        ),
        StaticBox(
            name="rig_bottom",
            center=(xc, 0.0, z0 + outer / 2),
            size=(depth, total, outer),
            material=wood,
        ),
        StaticBox(
            name="rig_top",
            center=(xc, 0.0, z0 + total - outer / 2),
            size=(depth, total, outer),
            material=wood,
        ),
        StaticBox(
            name="rig_back",
            center=(-depth - 0.005, 0.0, z0 + total / 2),
            size=(0.01, total, total),
            material=wood,
        ),
        StaticBox(
            name="rig_feet",
            center=(xc, 0.0, z0 / 2),
            size=(depth - 0.05, total - 0.1, z0),
            material=Material(color=(0.3, 0.3, 0.3)),
        ),
    ]

    def cube_center(i: int) -> float:
        return outer + cube / 2 + i * (cube + inner)

    for i in range(1, 4):
        off = outer + i * (cube + inner) - inner / 2
        boxes.append(
            StaticBox(
                name=f"rig_v{i}",
                center=(xc, y0 + off, z0 + total / 2),
                size=(depth, inner, total - 2 * outer),
                material=wood,
            )
        )
        boxes.append(
            StaticBox(
                name=f"rig_h{i}",
                center=(xc, 0.0, z0 + off),
                size=(depth, total - 2 * outer, inner),
                material=wood,
            )
        )
    # nine switches on panels at the front of nine cubes (row 0 = bottom, col 0 = y min)
    layout: list[tuple[str, str, int, int, dict[str, float]]] = [
        ("s1_push_single", "push_single", 3, 0, {}),
        ("s2_push_double_side", "push_double_side", 3, 1, {}),
        ("s3_push_double_stacked", "push_double_stacked", 3, 2, {}),
        ("s4_rocker_arrows", "rocker_arrows", 3, 3, {}),
        ("s5_rotary_knob", "rotary_knob", 2, 0, {}),
        ("s6_toggle_lever", "toggle_lever", 2, 1, {}),
        ("s7_push_black", "push_black", 2, 2, {}),
        ("s8_push_small", "push_small", 2, 3, {}),
        ("s9_multi_gang", "multi_gang", 1, 1, {}),
    ]
    elements = []
    # the rig seen from +x: the viewer's right is +y, so column 0 (y min) is on the left
    panel_x = -0.02
    for eid, model, row, col, _ in layout:
        y = y0 + cube_center(col)
        z = z0 + cube_center(row)
        boxes.append(
            StaticBox(
                name=f"panel_{eid}",
                center=(panel_x - 0.006, y, z),
                size=(0.012, cube, cube),
                material=panel,
            )
        )
        plate_color = (0.95, 0.95, 0.93)
        if model == "push_double_stacked":
            plate_color = (0.88, 0.87, 0.82)
        if model == "rocker_arrows":
            plate_color = (0.8, 0.81, 0.83)
        sw = make_switch(
            eid,
            model,
            (panel_x + 0.01, y, z),
            (1.0, 0.0, 0.0),
            plate_color=None
            if model in ("push_black", "rotary_knob", "toggle_lever")
            else _jit(rng, plate_color, 0.015),
        )
        elements.append(sw)
    lamps = [
        Lamp(lamp_id="lamp_left", kind="standing", position=(-0.4, 1.4, 1.55)),
        Lamp(lamp_id="lamp_right", kind="standing", position=(-0.4, -1.4, 1.55)),
    ]
    wiring = {("s1_push_single", "lamp_left"), ("s4_rocker_arrows", "lamp_right")}
    decor = [
        Decor(
            decor_id="socket_rig",
            kind="socket",
            center=(panel_x + 0.01, y0 + cube_center(3), z0 + cube_center(1)),
            normal=(1, 0, 0),
            size=(0.085, 0.085),
        )
    ]
    boxes.append(
        StaticBox(
            name="panel_socket",
            center=(panel_x - 0.006, y0 + cube_center(3), z0 + cube_center(1)),
            size=(0.012, cube, cube),
            material=panel,
        )
    )
    return World(
        name="test_rig",
        seed=seed,
        boxes=boxes,
        elements=elements,
        lamps=lamps,
        wiring=wiring,
        decor=decor,
        ambient=float(rng.uniform(0.5, 0.6)),
        floor_bounds=[(0.3, -3.5, 3.8, 3.5)],
        robot_start=(1.2, 0.0, math.pi),
    )


def _apartment(seed: int) -> World:
    rng = np.random.default_rng(seed)
    wall = _paint(rng, (0.86, 0.85, 0.82))
    wall_k = _paint(rng, (0.84, 0.86, 0.84))
    wall_b = _paint(rng, (0.85, 0.82, 0.78))
    X, Y = 8.0, 5.0
    boxes = [
        StaticBox(
            name="floor",
            center=(X / 2, Y / 2, -0.05),
            size=(X + 0.4, Y + 0.4, 0.1),
            material=Material(
                color=_jit(rng, (0.55, 0.42, 0.3)), texture="wood", texture_strength=0.12
            ),
        ),
        StaticBox(
            name="ceiling",
            center=(X / 2, Y / 2, WALL_H + 0.05),
            size=(X + 0.4, Y + 0.4, 0.1),
            material=Material(color=(0.93, 0.93, 0.92), texture="paint", texture_strength=0.03),
        ),
    ]
    boxes += _wall("wall_s", (0.0, 0.0), (X, 0.0), wall)
    boxes += _wall("wall_n", (0.0, Y), (X, Y), wall)
    boxes += _wall("wall_w", (0.0, 0.0), (0.0, Y), wall)
    boxes += _wall("wall_e", (X, 0.0), (X, Y), wall_b)
    boxes += _wall(
        "wall_mid", (4.5, 0.0), (4.5, Y), wall, openings=[(1.0, 0.9, 2.05), (3.3, 0.9, 2.05)]
    )
    boxes += _wall("wall_kb", (4.5, 2.5), (X, 2.5), wall_k)
    # furniture
    fabric = Material(color=_jit(rng, (0.25, 0.32, 0.45)), texture="fabric", texture_strength=0.1)
    wood = Material(color=_jit(rng, (0.6, 0.45, 0.3)), texture="wood", texture_strength=0.1)
    boxes += [
        StaticBox(name="sofa", center=(1.6, 4.45, 0.4), size=(2.0, 0.8, 0.8), material=fabric),
        StaticBox(name="table", center=(2.2, 2.4, 0.72), size=(1.2, 0.8, 0.04), material=wood),
        StaticBox(name="table_leg", center=(2.2, 2.4, 0.35), size=(0.1, 0.1, 0.7), material=wood),
        StaticBox(
            name="kitchen_cabinet",
            center=(7.65, 1.0, 0.45),
            size=(0.6, 1.6, 0.9),
            material=Material(color=(0.92, 0.92, 0.9), texture="paint"),
        ),
        StaticBox(
            name="counter_top",
            center=(7.63, 1.0, 0.915),
            size=(0.64, 1.65, 0.03),
            material=Material(color=(0.3, 0.3, 0.32), texture="metal", texture_strength=0.05),
        ),
        StaticBox(
            name="backsplash",
            center=(7.94, 1.0, 1.2),
            size=(0.02, 1.6, 0.55),
            material=Material(color=(0.85, 0.88, 0.9), texture="tiles", texture_strength=0.1),
        ),
        StaticBox(
            name="bed",
            center=(7.3, 3.9, 0.25),
            size=(1.2, 1.9, 0.5),
            material=Material(
                color=_jit(rng, (0.85, 0.85, 0.9)), texture="fabric", texture_strength=0.08
            ),
        ),
        StaticBox(name="dresser", center=(5.3, 2.8, 0.4), size=(0.8, 0.5, 0.8), material=wood),
    ]
    ei = WALL_T / 2 + 0.0  # switch plates sit on the wall surface
    sw = [
        make_switch(
            "sw_living_a",
            "push_double_side",
            (ei + 0.01, 1.0, 1.1),
            (1, 0, 0),
            plate_color=_jit(rng, (0.95, 0.95, 0.93), 0.01),
        ),
        make_switch("sw_living_b", "rocker_arrows", (4.5 - ei - 0.01, 0.6, 1.1), (-1, 0, 0)),
        make_switch("sw_kitchen", "push_single", (4.5 + ei + 0.01, 0.7, 1.1), (1, 0, 0)),
        make_switch("sw_bedroom", "rotary_knob", (4.5 + ei + 0.01, 4.5, 1.1), (1, 0, 0)),
        make_switch("sw_bed_side", "push_small", (6.3, Y - ei - 0.01, 0.75), (0, -1, 0)),
        make_switch("sw_hall", "toggle_lever", (2.8, ei + 0.01, 1.1), (0, 1, 0)),
        make_switch("sw_spare", "push_double_stacked", (3.0, Y - ei - 0.01, 1.1), (0, -1, 0)),
    ]
    lamps = [
        Lamp(lamp_id="lamp_living_ceiling", kind="ceiling", position=(2.25, 2.5, 2.3)),
        Lamp(lamp_id="lamp_living_standing", kind="standing", position=(0.45, 4.5, 1.55)),
        Lamp(lamp_id="lamp_reading", kind="standing", position=(4.1, 2.6, 1.45)),
        Lamp(lamp_id="lamp_kitchen_1", kind="ceiling", position=(5.6, 1.25, 2.3)),
        Lamp(lamp_id="lamp_kitchen_2", kind="ceiling", position=(7.0, 1.25, 2.3)),
        Lamp(lamp_id="lamp_bedroom", kind="ceiling", position=(6.25, 3.75, 2.3)),
        Lamp(
            lamp_id="lamp_bedside",
            kind="standing",
            position=(6.6, 4.72, 1.1),
            shade_radius=0.12,
            shade_height=0.14,
        ),
    ]
    wiring = {
        ("sw_living_a", "lamp_living_ceiling"),
        ("sw_living_a", "lamp_living_standing"),
        ("sw_living_b", "lamp_living_ceiling"),  # two-way with sw_living_a's left button
        ("sw_kitchen", "lamp_kitchen_1"),  # one switch, two lamps
        ("sw_kitchen", "lamp_kitchen_2"),
        ("sw_bedroom", "lamp_bedroom"),
        ("sw_bed_side", "lamp_bedside"),
        ("sw_hall", "lamp_reading"),
    }
    button_wiring = {
        ("sw_living_a/b0", "lamp_living_ceiling"),
        ("sw_living_a/b1", "lamp_living_standing"),
    }
    # doors in the middle wall (x = 4.5), opening into the living room (-x)
    doors = [
        SwingDoor(
            door_id="door_kitchen",
            hinge_origin=(4.5 - WALL_T / 2, 1.05, 0.0),
            closed_direction=(0, 1, 0),
            front_normal=(-1, 0, 0),
            width=0.8,
            height=2.0,
            handle_id="door_kitchen_handle",
        ),
        SwingDoor(
            door_id="door_bedroom",
            hinge_origin=(4.5 - WALL_T / 2, 4.15, 0.0),
            closed_direction=(0, -1, 0),
            front_normal=(-1, 0, 0),
            width=0.8,
            height=2.0,
            handle_id="door_bedroom_handle",
        ),
    ]
    # drawers in the kitchen cabinet (front y = 0.65) and the bedroom dresser (front y = 4.4)
    drawers = [
        Drawer(
            drawer_id="drawer_kitchen_top",
            closed_front_center=(7.33, 0.8, 0.75),
            axis=(-1, 0, 0),
            handle_id="drawer_kitchen_top_handle",
        ),
        Drawer(
            drawer_id="drawer_kitchen_bottom",
            closed_front_center=(7.33, 0.8, 0.45),
            axis=(-1, 0, 0),
            front_size=(0.5, 0.3),
            handle_id="drawer_kitchen_bottom_handle",
        ),
        Drawer(
            drawer_id="drawer_dresser",
            closed_front_center=(5.3, 3.07, 0.6),
            axis=(0, 1, 0),
            front_size=(0.7, 0.22),
            body_depth=0.4,
            handle_id="drawer_dresser_handle",
        ),
    ]
    handles: list[HandleElement] = []
    for d in doors:
        c, n = d.handle_pose()
        along, _, _ = d.leaf_frame()
        handles.append(
            HandleElement(
                element_id=d.handle_id,
                kind="door_handle",
                articulation_id=d.door_id,
                center=c,
                normal=n,
                axis=(float(along[0]), float(along[1]), float(along[2])),
                length=0.13,
            )
        )
    for dr in drawers:
        c, n = dr.handle_pose()
        handles.append(
            HandleElement(
                element_id=dr.handle_id,
                kind="drawer_handle",
                articulation_id=dr.drawer_id,
                center=c,
                normal=n,
                axis=_tup3(orthonormal_basis(dr.axis)[0]),
                length=0.16,
                standoff=0.035,
                color=(0.2, 0.2, 0.22),
            )
        )
    decor = [
        Decor(
            decor_id="socket_living",
            kind="socket",
            center=(ei + 0.01, 1.0, 0.3),
            normal=(1, 0, 0),
            size=(0.085, 0.085),
        ),
        Decor(
            decor_id="socket_kitchen",
            kind="socket",
            center=(5.6, 0.05 + 0.01, 1.1),
            normal=(0, 1, 0),
            size=(0.085, 0.085),
        ),
        Decor(
            decor_id="thermostat",
            kind="thermostat",
            center=(ei + 0.012, 1.5, 1.5),
            normal=(1, 0, 0),
            size=(0.09, 0.12),
            depth=0.02,
        ),
        Decor(
            decor_id="frame_living",
            kind="frame",
            center=(2.0, Y - ei - 0.015, 1.6),
            normal=(0, -1, 0),
            size=(0.7, 0.5),
            depth=0.02,
            color=(0.3, 0.2, 0.1),
        ),
        Decor(
            decor_id="frame_bedroom",
            kind="frame",
            center=(6.4, 2.5 + ei + 0.015, 1.6),
            normal=(0, 1, 0),
            size=(0.5, 0.4),
            depth=0.02,
            color=(0.9, 0.9, 0.9),
        ),
        Decor(
            decor_id="socket_bed",
            kind="socket",
            center=(6.0, Y - ei - 0.01, 0.3),
            normal=(0, -1, 0),
            size=(0.085, 0.085),
        ),
    ]
    return World(
        name="apartment",
        seed=seed,
        boxes=boxes,
        elements=[*sw, *handles],
        doors=doors,
        drawers=drawers,
        lamps=lamps,
        wiring=wiring,
        button_wiring=button_wiring,
        decor=decor,
        ambient=float(rng.uniform(0.35, 0.45)),
        floor_bounds=[
            (0.35, 0.35, 4.15, 4.65),
            (4.85, 0.35, 7.65, 2.15),
            (4.85, 2.85, 7.65, 4.65),
            (4.0, 1.05, 5.0, 1.85),
            (4.0, 3.35, 5.0, 4.15),
        ],
        robot_start=(2.0, 1.5, math.pi),
    )


_BUILDERS: dict[str, Callable[[int], World]] = {"apartment": _apartment, "test_rig": _test_rig}
WORLD_NAMES: tuple[str, ...] = tuple(sorted(_BUILDERS))


def make_world(name: str, *, seed: int = 0) -> World:
    """Build a built-in world.

    Args:
        name: ``"test_rig"`` (the paper's nine-switch shelf) or ``"apartment"`` (three rooms,
            7 switches, 7 lamps, 2 swing doors, 3 drawers).
        seed: Varies colours, paint and ambient light; the layout and wiring are fixed.

    Raises:
        InvalidInputError: For an unknown name (the message lists the known ones).

    Examples:
        >>> world = make_world("test_rig")
        >>> len(world.switches)
        9
    """
    if not isinstance(name, str) or name not in _BUILDERS:
        raise InvalidInputError(
            f"name: unknown world {name!r}; known worlds: {list(WORLD_NAMES)}", argument="name"
        )
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise InvalidInputError(f"seed: expected an integer, got {seed!r}", argument="seed")
    return _BUILDERS[name](int(seed))
