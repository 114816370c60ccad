"""``spotlight demo``: the whole job in the simulated apartment, written to a folder."""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from pathlib import Path
from typing import Any

from spotlight._progress import progress_iter
from spotlight.pipeline import InteractionResult, Pipeline, PipelineConfig

__all__ = ["run_demo"]

logger = logging.getLogger(__name__)


def _operate_switches(
    pipe: Pipeline, robot: Any, graph: Any, *, progress: bool
) -> list[dict[str, Any]]:
    """Approach, locate, refine, afford and operate every switch; store poses and primitives in the graph."""
    rows = []
    for node in progress_iter(graph.switches(), desc="operate switches", progress=progress):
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
        fig.savefig(out_dir / name, dpi=120)
        written.append(name)
    return written


def run_demo(
    out: str | Path, *, seed: int = 0, detector: Any = None, progress: bool = True
) -> dict[str, Any]:
    """Operate every switch of the simulated apartment, learn the wiring, open a door, write results.

    Args:
        out: Output folder (created).
        seed: World, robot and VLM seed.
        detector: A detector (default: the packaged ``YoloDetector.default()``).
        progress: Show progress bars.

    Writes ``scene_graph.json``, ``summary.json`` and ``journal.jsonl`` to ``out`` (plus
    ``world_map.png`` and ``scene_graph.png`` when matplotlib is installed). Returns the summary.
    """
    from spotlight.explore import WiringConfig, discover_wiring
    from spotlight.sim import (
        OracleArticulatedDetector,
        SimulatedRobot,
        SimulatedVLM,
        initial_scene_graph,
        make_world,
    )

    t0 = time.perf_counter()
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    world = make_world("apartment", seed=seed)
    robot = SimulatedRobot(world, seed=seed)
    vlm = SimulatedVLM(world, seed=seed)
    pipe = (
        Pipeline.default(vlm=vlm) if detector is None else Pipeline(PipelineConfig(), detector, vlm)
    )
    # no door detector ships yet: in simulation, an oracle stands in for one (doors issue)
    pipe = dataclasses.replace(pipe, articulated_detector=OracleArticulatedDetector(robot))
    graph = initial_scene_graph(world, seed=seed, primitives=False)
    operated = _operate_switches(pipe, robot, graph, progress=progress)
    journal = out_dir / "journal.jsonl"
    journal.unlink(missing_ok=True)  # a journal from an earlier demo belongs to another world state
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
        "robot_actions": report.robot_actions,
        "vlm_calls": report.vlm_calls,
        "door": door,
        "figures": _figures(out_dir, world, graph),
        "seconds": round(time.perf_counter() - t0, 1),
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    logger.info("demo done in %.1f s: %s", summary["seconds"], out_dir)
    return summary
