"""The scene graph a scan plus instance segmentation would give for a simulated world."""

from __future__ import annotations

import math

import numpy as np

from spotlight.geometry import orthonormal_basis, rotation_about_axis
from spotlight.scene_graph import OrientedBox, SceneGraph, SceneNode
from spotlight.sim._catalog import model_affordance
from spotlight.sim._models import World
from spotlight.types import ElementPose, MotionPrimitive

__all__ = ["initial_scene_graph"]

_STRUCTURE = ("floor", "ceiling", "wall")


def _noisy_pose(
    pose: ElementPose, rng: np.random.Generator, pos_sigma: float, normal_sigma_deg: float
) -> ElementPose:
    center = pose.center + rng.normal(0.0, pos_sigma, 3)
    lateral, vertical, _ = orthonormal_basis(pose.normal)
    axis = (
        math.cos(rng.uniform(0, 2 * math.pi)) * lateral
        + math.sin(rng.uniform(0, 2 * math.pi)) * vertical
    )
    tilt = math.radians(abs(rng.normal(0.0, normal_sigma_deg)))
    normal = rotation_about_axis(axis / np.linalg.norm(axis), tilt) @ pose.normal
    return ElementPose(center, normal)


def initial_scene_graph(
    world: World,
    *,
    seed: int = 0,
    position_noise: float = 0.02,
    switch_pose_noise: float = 0.003,
    switch_normal_noise_deg: float = 2.0,
    primitives: bool = True,
) -> SceneGraph:
    """The scene graph a scan, an instance segmentation and switch registration would give.

    Node ids are the world's ids (``element_id``, ``lamp_id``, ``door_id``, ``drawer_id``, box
    ``name``). Furniture boxes become objects (walls, floor and ceiling are left out, as a
    segmentation's "background"), lamps become lamp nodes with state ``None`` (unknown), switches
    get an estimated pose (the truth plus noise, as after pose refinement) and, with
    ``primitives``, the motion primitives of their model's canonical affordance computed at that
    estimated pose (what the affordance stage would produce with a correct VLM answer). Doors and
    drawers carry their current opening as state. There are no ``controls`` edges: the wiring
    stays hidden in ``world.wiring``.

    Args:
        world: A simulated world (not modified).
        seed: Seed of the estimation noise.
        position_noise: Standard deviation (m) of the centroid noise of objects and lamps.
        switch_pose_noise: Standard deviation (m) of the switch centre estimate.
        switch_normal_noise_deg: Standard deviation (degrees) of the switch normal's tilt.
        primitives: Give switches their motion primitives.

    Returns:
        A :class:`~spotlight.scene_graph.SceneGraph` with ``metadata["world"]`` set.
    """
    from spotlight.affordance import SwitchAffordance, motion_primitives

    rng = np.random.default_rng(seed)
    g = SceneGraph()
    g.metadata.update(world=world.name, world_seed=world.seed, seed=seed)
    for box in world.boxes:
        if box.name.startswith(_STRUCTURE):
            continue
        c = np.asarray(box.center) + rng.normal(0.0, position_noise, 3)
        cy, sy = math.cos(box.yaw), math.sin(box.yaw)
        R = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        g.add_node(
            SceneNode(
                box.name,
                box.name.replace("_", " "),
                c,
                box=OrientedBox(c, np.asarray(box.size), R),
                confidence=float(rng.uniform(0.6, 0.95)),
                provenance="simulator",
            )
        )
    for lamp in world.lamps:
        c = np.asarray(lamp.position) + rng.normal(0.0, position_noise, 3)
        size = (2 * lamp.shade_radius, 2 * lamp.shade_radius, lamp.shade_height)
        g.add_node(
            SceneNode(
                lamp.lamp_id,
                "lamp",
                c,
                box=OrientedBox(c, np.asarray(size)),
                confidence=float(rng.uniform(0.6, 0.95)),
                provenance="simulator",
                attributes={"lamp_kind": lamp.kind},
            )
        )
    for sw in world.switches:
        pose = _noisy_pose(sw.pose, rng, switch_pose_noise, switch_normal_noise_deg)
        prims: tuple[MotionPrimitive, ...] = ()
        if primitives:
            ma = model_affordance(sw.model)
            aff = SwitchAffordance.model_validate(
                {
                    "switch_type": ma.switch_type,
                    "button_count": ma.button_count,
                    "arrangement": ma.arrangement,
                    "symbol_hint": ma.symbol_hint,
                }
            )
            prims = tuple(motion_primitives(aff, pose))
        lat, ver, n = orthonormal_basis(pose.normal)
        plate = OrientedBox(
            pose.center,
            np.array([sw.plate_size[0], sw.plate_size[1], sw.plate_depth]),
            np.stack([lat, ver, n], 1),
        )
        g.add_node(
            SceneNode(
                sw.element_id,
                "light switch",
                pose.center,
                box=plate,
                pose=pose,
                primitives=prims,
                confidence=float(rng.uniform(0.7, 0.95)),
                provenance="simulator",
                attributes={"model": sw.model},
            )
        )
    for h in world.handles:
        hc = np.asarray(h.center) + rng.normal(0.0, switch_pose_noise, 3)
        g.add_node(
            SceneNode(
                h.element_id,
                "handle",
                hc,
                pose=ElementPose(hc, np.asarray(h.normal)),
                confidence=0.8,
                provenance="simulator",
                attributes={"articulation": h.articulation_id},
            )
        )
    for d in world.doors:
        leaf_c, leaf_size, R = d.leaf_box()
        if np.linalg.det(R) < 0:  # (along, normal, axis) may be left-handed: flip one axis
            R = R * np.array([1.0, -1.0, 1.0])
        g.add_node(
            SceneNode(
                d.door_id,
                "door",
                leaf_c,
                box=OrientedBox(leaf_c, leaf_size, R),
                state=float(d.angle),
                confidence=0.9,
                provenance="simulator",
            )
        )
    for dr in world.drawers:
        fc = dr.front_center()
        g.add_node(
            SceneNode(
                dr.drawer_id,
                "drawer",
                fc,
                state=float(dr.extension),
                confidence=0.9,
                provenance="simulator",
            )
        )
    return g
