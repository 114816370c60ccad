"""Snapshots of everything a simulated run changes, to save with a journal and restore later.

A :class:`World`'s geometry is fixed by its name and seed; what acting changes is its *state*:
button states, lamp states, door angles and drawer extensions. A :class:`SimulatedRobot` adds
its true and believed poses, arm pose and error, counters, clock and random stream; a
:class:`SimulatedVLM` its random stream and call count. :func:`sim_state` captures all of them
as plain JSON-ready data and :func:`restore_sim_state` puts them back, so a run resumed in
another process continues from the world (and the noise) that the journal last saw.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from spotlight.errors import InvalidInputError
from spotlight.robot import SE2Pose
from spotlight.sim._models import World
from spotlight.sim._robot import SimulatedRobot
from spotlight.sim._vlm import SimulatedVLM

__all__ = ["SIM_STATE_VERSION", "restore_sim_state", "sim_state"]

SIM_STATE_VERSION = 1


def _world_state(world: World) -> dict[str, Any]:
    return {
        "buttons": {b.button_id: b.state for s in world.switches for b in s.buttons},
        "lamps": {lp.lamp_id: lp.state for lp in world.lamps},
        "doors": {d.door_id: d.angle for d in world.doors},
        "drawers": {d.drawer_id: d.extension for d in world.drawers},
    }


def _set_world_state(world: World, state: Mapping[str, Any]) -> None:
    known = _world_state(world)
    for key, values in known.items():
        given = state.get(key)
        if not isinstance(given, Mapping) or set(given) != set(values):
            raise InvalidInputError(
                f"state: {key} of another world (expected ids {sorted(values)})", argument="state"
            )
    buttons, lamps = state["buttons"], state["lamps"]
    for s in world.switches:
        for b in s.buttons:
            b.state = bool(buttons[b.button_id])
    for lp in world.lamps:
        lp.state = bool(lamps[lp.lamp_id])
    for door_id, angle in state["doors"].items():
        world.set_door_angle(door_id, float(angle))
    for drawer_id, ext in state["drawers"].items():
        world.set_drawer_extension(drawer_id, float(ext))
    world._cache.clear()  # renders depend on the state


def _pose(p: SE2Pose) -> list[float]:
    return [p.x, p.y, p.yaw]


def _robot_state(robot: SimulatedRobot) -> dict[str, Any]:
    return {
        "believed": _pose(robot._believed),
        "true": _pose(robot._true),
        "T_body_camera": np.asarray(robot._T_body_camera).tolist(),
        "T_camera_error": np.asarray(robot._T_camera_error).tolist(),
        "counters": dict(robot.counters),
        "sim_time_s": robot.sim_time_s,
        "rng": robot._rng.bit_generator.state,
    }


def _set_robot_state(robot: SimulatedRobot, state: Mapping[str, Any]) -> None:
    robot._believed = SE2Pose(*map(float, state["believed"]))
    robot._true = SE2Pose(*map(float, state["true"]))
    robot._T_body_camera = np.array(state["T_body_camera"], dtype=np.float64).reshape(4, 4)
    robot._T_camera_error = np.array(state["T_camera_error"], dtype=np.float64).reshape(4, 4)
    robot.counters.clear()
    robot.counters.update({str(k): int(v) for k, v in state["counters"].items()})
    robot.sim_time_s = float(state["sim_time_s"])
    robot._rng.bit_generator.state = dict(state["rng"])
    robot.last_render = None


def sim_state(
    world: World, robot: SimulatedRobot | None = None, vlm: SimulatedVLM | None = None
) -> dict[str, Any]:
    """A JSON-ready snapshot of the mutable state of ``world`` (and ``robot``, ``vlm``).

    Args:
        world: The world: button and lamp states, door angles, drawer extensions.
        robot: Its robot: poses (true and believed), arm pose and error, counters, clock, random
            stream.
        vlm: Its VLM: random stream and call count.

    Returns:
        ``{"version", "world", "robot"?, "vlm"?}``: plain lists, numbers and strings.
    """
    out: dict[str, Any] = {"version": SIM_STATE_VERSION, "world": _world_state(world)}
    if robot is not None:
        out["robot"] = _robot_state(robot)
    if vlm is not None:
        out["vlm"] = {"rng": vlm._rng.bit_generator.state, "calls": vlm.calls}
    return out


def restore_sim_state(
    state: Mapping[str, Any],
    world: World,
    robot: SimulatedRobot | None = None,
    vlm: SimulatedVLM | None = None,
) -> None:
    """Put a :func:`sim_state` snapshot back into ``world`` (and ``robot``, ``vlm``), in place.

    Raises:
        InvalidInputError: For a snapshot of another version or another world, or one that
            lacks the ``robot``/``vlm`` part asked for.
    """
    if not isinstance(state, Mapping) or state.get("version") != SIM_STATE_VERSION:
        raise InvalidInputError(
            f"state: not a version-{SIM_STATE_VERSION} simulator snapshot", argument="state"
        )
    for name, obj in (("robot", robot), ("vlm", vlm)):
        if obj is not None and not isinstance(state.get(name), Mapping):
            raise InvalidInputError(f"state: has no {name} part", argument="state")
    try:
        _set_world_state(world, state["world"])
        if robot is not None:
            _set_robot_state(robot, state["robot"])
        if vlm is not None:
            vlm._rng.bit_generator.state = dict(state["vlm"]["rng"])
            vlm.calls = int(state["vlm"]["calls"])
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, InvalidInputError):
            raise
        raise InvalidInputError(
            f"state: malformed simulator snapshot: {exc}", argument="state"
        ) from exc
