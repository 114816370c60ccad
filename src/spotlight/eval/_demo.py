"""``spotlight demo``: the whole job in the simulated apartment, written to a folder.

A run is resumable. ``demo_state.json`` is rewritten (atomically) after every switch of the
first phase with the rows so far, the scene graph and a simulator snapshot; ``journal.jsonl`` is
the wiring journal, each event carrying a simulator snapshot (:class:`spotlight.explore.Journal`,
``state=``). A second run in the same folder restores the newest snapshot, skips the switches
already operated, replays the journal (no journalled interaction is repeated) and continues;
the door is opened from the restored world and the outputs are rewritten. ``fresh=True``
deletes the earlier run's state first.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from spotlight._progress import progress_iter
from spotlight.errors import InvalidInputError
from spotlight.pipeline import InteractionResult, Pipeline, PipelineConfig

__all__ = ["run_demo"]

logger = logging.getLogger(__name__)

DEMO_STATE_VERSION = 1
_STATE_FILE = "demo_state.json"
_JOURNAL_FILE = "journal.jsonl"
_OUTPUTS = ("summary.json", "scene_graph.json", "world_map.png", "scene_graph.png")


def _operate_switches(
    pipe: Pipeline,
    robot: Any,
    graph: Any,
    *,
    progress: bool,
    rows: list[dict[str, Any]],
    checkpoint: Callable[[list[dict[str, Any]]], None],
) -> list[dict[str, Any]]:
    """Approach, locate, refine, afford and operate every switch; store poses and primitives in the graph.

    Switches with a row in ``rows`` (a resumed run) are skipped; ``checkpoint(rows)`` runs after
    each switch operated here.
    """
    rows = list(rows)
    done = {r["switch"] for r in rows}
    todo = [n for n in graph.switches() if n.id not in done]
    for node in progress_iter(todo, desc="operate switches", progress=progress):
        approached = pipe.approach(robot, node.pose)
        result: InteractionResult = pipe.operate(robot, node.pose)
        if (
            result.refine is not None
            and result.refine.pose is not None
            and result.afford is not None
        ):
            graph.update_node(
                node.id, pose=result.refine.pose, primitives=tuple(result.afford.primitives)
            )
        rows.append(
            {
                "switch": node.id,
                "approach": approached.status.value,
                "success": result.success,
                "failed_stage": None if result.failed_stage is None else result.failed_stage.value,
                "reason": result.reason,
                "affordance": None
                if result.afford is None
                else result.afford.affordance.model_dump(),
                "timings_s": {k: round(v, 3) for k, v in result.timings_s.items()},
            }
        )
        checkpoint(rows)
    return rows


def _open_door(pipe: Pipeline, robot: Any, world: Any, graph: Any, door_id: str) -> dict[str, Any]:
    """Open a door with :meth:`Pipeline.open`, aimed at its handle as the scene graph maps it."""
    from spotlight.sim._articulation import update_articulated_node

    handle = graph.node(world.door(door_id).handle_id)
    result = pipe.open(robot, handle.pose)
    angle = world.door(door_id).angle  # the simulator's truth: reported, not used
    art = result.articulation
    update_articulated_node(graph, door_id, state=angle, articulation=art)
    row: dict[str, Any] = {"door": door_id, "opened": result.success, "reason": result.reason}
    if art is not None:
        row.update(angle_deg=round(math.degrees(angle), 1), kind=art.kind.value)
        row.update(lever_m=round(art.lever, 3))
    return row


def _figures(out_dir: Path, world: Any, graph: Any) -> list[str]:
    """Top-down map of the world and the learned scene graph, when matplotlib is installed."""
    try:
        from spotlight.viz import plot_scene_graph, plot_world_map
    except ImportError:
        return []
    written = []
    for name, fig in (
        ("world_map.png", plot_world_map(world)),
        ("scene_graph.png", plot_scene_graph(graph, truth=world.wiring)),
    ):
        tmp = out_dir / f".{name}.{os.getpid()}-fig.tmp"
        try:
            fig.savefig(tmp, dpi=120, format="png")
            os.replace(tmp, out_dir / name)  # a kill leaves the old figure or the new one
        finally:
            with contextlib.suppress(OSError):
                tmp.unlink()
        written.append(name)
    return written


def _load_state(out_dir: Path, *, seed: int, fresh: bool) -> dict[str, Any] | None:
    """The first phase's checkpoint of an earlier run in ``out_dir`` (``None``: start afresh).

    Raises:
        InvalidInputError: For a checkpoint of another demo (seed, version) or an unreadable one.
    """
    path = out_dir / _STATE_FILE
    if fresh:
        for name in (_STATE_FILE, _JOURNAL_FILE, *_OUTPUTS):
            (out_dir / name).unlink(missing_ok=True)
        return None
    if not path.exists():
        return None
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InvalidInputError(
            f"out: cannot resume from {str(path)!r} ({exc}); rerun with --fresh", argument="out"
        ) from exc
    if (
        not isinstance(state, dict)
        or state.get("version") != DEMO_STATE_VERSION
        or state.get("world") != "apartment"
        or state.get("seed") != seed
    ):
        got = state.get("seed") if isinstance(state, dict) else None
        raise InvalidInputError(
            f"out: {str(out_dir)!r} holds another demo run (seed {got!r}, asked for {seed}); "
            "rerun with --fresh or use another folder",
            argument="out",
        )
    return state


def run_demo(
    out: str | Path,
    *,
    seed: int = 0,
    detector: Any = None,
    progress: bool = True,
    fresh: bool = False,
) -> dict[str, Any]:
    """Operate every switch of the simulated apartment, learn the wiring, open a door, write results.

    A run interrupted at any point (even by SIGKILL) resumes when called again with the same
    ``out`` and ``seed``: the switches already operated are not operated again, the journalled
    wiring interactions are replayed, not repeated, and the simulated world (lamps, switches,
    doors, drawers, the robot's pose and noise) is restored as the newest saved snapshot left
    it. The summary then has the same wiring as an uninterrupted run.

    Args:
        out: Output folder (created).
        seed: World, robot and VLM seed.
        detector: A detector (default: the packaged ``YoloDetector.default()``).
        progress: Show progress bars.
        fresh: Delete an earlier run's state and outputs in ``out`` and start over.

    Writes ``scene_graph.json``, ``summary.json``, ``journal.jsonl`` and ``demo_state.json`` to
    ``out`` (plus ``world_map.png`` and ``scene_graph.png`` when matplotlib is installed). Returns
    the summary.

    Raises:
        InvalidInputError: If ``out`` holds a run of another seed or an unreadable state (use
            ``fresh=True``).
    """
    from spotlight.explore import Journal, WiringConfig, discover_wiring
    from spotlight.scene_graph import SceneGraph
    from spotlight.scene_graph._io import atomic_write_text
    from spotlight.sim import (
        OracleArticulatedDetector,
        SimulatedRobot,
        SimulatedVLM,
        initial_scene_graph,
        make_world,
    )
    from spotlight.sim._state import restore_sim_state, sim_state

    t0 = time.perf_counter()
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    saved = _load_state(out_dir, seed=seed, fresh=fresh)
    world = make_world("apartment", seed=seed)
    robot = SimulatedRobot(world, seed=seed)
    vlm = SimulatedVLM(world, seed=seed)
    pipe = (
        Pipeline.default(vlm=vlm) if detector is None else Pipeline(PipelineConfig(), detector, vlm)
    )
    # no door detector ships yet: in simulation, an oracle stands in for one (doors issue)
    pipe = dataclasses.replace(pipe, articulated_detector=OracleArticulatedDetector(robot))
    rows: list[dict[str, Any]] = []
    if saved is None:
        graph = initial_scene_graph(world, seed=seed, primitives=False)
    else:
        graph = SceneGraph.from_dict(saved["graph"])
        rows = list(saved["operated"])
        restore_sim_state(saved["sim"], world, robot, vlm)
        logger.info("demo: resuming in %s (%d switches operated before)", out_dir, len(rows))

    def checkpoint(done: list[dict[str, Any]]) -> None:
        state = {
            "version": DEMO_STATE_VERSION,
            "world": "apartment",
            "seed": seed,
            "operated": done,
            "graph": graph.to_dict(),
            "sim": sim_state(world, robot, vlm),
        }
        atomic_write_text(out_dir / _STATE_FILE, json.dumps(state, allow_nan=False))

    resumed_rows = len(rows)
    operated = _operate_switches(
        pipe, robot, graph, progress=progress, rows=rows, checkpoint=checkpoint
    )
    if saved is None and not operated:
        checkpoint(operated)  # nothing to operate: still mark the first phase as done
    journal = Journal(out_dir / _JOURNAL_FILE, state=lambda: sim_state(world, robot, vlm))
    last = journal.last_state
    if last is not None:
        restore_sim_state(last, world, robot, vlm)
    elif journal.events:
        raise InvalidInputError(
            f"out: {str(out_dir / _JOURNAL_FILE)!r} has no simulator snapshots (an older demo); "
            "rerun with --fresh",
            argument="out",
        )
    wiring = WiringConfig(strategy="verify", progress=progress)
    report = discover_wiring(robot, graph, vlm, wiring, journal=journal, pipeline=pipe)
    door = _open_door(pipe, robot, world, graph, world.doors[0].door_id)
    graph.to_json(out_dir / "scene_graph.json", indent=1)
    truth = set(world.wiring)
    summary = {
        "world": "apartment",
        "seed": seed,
        "switches_operated": sum(r["success"] for r in operated),
        "switches": len(operated),
        "operations": operated,
        "wiring_found": sorted(map(list, report.edges)),
        "wiring_true": sorted(map(list, truth)),
        "wiring_scores": report.scores(truth),
        "interactions": len(report.interactions),
        "lamp_states": dict(sorted(report.lamp_states.items())),
        "robot_actions": report.robot_actions,
        "vlm_calls": report.vlm_calls,
        "door": door,
        "resumed": {
            "switches_from_checkpoint": resumed_rows,
            "interactions_replayed": sum(r.resumed for r in report.interactions),
            "journal_repairs": [r.as_event() for r in journal.repairs],
        },
        "figures": _figures(out_dir, world, graph),
        "seconds": round(time.perf_counter() - t0, 1),
    }
    atomic_write_text(out_dir / "summary.json", json.dumps(summary, indent=2) + "\n")
    logger.info("demo done in %.1f s: %s", summary["seconds"], out_dir)
    return summary
