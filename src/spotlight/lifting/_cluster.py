"""Exact single-linkage and DBSCAN clustering of 3D points in about linear time."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from spotlight._checks import as_array, check_positive
from spotlight._typing import PointsF64
from spotlight.errors import InvalidInputError

__all__ = ["cluster_dbscan", "cluster_single_linkage"]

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
