"""Element candidates: clusters of lifted detections, best detection per cluster, de-duplication."""

from __future__ import annotations

import itertools
import logging
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import numpy.typing as npt
from pydantic import Field

from spotlight._checks import check_positive
from spotlight._config import FrozenConfig
from spotlight._typing import FloatArray, PointsF64, Vec3
from spotlight.errors import InvalidInputError, PoseError
from spotlight.lifting._cluster import cluster_dbscan, cluster_single_linkage
from spotlight.lifting._lift import LiftedDetections, lift_detections
from spotlight.pose import PoseConfig, estimate_pose
from spotlight.types import Detection, ElementPose, RGBDFrame

__all__ = ["ElementCandidate", "LiftConfig", "cluster_detections", "lift_and_cluster"]

logger = logging.getLogger(__name__)

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class ElementCandidate:
    """One clustered element: its best detection and where it is.

    Attributes:
        center: (3,) median of the cluster's points, metres, world frame.
        best_point: (3,) the best detection's own point, world frame.
        score: Highest confidence in the cluster.
        class_id: Class of the best detection.
        frame_index: Frame of the best detection.
        detection_index: Index of the best detection within that frame.
        detection: The best :class:`~spotlight.types.Detection`, when detections were given.
        n_members: Detections in the cluster (after merging duplicates).
        members: (n_members,) row indices into the :class:`LiftedDetections`.
        extent: (2, 3) per-axis min and max of the cluster's points.
        pose: Pose of the best detection when requested and estimable, else None.
    """

    center: Vec3
    best_point: Vec3
    score: float
    class_id: int
    frame_index: int
    detection_index: int
    detection: Detection | None
    n_members: int
    members: IntArray = field(repr=False)
    extent: FloatArray = field(repr=False)
    pose: ElementPose | None = None


def cluster_detections(
    lifted: LiftedDetections,
    *,
    distance: float = 0.15,
    method: Literal["single", "dbscan"] = "single",
    min_samples: int = 5,
    min_cluster_size: int = 1,
    class_aware: bool = True,
    merge_distance: float = 0.05,
    detections: Sequence[Sequence[Detection]] | None = None,
) -> list[ElementCandidate]:
    """Cluster lifted detections into element candidates (best detection per cluster).

    Args:
        lifted: Output of :func:`lift_detections` / :func:`lift_boxes`.
        distance: Linkage distance (DBSCAN's eps), metres (the authors' 0.15 m).
        method: ``"single"``: single linkage, the authors' clustering. ``"dbscan"``:
            :func:`cluster_dbscan` with ``min_samples``; noise detections are dropped, and
            scattered false positives cannot chain elements together.
        min_samples: DBSCAN core-point threshold (ignored by ``"single"``).
        min_cluster_size: Drop clusters with fewer detections (isolated false positives);
            with ``min_cluster_size > 1`` this behaves like DBSCAN's noise rejection.
        class_aware: Cluster each class separately, then merge clusters of different classes
            whose centres lie within ``merge_distance`` (keeping the higher-confidence one).
        merge_distance: De-duplication radius for clusters, metres.
        detections: The per-frame detection lists, to attach the best :class:`Detection`.

    Returns:
        Candidates sorted by descending score.
    """
    if not isinstance(lifted, LiftedDetections):
        raise InvalidInputError(
            f"lifted: expected LiftedDetections, got {type(lifted).__name__}", argument="lifted"
        )
    if (
        isinstance(min_cluster_size, bool)
        or not isinstance(min_cluster_size, int)
        or min_cluster_size < 1
    ):
        raise InvalidInputError(
            f"min_cluster_size: must be an integer >= 1, got {min_cluster_size!r}",
            argument="min_cluster_size",
        )
    merge = check_positive("merge_distance", merge_distance, allow_zero=True)
    n = len(lifted)
    if n == 0:
        return []
    pts = lifted.points_world
    if method not in ("single", "dbscan"):
        raise InvalidInputError(
            f"method: must be 'single' or 'dbscan', got {method!r}", argument="method"
        )

    def _cluster(p: PointsF64) -> IntArray:
        if method == "single":
            return cluster_single_linkage(p, distance=distance)
        return cluster_dbscan(p, eps=distance, min_samples=min_samples)

    if class_aware:
        labels = np.full(n, -1, dtype=np.int64)
        nxt = 0
        for c in np.unique(lifted.class_ids):
            rows = np.flatnonzero(lifted.class_ids == c)
            sub = _cluster(pts[rows])
            labels[rows] = np.where(sub >= 0, sub + nxt, -1)
            nxt += int(sub.max()) + 1 if len(sub) else 0
    else:
        labels = _cluster(pts)
    order = np.argsort(labels, kind="stable")
    order = order[labels[order] >= 0]  # DBSCAN noise is dropped
    n_kept = len(order)
    if n_kept == 0:
        return []
    sl = labels[order]
    cuts = np.r_[0, np.flatnonzero(np.diff(sl)) + 1, n_kept]
    groups = [order[a:b] for a, b in itertools.pairwise(cuts)]
    # de-duplicate: clusters (of different classes) whose median centres are close
    centers = np.stack([np.median(pts[g], axis=0) for g in groups])
    best_score = np.array([lifted.scores[g].max() for g in groups])
    if class_aware and merge > 0 and len(groups) > 1:
        ranked = np.argsort(-best_score, kind="stable")
        owner = np.arange(len(groups))
        from scipy.spatial import cKDTree

        tree = cKDTree(centers)
        for g in ranked.tolist():
            if owner[g] != g:
                continue
            for h in tree.query_ball_point(centers[g], merge):
                if h != g and owner[h] == h and best_score[h] <= best_score[g]:
                    owner[h] = g
        merged: dict[int, list[IntArray]] = {}
        for g in range(len(groups)):
            merged.setdefault(int(owner[g]), []).append(groups[g])
        groups = [np.concatenate(v) for v in merged.values()]
    out: list[ElementCandidate] = []
    for g in groups:
        if len(g) < min_cluster_size:
            continue
        gp = pts[g]
        k = int(g[int(np.argmax(lifted.scores[g]))])
        fi, di = int(lifted.frame_index[k]), int(lifted.detection_index[k])
        det = detections[fi][di] if detections is not None else None
        out.append(
            ElementCandidate(
                center=np.median(gp, axis=0),
                best_point=pts[k].copy(),
                score=float(lifted.scores[k]),
                class_id=int(lifted.class_ids[k]),
                frame_index=fi,
                detection_index=di,
                detection=det,
                n_members=len(g),
                members=np.sort(g),
                extent=np.stack([gp.min(axis=0), gp.max(axis=0)]),
            )
        )
    out.sort(key=lambda c: -c.score)
    logger.info("clustered %d detections into %d candidates", n, len(out))
    return out


