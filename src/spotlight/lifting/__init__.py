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

from spotlight.lifting._candidates import ElementCandidate, LiftConfig, lift_and_cluster

__all__ = [
    "ElementCandidate",
    "LiftConfig",
    "lift_and_cluster",
]
