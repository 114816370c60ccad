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
from spotlight._steps import drive_near, gaze_pose
from spotlight.articulated import (
    Articulation,
    estimate_articulation,
    locate_handle,
    opening_trajectory,
)
from spotlight.errors import InvalidInputError, PoseError
from spotlight.pipeline import InteractionResult, Pipeline, PipelineConfig
from spotlight.types import MotionPrimitive

__all__ = ["run_demo"]

logger = logging.getLogger(__name__)

DOOR_VIEW_DISTANCE = 2.8  # m: the whole leaf in the hand camera's 60° view
DOOR_GRASP_DISTANCE = 0.75  # m: base distance from the handle while opening
HANDLE_CONTEXT = 3.0  # the close-up's leaf region: the handle box grown by this factor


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


def _open_door(robot: Any, world: Any, graph: Any, door_id: str) -> dict[str, Any]:
    """Estimate a door's hinge from one RGB-D view and open it along the estimated arc.

    The packaged detector finds switches only (the paper used a separate door/handle detector),
    so the door leaf and handle boxes come from the simulator's ground truth.
    """
    from spotlight.sim import front_bbox, update_articulated_node

    door = world.door(door_id)
    handle = world.element(door.handle_id).pose
    moved, base = drive_near(robot, handle, distance=DOOR_VIEW_DISTANCE)
    if not moved.ok:
        return {"door": door_id, "opened": False, "reason": "no base pose to view the door from"}
    robot.move_camera(gaze_pose(base, handle.center, height=1.3, forward=0.3))
    frame = robot.capture("hand_camera")
    front = front_bbox(world, door_id, robot.true_T_world_camera, robot.intrinsics)
    truth = [t for t in robot.last_render.truth if t.element_id == door.handle_id]
    if front is None or not truth:
        return {"door": door_id, "opened": False, "reason": "door or handle not in view"}
    try:
        art = estimate_articulation(frame, front, truth[0].bbox)
    except PoseError as exc:
        return {"door": door_id, "opened": False, "reason": str(exc)}
    moved, base = drive_near(robot, art.handle_pose, distance=DOOR_GRASP_DISTANCE)
    if not moved.ok:
        return {
            "door": door_id,
            "opened": False,
            "reason": "no base pose within reach of the handle",
        }
    art = _reanchor(robot, art, base, door.handle_id)
    outcome = robot.follow_trajectory(
        opening_trajectory(art, angle=math.pi / 2, steps=6, include_grasp=True)
    )
    robot.stow()
    angle = world.door(door_id).angle
    update_articulated_node(graph, door_id, state=angle, articulation=art)
    return {
        "door": door_id,
        "opened": outcome.ok,
        "angle_deg": round(math.degrees(angle), 1),
        "kind": art.kind.value,
        "lever_m": round(art.lever, 3),
        "reason": outcome.reason,
    }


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


def _reanchor(robot: Any, art: Articulation, base: Any, handle_id: str) -> Articulation:
    """Look at the handle again after the drive and shift the articulation onto where it is now.

    The drive from the far view to the grasp pose changes the base's localisation error by
    centimetres (:class:`~spotlight.sim.SimulatedRobot`), more than the grasp tolerates, along
    the leaf's normal as much as across it; the hinge axis's direction from the far view stays,
    its position follows the handle's centre seen up close (the same bar centre as the far
    view's, from the leaf around the handle).
    """
    if not robot.move_camera(
        gaze_pose(base, art.handle_center, height=float(art.handle_center[2]), forward=0.3)
    ).ok:
        return art
    frame = robot.capture("hand_camera")
    truth = [t for t in robot.last_render.truth if t.element_id == handle_id]
    if not truth:
        return art
    box = truth[0].bbox
    try:
        around = box.expand(HANDLE_CONTEXT).clip(frame.intrinsics.width, frame.intrinsics.height)
        seen = locate_handle(frame, around, box)
    except (PoseError, InvalidInputError) as exc:
        logger.info("handle not re-located up close (%s); keeping the far estimate", exc)
        return art
    shift = seen.center - art.handle_center
    p = art.primitive
    moved = MotionPrimitive(p.type, p.axis, p.origin + shift, p.label)
    return dataclasses.replace(art, primitive=moved, handle_center=art.handle_center + shift)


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
    from spotlight.sim import SimulatedRobot, SimulatedVLM, initial_scene_graph, make_world

    t0 = time.perf_counter()
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    world = make_world("apartment", seed=seed)
    robot = SimulatedRobot(world, seed=seed)
    vlm = SimulatedVLM(world, seed=seed)
    pipe = (
        Pipeline.default(vlm=vlm) if detector is None else Pipeline(PipelineConfig(), detector, vlm)
    )
    graph = initial_scene_graph(world, seed=seed, primitives=False)
    operated = _operate_switches(pipe, robot, graph, progress=progress)
    journal = out_dir / "journal.jsonl"
    journal.unlink(missing_ok=True)  # a journal from an earlier demo belongs to another world state
    wiring = WiringConfig(strategy="verify", progress=progress)
    report = discover_wiring(robot, graph, vlm, wiring, journal=journal)
    door = _open_door(robot, world, graph, world.doors[0].door_id)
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
