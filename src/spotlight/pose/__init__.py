"""3D pose of functional elements from RGB-D: plane fits, single-view estimates, close-up views.

The pieces of the paper's pose stage (Sec. III-C): :func:`fit_plane_ransac` (vectorised numpy
RANSAC with a least-squares refit), :func:`estimate_pose` (box centre + plane normal in the world
frame, returned as a :class:`PoseEstimate` with its :class:`EstimateQuality`; settings in
:class:`PoseConfig`),
:func:`refinement_viewpoints` (the authors' close-up camera poses, or a ring),
:func:`gate_view` (accept a view only within 5 cm of the coarse estimate), :func:`consensus_gate`
(its fallback for odometry drift: the close-ups that agree with each other) and
:func:`average_poses` (the paper's mean, or a robust quality-weighted mean).

Examples:
    >>> import numpy as np
    >>> from spotlight.geometry import CameraIntrinsics
    >>> from spotlight.types import BBox, RGBDFrame
    >>> K = CameraIntrinsics.from_fov(64, 48, hfov_deg=60)
    >>> frame = RGBDFrame(np.zeros((48, 64, 3), np.uint8), np.full((48, 64), 0.5, np.float32),
    ...                   K, np.eye(4))
    >>> est = estimate_pose(frame, BBox(20, 14, 44, 34))
    >>> est.quality.inlier_ratio
    1.0
    >>> len(refinement_viewpoints(est.pose, 4))
    4
"""

from __future__ import annotations

from spotlight.pose._average import average_poses
from spotlight.pose._estimate import PoseConfig, PoseEstimate, estimate_pose
from spotlight.pose._ransac import fit_plane_ransac
from spotlight.pose._views import consensus_gate, gate_view, refinement_viewpoints

__all__ = [
    "PoseConfig",
    "PoseEstimate",
    "average_poses",
    "consensus_gate",
    "estimate_pose",
    "fit_plane_ransac",
    "gate_view",
    "refinement_viewpoints",
]
