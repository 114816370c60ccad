"""Lift 2D detections from many posed RGB-D frames into clustered world-frame element candidates.

The authors register light switches from a scan by unprojecting every detection, clustering the
3D centres across frames with single linkage cut at 0.15 m (``scipy fclusterdata``) and keeping
the highest-confidence detection per cluster. This module does the same at scale:

* :func:`lift_detections` unprojects each box centre at the median valid depth of a small
  window (vectorised per frame; detections without depth are dropped and counted);
* :func:`cluster_single_linkage` is an exact single-linkage cut (equal to
  ``fclusterdata(..., criterion="distance")``, and to DBSCAN with ``min_samples=1``) that runs in
  about linear time through a voxel grid of side ``t/√3`` (every cell is a clique) plus a
  union-find over neighbouring cells, instead of the O(N²) distance matrix;
* :func:`cluster_detections` / :func:`lift_and_cluster` build :class:`ElementCandidate` s: the
  best detection per cluster, a robust (median) centre, optional pose, and de-duplication of
  clusters of different classes that describe the same element.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from spotlight._checks import check_positive
from spotlight._typing import FloatArray, PointsF64, Vec3
from spotlight.errors import InvalidInputError, PoseError
from spotlight.pose import estimate_pose
from spotlight.types import Detection, ElementPose, RGBDFrame

__all__ = [
    "ElementCandidate",
    "LiftedDetections",
    "cluster_dbscan",
    "cluster_detections",
    "cluster_single_linkage",
    "lift_and_cluster",
    "lift_boxes",
    "lift_detections",
]

logger = logging.getLogger(__name__)

IntArray = npt.NDArray[np.int64]

# Cells have side t/√3, so two points within t can be up to 2 cells apart along each axis: the
# 62 "forward" offsets of the 5x5x5 block (the other 62 are their negatives).
_R = (-2, -1, 0, 1, 2)
_HALF_NEIGHBOURS = np.array(
    [(dx, dy, dz) for dx in _R for dy in _R for dz in _R if (dx, dy, dz) > (0, 0, 0)],
    dtype=np.int64,
)
_BRUTE_FORCE_PAIRS = 4096
# offsets sorted by the least distance two points in cells that far apart can have
_OFFSET_ORDER = np.argsort(
    (np.maximum(np.abs(_HALF_NEIGHBOURS) - 1, 0) ** 2).sum(axis=1), kind="stable"
)
_SMALL_CELL = 8  # cells with at most this many points are linked in one vectorised pass
_CHUNK = 20000  # cell pairs per vectorised block


@dataclass(frozen=True, slots=True)
class LiftedDetections:
    """World-frame points of detections that had depth (all arrays have one row per point).

    Attributes:
        points_world: (N, 3) box-centre points, metres, world frame.
        scores: (N,) detection confidences.
        class_ids: (N,) class ids.
        frame_index: (N,) index of the frame each detection came from.
        detection_index: (N,) index of the detection within its frame's list.
        depth: (N,) median window depth used (camera z), metres.
        n_input: Detections passed in.
        n_no_depth: Detections dropped because their window had no valid depth.
        n_filtered: Detections dropped by ``min_score`` / the depth range.
    """

    points_world: PointsF64
    scores: FloatArray
    class_ids: IntArray
    frame_index: IntArray
    detection_index: IntArray
    depth: FloatArray
    n_input: int
    n_no_depth: int
    n_filtered: int

    def __len__(self) -> int:
        return len(self.scores)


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


def _check_frames(frames: Sequence[RGBDFrame]) -> list[RGBDFrame]:
    out = list(frames)
    for i, f in enumerate(out):
        if not isinstance(f, RGBDFrame):
            raise InvalidInputError(
                f"frames[{i}]: expected an RGBDFrame, got {type(f).__name__}", argument="frames"
            )
    return out


def _window_medians(depth: npt.NDArray[np.float32], uv: FloatArray, half: int) -> FloatArray:
    """Median valid depth in the (2h+1)² window around each rounded (u, v); NaN where none."""
    H, W = depth.shape
    iu = np.rint(uv[:, 0]).astype(np.int64)
    iv = np.rint(uv[:, 1]).astype(np.int64)
    r = np.arange(-half, half + 1)
    du, dv = np.meshgrid(r, r)
    U = iu[:, None] + du.ravel()[None, :]
    V = iv[:, None] + dv.ravel()[None, :]
    inside = (U >= 0) & (U < W) & (V >= 0) & (V < H)
    z = depth[np.clip(V, 0, H - 1), np.clip(U, 0, W - 1)].astype(np.float64)
    ok = inside & np.isfinite(z) & (z > 0)
    z = np.where(ok, z, np.inf)
    z.sort(axis=1)
    c = ok.sum(axis=1)
    rows = np.arange(len(z))
    lo = np.maximum((c - 1) // 2, 0)
    hi = np.maximum(c // 2, 0)
    med = 0.5 * (z[rows, lo] + z[rows, np.minimum(hi, z.shape[1] - 1)])
    out: FloatArray = np.where(c > 0, med, np.nan)
    return out


def lift_boxes(
    frames: Sequence[RGBDFrame],
    frame_index: Any,
    xyxy: Any,
    scores: Any,
    class_ids: Any | None = None,
    *,
    window: int = 2,
    min_score: float = 0.0,
    min_depth: float = 0.0,
    max_depth: float = math.inf,
) -> LiftedDetections:
    """Array form of :func:`lift_detections` (no :class:`Detection` objects; fastest).

    Args:
        frames: The posed RGB-D frames.
        frame_index: (N,) frame of each box.
        xyxy: (N, 4) boxes ``x1, y1, x2, y2`` in that frame's pixels.
        scores: (N,) confidences.
        class_ids: (N,) class ids (default all 0).
        window: Half-size in pixels of the centre-depth window.
        min_score: Drop boxes with a lower confidence.
        min_depth: Drop points nearer than this (camera z), metres.
        max_depth: Drop points farther than this, metres.

    Returns:
        :class:`LiftedDetections` (``detection_index`` counts boxes per frame in input order).
    """
    fr = _check_frames(frames)
    fi = np.asarray(frame_index, dtype=np.int64).reshape(-1)
    n = len(fi)
    boxes = np.asarray(xyxy, dtype=np.float64).reshape(n, 4) if n else np.zeros((0, 4))
    sc = np.asarray(scores, dtype=np.float64).reshape(-1)
    cl = (
        np.zeros(n, dtype=np.int64)
        if class_ids is None
        else np.asarray(class_ids, dtype=np.int64).reshape(-1)
    )
    if sc.shape != (n,) or cl.shape != (n,):
        raise InvalidInputError(
            f"scores/class_ids: need one per box ({n}), got {sc.shape} and {cl.shape}",
            argument="scores",
        )
    if n and (fi.min() < 0 or fi.max() >= len(fr)):
        raise InvalidInputError(
            f"frame_index: must be in [0, {len(fr)}), got range [{fi.min()}, {fi.max()}]",
            argument="frame_index",
        )
    if not np.all(np.isfinite(boxes)):
        raise InvalidInputError("xyxy: boxes must be finite", argument="xyxy")
    if isinstance(window, bool) or not isinstance(window, int) or window < 0:
        raise InvalidInputError(
            f"window: must be an integer >= 0, got {window!r}", argument="window"
        )
    lo_d = check_positive("min_depth", min_depth, allow_zero=True)
    hi_d = float(max_depth)
    if not hi_d > lo_d:
        raise InvalidInputError(
            f"max_depth: must exceed min_depth, got {max_depth!r}", argument="max_depth"
        )
    # detection index within frame, in input order
    order = np.argsort(fi, kind="stable")
    det_idx = np.empty(n, dtype=np.int64)
    if n:
        sorted_fi = fi[order]
        starts = np.r_[0, np.flatnonzero(np.diff(sorted_fi)) + 1]
        counts = np.diff(np.r_[starts, n])
        det_idx[order] = np.arange(n) - np.repeat(starts, counts)
    keep = sc >= float(min_score)
    n_filtered = int(n - keep.sum())
    pts = np.full((n, 3), np.nan)
    zs = np.full(n, np.nan)
    sel = np.flatnonzero(keep)
    sel = sel[np.argsort(fi[sel], kind="stable")]
    if len(sel):
        f_sorted = fi[sel]
        cuts = np.r_[0, np.flatnonzero(np.diff(f_sorted)) + 1, len(sel)]
        for a, b in itertools.pairwise(cuts):
            rows = sel[a:b]
            frame = fr[int(f_sorted[a])]
            uv = np.stack(
                [(boxes[rows, 0] + boxes[rows, 2]) / 2, (boxes[rows, 1] + boxes[rows, 3]) / 2],
                axis=1,
            )
            z = _window_medians(frame.depth, uv, window)
            K = frame.intrinsics
            cam = np.stack([(uv[:, 0] - K.cx) / K.fx * z, (uv[:, 1] - K.cy) / K.fy * z, z], 1)
            pts[rows] = frame.T_world_camera.apply(np.nan_to_num(cam))
            zs[rows] = z
    has_depth = np.isfinite(zs)
    n_no_depth = int((keep & ~has_depth).sum())
    in_range = has_depth & (zs >= lo_d) & (zs <= hi_d)
    n_filtered += int((keep & has_depth & ~in_range).sum())
    ok = keep & in_range
    return LiftedDetections(
        pts[ok], sc[ok], cl[ok], fi[ok], det_idx[ok], zs[ok], n, n_no_depth, n_filtered
    )


def lift_detections(
    frames: Sequence[RGBDFrame],
    detections: Sequence[Sequence[Detection]],
    *,
    window: int = 2,
    min_score: float = 0.0,
    min_depth: float = 0.0,
    max_depth: float = math.inf,
) -> LiftedDetections:
    """Unproject every detection's box centre into the world frame.

    Each centre gets the median valid depth (NaN, inf and ≤ 0 ignored) of the
    ``(2·window+1)²`` pixels around it; detections with none are dropped and counted.

    Args:
        frames: The posed RGB-D frames.
        detections: One list of detections per frame (same length as ``frames``).
        window: Half-size in pixels of the centre-depth window.
        min_score: Drop detections with a lower confidence.
        min_depth: Drop points nearer than this (camera z), metres.
        max_depth: Drop points farther than this, metres.

    Returns:
        :class:`LiftedDetections`.

    Raises:
        InvalidInputError: If ``detections`` does not have one list per frame or holds a
            non-Detection.
    """
    fr = _check_frames(frames)
    dets = list(detections)
    if len(dets) != len(fr):
        raise InvalidInputError(
            f"detections: need one list per frame ({len(fr)}), got {len(dets)}",
            argument="detections",
        )
    rows: list[tuple[float, float, float, float, float, int]] = []
    fidx: list[int] = []
    for i, per in enumerate(dets):
        for d in per:
            if not isinstance(d, Detection):
                raise InvalidInputError(
                    f"detections[{i}]: expected Detection items, got {type(d).__name__}",
                    argument="detections",
                )
            b = d.bbox
            rows.append((b.x1, b.y1, b.x2, b.y2, d.score, d.class_id))
        fidx.extend([i] * len(per))
    arr = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return lift_boxes(
        fr,
        np.asarray(fidx, dtype=np.int64),
        arr[:, :4],
        arr[:, 4],
        arr[:, 5].astype(np.int64),
        window=window,
        min_score=min_score,
        min_depth=min_depth,
        max_depth=max_depth,
    )


class _UnionFind:
    def __init__(self, n: int) -> None:
        self.parent = list(range(n))

    def find(self, a: int) -> int:
        p = self.parent
        root = a
        while p[root] != root:
            root = p[root]
        while p[a] != root:
            p[a], a = root, p[a]
        return root

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)


def _any_within(a: PointsF64, b: PointsF64, t: float) -> bool:
    if len(a) * len(b) <= _BRUTE_FORCE_PAIRS:
        d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2)
        return bool((d2 <= t * t).any())
    from scipy.spatial import cKDTree

    small, big = (a, b) if len(a) < len(b) else (b, a)
    dist, _ = cKDTree(big).query(small, k=1, distance_upper_bound=t * (1 + 1e-12))
    return bool(np.isfinite(dist).any())


def cluster_single_linkage(points: Any, *, distance: float = 0.15) -> IntArray:
    """Exact single-linkage clusters cut at ``distance`` (connected components of the t-graph).

    Equal to ``scipy.cluster.hierarchy.fclusterdata(points, t=distance, criterion="distance")``
    up to label names (the authors' clustering), but about linear in N: points are binned into
    cubes of side ``distance/√3`` (each cube is a clique), and cubes up to two apart are joined when
    any two of their points lie within ``distance``.

    Args:
        points: (N, 3) finite points, metres.
        distance: Linkage distance, metres (> 0).

    Returns:
        (N,) int64 labels ``0..k-1``, numbered by first appearance.

    Raises:
        InvalidInputError: For non-finite points or a non-positive distance.
    """
    from spotlight._checks import as_array

    pts = as_array("points", points, (None, 3))
    t = check_positive("distance", distance)
    n = len(pts)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    side = t / math.sqrt(3.0) * (1 - 1e-9)
    cells = np.floor((pts - pts.min(axis=0)) / side).astype(np.int64) + 2  # room for -2
    dims = cells.max(axis=0) + 3
    if float(np.prod(dims.astype(np.float64))) < 2**62:
        keys = (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]
        uniq, inv = np.unique(keys, return_inverse=True)
        offsets = (_HALF_NEIGHBOURS[:, 0] * dims[1] + _HALF_NEIGHBOURS[:, 1]) * dims[
            2
        ] + _HALF_NEIGHBOURS[:, 2]
    else:  # enormous extent: fall back to row-unique cells and a dict lookup
        uniq_rows, inv = np.unique(cells, axis=0, return_inverse=True)
        lookup = {tuple(r): i for i, r in enumerate(uniq_rows.tolist())}
        uniq = np.arange(len(uniq_rows))
        offsets = None
    inv = inv.reshape(-1)
    m = len(uniq)
    order = np.argsort(inv, kind="stable")
    starts = np.searchsorted(inv[order], np.arange(m))
    ends = np.r_[starts[1:], n]
    sp = pts[order]
    cmin = np.minimum.reduceat(sp, starts, axis=0)
    cmax = np.maximum.reduceat(sp, starts, axis=0)
    # candidate neighbouring cell pairs
    pa: list[IntArray] = []
    pb: list[IntArray] = []
    if offsets is not None:
        for off in offsets[_OFFSET_ORDER]:
            nk = uniq + off
            j = np.searchsorted(uniq, nk)
            j = np.minimum(j, m - 1)
            hit = uniq[j] == nk
            pa.append(np.flatnonzero(hit))
            pb.append(j[hit])
    else:
        a_list, b_list = [], []
        for i, r in enumerate(uniq_rows.tolist()):
            for off in _HALF_NEIGHBOURS.tolist():
                k = lookup.get((r[0] + off[0], r[1] + off[1], r[2] + off[2]))
                if k is not None:
                    a_list.append(i)
                    b_list.append(k)
        pa.append(np.asarray(a_list, dtype=np.int64))
        pb.append(np.asarray(b_list, dtype=np.int64))
    A = np.concatenate(pa) if pa else np.zeros(0, np.int64)
    B = np.concatenate(pb) if pb else np.zeros(0, np.int64)
    # box-to-box gap prefilter
    gap = np.maximum(0.0, np.maximum(cmin[A] - cmax[B], cmin[B] - cmax[A]))
    close = (gap**2).sum(axis=1) <= t * t
    A, B = A[close], B[close]
    t2 = t * (1 + 1e-12)
    occ = ends - starts
    small = (occ[A] <= _SMALL_CELL) & (occ[B] <= _SMALL_CELL)
    # pairs of small cells: vectorised brute force on NaN-padded (cells, P, 3) blocks, in rounds
    # (nearest offsets first); pairs already connected by earlier rounds are skipped
    uf = _UnionFind(m)
    As, Bs = A[small], B[small]
    if len(As):
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        small_cells = np.flatnonzero(occ <= _SMALL_CELL)
        slot = np.full(m, -1, dtype=np.int64)
        slot[small_cells] = np.arange(len(small_cells))
        block = np.full((len(small_cells), _SMALL_CELL, 3), np.nan)
        cell_of_sorted = np.repeat(np.arange(m), occ)
        rank_in_cell = np.arange(n) - np.repeat(starts, occ)
        sel = occ[cell_of_sorted] <= _SMALL_CELL
        block[slot[cell_of_sorted[sel]], rank_in_cell[sel]] = sp[sel]
        comp = np.arange(m)
        la_all: list[IntArray] = []
        lb_all: list[IntArray] = []
        n_rounds = 8
        bounds = np.linspace(0, len(As), n_rounds + 1).astype(np.int64)
        for r in range(n_rounds):
            a_r, b_r = As[bounds[r] : bounds[r + 1]], Bs[bounds[r] : bounds[r + 1]]
            todo = comp[a_r] != comp[b_r]
            a_r, b_r = a_r[todo], b_r[todo]
            for c0 in range(0, len(a_r), _CHUNK):
                a_, b_ = a_r[c0 : c0 + _CHUNK], b_r[c0 : c0 + _CHUNK]
                X, Y = block[slot[a_]], block[slot[b_]]
                d2 = ((X[:, :, None, :] - Y[:, None, :, :]) ** 2).sum(axis=3)
                hit = (d2 <= t2 * t2).any(axis=(1, 2))
                la_all.append(a_[hit])
                lb_all.append(b_[hit])
            if la_all:
                la, lb = np.concatenate(la_all), np.concatenate(lb_all)
                graph = coo_matrix((np.ones(len(la)), (la, lb)), shape=(m, m))
                _, comp = connected_components(graph, directed=False)
        # seed the union-find with these components (root = smallest cell id of each)
        first_cell = np.full(int(comp.max()) + 1, m, dtype=np.int64)
        np.minimum.at(first_cell, comp, np.arange(m))
        uf.parent = first_cell[comp].tolist()
    for a, b in zip(A[~small].tolist(), B[~small].tolist(), strict=True):
        if uf.find(a) == uf.find(b):
            continue
        pa_ = sp[starts[a] : ends[a]]
        pb_ = sp[starts[b] : ends[b]]
        # only points within t of the other cell's box can link
        na = pa_[(np.maximum(0.0, np.maximum(cmin[b] - pa_, pa_ - cmax[b])) ** 2).sum(1) <= t2 * t2]
        if not len(na):
            continue
        nb = pb_[(np.maximum(0.0, np.maximum(cmin[a] - pb_, pb_ - cmax[a])) ** 2).sum(1) <= t2 * t2]
        if len(nb) and _any_within(na, nb, t2):
            uf.union(a, b)
    roots = np.array([uf.find(i) for i in range(m)], dtype=np.int64)
    raw = roots[inv]
    _, first, labels = np.unique(raw, return_index=True, return_inverse=True)
    # renumber by first appearance
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    out: IntArray = rank[labels.reshape(-1)]
    return out


def cluster_dbscan(points: Any, *, eps: float = 0.15, min_samples: int = 5) -> IntArray:
    """DBSCAN: clusters of core points (>= ``min_samples`` points within ``eps``, self included).

    Core points are linked by :func:`cluster_single_linkage` at ``eps``; every other point joins
    the cluster of its nearest core point within ``eps``, or is noise (label -1). Unlike plain
    single linkage, scattered false positives do not chain separate elements together. Points in
    a cell (side ``eps/√3``) holding ``min_samples`` points are core without counting, so dense
    clusters cost no neighbour counts.

    Args:
        points: (N, 3) finite points, metres.
        eps: Neighbourhood radius, metres (> 0).
        min_samples: Neighbours (self included) that make a point core (>= 1; 1 = single linkage).

    Returns:
        (N,) int64 labels ``0..k-1`` by first appearance of a core point, -1 for noise.
    """
    from scipy.spatial import cKDTree

    from spotlight._checks import as_array

    pts = as_array("points", points, (None, 3))
    t = check_positive("eps", eps)
    if isinstance(min_samples, bool) or not isinstance(min_samples, int) or min_samples < 1:
        raise InvalidInputError(
            f"min_samples: must be an integer >= 1, got {min_samples!r}", argument="min_samples"
        )
    n = len(pts)
    if n == 0 or min_samples == 1:
        return cluster_single_linkage(pts, distance=t)
    side = t / math.sqrt(3.0) * (1 - 1e-9)
    cells = np.floor((pts - pts.min(axis=0)) / side).astype(np.int64)
    _, inv, counts = np.unique(cells, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    core = counts[inv] >= min_samples
    tree = cKDTree(pts)
    undecided = np.flatnonzero(~core)
    if len(undecided):
        k = tree.query_ball_point(pts[undecided], r=t, return_length=True)
        core[undecided[np.asarray(k) >= min_samples]] = True
    labels = np.full(n, -1, dtype=np.int64)
    core_idx = np.flatnonzero(core)
    if not len(core_idx):
        return labels
    labels[core_idx] = cluster_single_linkage(pts[core_idx], distance=t)
    border = np.flatnonzero(~core)
    if len(border):
        dist, j = cKDTree(pts[core_idx]).query(pts[border], k=1, distance_upper_bound=t)
        ok = np.isfinite(dist)
        labels[border[ok]] = labels[core_idx[j[ok]]]
    return labels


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


def lift_and_cluster(
    frames: Sequence[RGBDFrame],
    detections: Sequence[Sequence[Detection]],
    *,
    window: int = 2,
    min_score: float = 0.0,
    distance: float = 0.15,
    method: Literal["single", "dbscan"] = "single",
    min_samples: int = 5,
    min_cluster_size: int = 1,
    class_aware: bool = True,
    merge_distance: float = 0.05,
    estimate_poses: bool = False,
    pose_kwargs: dict[str, Any] | None = None,
) -> list[ElementCandidate]:
    """Detections from many posed frames → clustered world-frame element candidates.

    Args:
        frames: The posed RGB-D frames (a scan, or the robot's camera stream).
        detections: One list of detections per frame.
        window: Half-size in pixels of the centre-depth window.
        min_score: Ignore detections below this confidence (the authors use 0.7 for switches).
        distance: Single-linkage distance (DBSCAN eps), metres.
        method: ``"single"`` (the authors') or ``"dbscan"`` (see :func:`cluster_detections`).
        min_samples: DBSCAN core-point threshold.
        min_cluster_size: Drop clusters with fewer detections.
        class_aware: Cluster per class and merge cross-class duplicates.
        merge_distance: De-duplication radius, metres.
        estimate_poses: Also run :func:`spotlight.pose.estimate_pose` on each candidate's best
            detection (``pose`` stays None where that raises :class:`PoseError`).
        pose_kwargs: Keyword arguments for :func:`~spotlight.pose.estimate_pose`
            (e.g. ``PoseConfig().model_dump()``).

    Returns:
        :class:`ElementCandidate` list, best first.

    Example:
        >>> from spotlight.geometry import CameraIntrinsics
        >>> from spotlight.types import BBox
        >>> K = CameraIntrinsics.from_fov(64, 48, hfov_deg=60)
        >>> f = RGBDFrame(np.zeros((48, 64, 3), np.uint8), np.full((48, 64), 1.0, np.float32),
        ...               K, np.eye(4))
        >>> d = [Detection(BBox(10, 10, 20, 20), 0.9), Detection(BBox(11, 10, 21, 20), 0.8)]
        >>> [c.n_members for c in lift_and_cluster([f, f], [d, d[:1]])]
        [3]
    """
    lifted = lift_detections(frames, detections, window=window, min_score=min_score)
    cands = cluster_detections(
        lifted,
        distance=distance,
        method=method,
        min_samples=min_samples,
        min_cluster_size=min_cluster_size,
        class_aware=class_aware,
        merge_distance=merge_distance,
        detections=detections,
    )
    if not estimate_poses:
        return cands
    fr = list(frames)
    kw = dict(pose_kwargs or {})
    out = []
    for c in cands:
        if c.detection is None:  # pragma: no cover - detections are always attached here
            out.append(c)
            continue
        try:
            pose = estimate_pose(fr[c.frame_index], c.detection.bbox, **kw)
        except PoseError as exc:
            logger.warning("no pose for candidate at %s: %s", np.round(c.center, 3).tolist(), exc)
            pose = None
        out.append(replace(c, pose=pose))
    return out
