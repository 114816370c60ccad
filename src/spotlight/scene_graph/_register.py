"""Register the light switches a 3D segmentation misses, from posed RGB-D frames of the scan."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from pydantic import Field

from spotlight._checks import check_config
from spotlight._config import FrozenConfig
from spotlight._progress import progress_iter
from spotlight.errors import InvalidInputError
from spotlight.scene_graph._records import NodeKind, SceneNode
from spotlight.types import Detection, RGBDFrame, SupportsDetect

if TYPE_CHECKING:
    from spotlight.scene_graph._scene import SceneGraph

__all__ = ["RegisterConfig", "SupportsDetect", "register_switches"]

logger = logging.getLogger(__name__)


class RegisterConfig(FrozenConfig):
    """Settings of :func:`register_switches` (pydantic, frozen; an impossible value names its field).

    Examples:
        >>> RegisterConfig(min_score=0.5).cluster_distance
        0.15
    """

    min_score: float = Field(
        0.7,
        ge=0.0,
        le=1.0,
        description="Only detections at least this confident count (the authors' 0.7).",
    )
    cluster_distance: float = Field(
        0.15, gt=0.0, description="Single-linkage cut across frames, metres."
    )
    min_cluster_size: int = Field(1, ge=1, description="Ignore clusters seen in fewer detections.")
    duplicate_distance: float = Field(
        0.1, ge=0.0, description="Skip clusters this close (m) to an existing switch node."
    )
    class_ids: tuple[int, ...] | None = Field(
        None, description="Only detections of these classes; None keeps all."
    )
    estimate_poses: bool = Field(
        True, description="Estimate each switch's pose (centre + normal) from its best frame."
    )
    label: str = Field("light switch", min_length=1, description="Class label of the new nodes.")
    id_prefix: str = Field(
        "switch_", description='New ids are f"{id_prefix}{k:03d}" with the first free k.'
    )


_DEFAULT = RegisterConfig()


def register_switches(
    graph: SceneGraph,
    frames: Sequence[RGBDFrame],
    detector: SupportsDetect | None = None,
    *,
    detections: Sequence[Sequence[Detection]] | None = None,
    config: RegisterConfig = _DEFAULT,
    progress: bool = True,
) -> list[SceneNode]:
    """Detect switches in posed frames, lift and cluster them, and add one node per switch.

    The paper's registration (original implementation §6.2, without its bugs): run the detector
    on every frame, unproject each box centre with its depth, cluster the 3D points across frames
    by single linkage cut at ``config.cluster_distance`` (:func:`spotlight.lifting.lift_and_cluster`)
    and register the highest-confidence detection of each cluster, with a pose from its frame
    (:func:`spotlight.pose.estimate_pose`). Clusters within ``config.duplicate_distance`` of a
    switch already in the graph are not added twice.

    Args:
        graph: The graph to add to (modified in place).
        frames: The scan's posed RGB-D frames (world-frame ``T_world_camera``).
        detector: Object with ``detect(rgb) -> list[Detection]``; not needed with ``detections``.
        detections: Precomputed detections, one list per frame.
        config: Score threshold, clustering, duplicate distance, class filter, poses, node naming
            (:class:`RegisterConfig`).
        progress: Show a progress bar over the frames.

    Returns:
        The added nodes, best first.

    Raises:
        InvalidInputError: Without ``detector`` and ``detections``, for a ``detections`` list
            whose length differs from ``frames``, or a ``config`` that is not a
            :class:`RegisterConfig`.
    """
    from spotlight.lifting import LiftConfig, lift_and_cluster

    cfg = check_config(config, RegisterConfig)
    fr = list(frames)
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
    if cfg.class_ids is not None:
        keep = set(cfg.class_ids)
        dets = [[d for d in per if d.class_id in keep] for per in dets]
    lift = LiftConfig(
        min_score=cfg.min_score,
        distance=cfg.cluster_distance,
        min_cluster_size=cfg.min_cluster_size,
        class_aware=False,
        estimate_poses=cfg.estimate_poses,
    )
    cands = lift_and_cluster(fr, dets, lift)
    existing = [n.position for n in graph.nodes(kind=NodeKind.SWITCH)]
    added: list[SceneNode] = []
    k = 0
    for c in cands:
        center = c.pose.center if c.pose is not None else c.center
        if (
            existing
            and float(np.min(np.linalg.norm(np.stack(existing) - center, axis=1)))
            <= cfg.duplicate_distance
        ):
            logger.debug(
                "switch candidate at %s duplicates a registered switch",
                np.round(center, 3).tolist(),
            )
            continue
        while f"{cfg.id_prefix}{k:03d}" in graph:
            k += 1
        attrs: dict[str, Any] = {"n_detections": c.n_members, "best_frame": c.frame_index}
        node = SceneNode(
            id=f"{cfg.id_prefix}{k:03d}",
            label=cfg.label,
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