class LiftConfig(FrozenConfig):
    """Settings of :func:`lift_and_cluster`: depth window, score threshold, clustering, poses."""

    window: int = Field(2, ge=0, description="Half-size in pixels of the centre-depth window.")
    min_score: float = Field(
        0.0,
        ge=0,
        le=1,
        description="Ignore detections below this confidence (the authors use 0.7 for switches).",
    )
    distance: float = Field(0.15, gt=0, description="Single-linkage distance (DBSCAN eps), metres.")
    method: Literal["single", "dbscan"] = Field(
        "single",
        description="'single': single linkage, the authors' clustering; 'dbscan': DBSCAN with "
        "min_samples (noise detections dropped; see cluster_detections).",
    )
    min_samples: int = Field(5, ge=1, description="DBSCAN core-point threshold.")
    min_cluster_size: int = Field(1, ge=1, description="Drop clusters with fewer detections.")
    class_aware: bool = Field(
        True, description="Cluster per class and merge cross-class duplicates."
    )
    merge_distance: float = Field(0.05, ge=0, description="De-duplication radius, metres.")
    estimate_poses: bool = Field(
        False,
        description="Also estimate each candidate's pose from its best detection (pose stays "
        "None where spotlight.pose.estimate_pose raises PoseError).",
    )
    pose: PoseConfig = Field(
        default_factory=PoseConfig, description="Settings of the pose estimates."
    )


_DEFAULT_CONFIG = LiftConfig()  # frozen, so one shared default is safe


def lift_and_cluster(
    frames: Sequence[RGBDFrame],
    detections: Sequence[Sequence[Detection]],
    config: LiftConfig = _DEFAULT_CONFIG,
) -> list[ElementCandidate]:
    """Detections from many posed frames → clustered world-frame element candidates.

    Args:
        frames: The posed RGB-D frames (a scan, or the robot's camera stream).
        detections: One list of detections per frame.
        config: Depth window, score threshold, clustering and pose settings
            (see :class:`LiftConfig`).

    Returns:
        :class:`ElementCandidate` list, best first.

    Raises:
        InvalidInputError: For a ``config`` that is not a :class:`LiftConfig`, or bad
            ``frames``/``detections``.

    Examples:
        >>> from spotlight.geometry import CameraIntrinsics
        >>> from spotlight.types import BBox
        >>> K = CameraIntrinsics.from_fov(64, 48, hfov_deg=60)
        >>> f = RGBDFrame(np.zeros((48, 64, 3), np.uint8), np.full((48, 64), 1.0, np.float32),
        ...               K, np.eye(4))
        >>> d = [Detection(BBox(10, 10, 20, 20), 0.9), Detection(BBox(11, 10, 21, 20), 0.8)]
        >>> [c.n_members for c in lift_and_cluster([f, f], [d, d[:1]])]
        [3]
    """
    if not isinstance(config, LiftConfig):
        raise InvalidInputError(
            f"config: expected a LiftConfig, got {type(config).__name__}", argument="config"
        )
    cfg = config
    lifted = lift_detections(frames, detections, window=cfg.window, min_score=cfg.min_score)
    cands = cluster_detections(
        lifted,
        distance=cfg.distance,
        method=cfg.method,
        min_samples=cfg.min_samples,
        min_cluster_size=cfg.min_cluster_size,
        class_aware=cfg.class_aware,
        merge_distance=cfg.merge_distance,
        detections=detections,
    )
    if not cfg.estimate_poses:
        return cands
    fr = list(frames)
    out = []
    for c in cands:
        if c.detection is None:  # pragma: no cover - detections are always attached here
            out.append(c)
            continue
        try:
            pose = estimate_pose(fr[c.frame_index], c.detection.bbox, config=cfg.pose).pose
        except PoseError as exc:
            logger.warning("no pose for candidate at %s: %s", np.round(c.center, 3).tolist(), exc)
            pose = None
        out.append(replace(c, pose=pose))
    return out
