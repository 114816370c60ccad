"""Register the light switches a 3D segmentation misses, from posed RGB-D frames of the scan."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from spotlight._checks import check_in_range, check_positive
from spotlight._progress import progress_iter
from spotlight.errors import InvalidInputError
from spotlight.scene_graph._records import NodeKind, SceneNode
from spotlight.types import Detection, RGBDFrame, SupportsDetect

if TYPE_CHECKING:
    from spotlight.scene_graph._scene import SceneGraph

__all__ = ["SupportsDetect", "register_switches"]

logger = logging.getLogger(__name__)


def register_switches(
    graph: SceneGraph,
    frames: Sequence[RGBDFrame],
    detector: SupportsDetect | None = None,
    *,
    detections: Sequence[Sequence[Detection]] | None = None,
    min_score: float = 0.7,
    cluster_distance: float = 0.15,
    min_cluster_size: int = 1,
    duplicate_distance: float = 0.1,
    class_ids: Sequence[int] | None = None,
    estimate_poses: bool = True,
    label: str = "light switch",
    id_prefix: str = "switch_",
    progress: bool = True,
) -> list[SceneNode]:
    """Detect switches in posed frames, lift and cluster them, and add one node per switch.

    The paper's registration (original implementation §6.2, without its bugs): run the detector
    on every frame, unproject each box centre with its depth, cluster the 3D points across frames
    by single linkage cut at ``cluster_distance`` (:func:`spotlight.lifting.lift_and_cluster`)
    and register the highest-confidence detection of each cluster, with a pose from its frame
    (:func:`spotlight.pose.estimate_pose`). Clusters within ``duplicate_distance`` of a switch
    already in the graph are not added twice.

    Args:
        graph: The graph to add to (modified in place).
        frames: The scan's posed RGB-D frames (world-frame ``T_world_camera``).
        detector: Object with ``detect(rgb) -> list[Detection]``; not needed with ``detections``.
        detections: Precomputed detections, one list per frame.
        min_score: Only detections at least this confident count (the authors' 0.7).
        cluster_distance: Single-linkage cut, metres.
        min_cluster_size: Ignore clusters seen in fewer detections.
        duplicate_distance: Skip clusters this close (m) to an existing switch node.
        class_ids: Only detections of these classes (default: all).
        estimate_poses: Estimate each switch's pose (centre + normal) from its best frame.
        label: Class label of the new nodes.
        id_prefix: New ids are ``f"{id_prefix}{k:03d}"`` with the first free ``k``.
        progress: Show a progress bar over the frames.

    Returns:
        The added nodes, best first.

    Raises:
        InvalidInputError: Without ``detector`` and ``detections``, or for a ``detections`` list
            whose length differs from ``frames``.
    """
    from spotlight.lifting import LiftConfig, lift_and_cluster

    fr = list(frames)
    thr = check_in_range("min_score", min_score, 0.0, 1.0)
    dup = check_positive("duplicate_distance", duplicate_distance, allow_zero=True)
    dist = check_positive("cluster_distance", cluster_distance)
    if (
        isinstance(min_cluster_size, bool)
        or not isinstance(min_cluster_size, int)
        or min_cluster_size < 1
    ):
        raise InvalidInputError(
            f"min_cluster_size: must be an integer >= 1, got {min_cluster_size!r}",
            argument="min_cluster_size",
        )
    if detections is None:
        if detector is None or not hasattr(detector, "detect"):
            raise InvalidInputError(
                "detector: need a detector with .detect(rgb), or precomputed detections",
                argument="detector",
            )
        dets = [
            list(detector.detect(f.rgb))
            for f in progress_iter(fr, desc="detecting switches", progress=progress)
        ]
    else:
        dets = [list(d) for d in detections]
        if len(dets) != len(fr):
            raise InvalidInputError(
                f"detections: need one list per frame ({len(fr)}), got {len(dets)}",
                argument="detections",
            )
    if class_ids is not None:
        keep = {int(c) for c in class_ids}
        dets = [[d for d in per if d.class_id in keep] for per in dets]
    lift = LiftConfig(
        min_score=thr,
        distance=dist,
        min_cluster_size=min_cluster_size,
        class_aware=False,
        estimate_poses=estimate_poses,
    )
    cands = lift_and_cluster(fr, dets, lift)
    existing = [n.position for n in graph.nodes(kind=NodeKind.SWITCH)]
    added: list[SceneNode] = []
    k = 0
    for c in cands:
        center = c.pose.center if c.pose is not None else c.center
        if existing and float(np.min(np.linalg.norm(np.stack(existing) - center, axis=1))) <= dup:
            logger.debug(
                "switch candidate at %s duplicates a registered switch",
                np.round(center, 3).tolist(),
            )
            continue
        while f"{id_prefix}{k:03d}" in graph:
            k += 1
        attrs: dict[str, Any] = {"n_detections": c.n_members, "best_frame": c.frame_index}
        node = SceneNode(
            id=f"{id_prefix}{k:03d}",
            label=label,
            centroid=c.center,
            kind=NodeKind.SWITCH,
            class_id=c.class_id,
            pose=c.pose,
            confidence=c.score,
            provenance="switch_detection",
            attributes=attrs,
        )
        graph.add_node(node)
        existing.append(center)
        added.append(node)
    logger.info(
        "registered %d switches from %d frames (%d candidates)", len(added), len(fr), len(cands)
    )
    return added
