"""Averaging single-view poses: the paper's mean and a robust, quality-weighted variant."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Literal

import numpy as np

from spotlight._checks import check_positive
from spotlight._typing import FloatArray
from spotlight.errors import InvalidInputError, PoseError, PoseFailure
from spotlight.pose._estimate import EstimateQuality, PoseEstimate
from spotlight.types import ElementPose

__all__ = ["average_poses", "quality_weight"]

logger = logging.getLogger(__name__)


#: Normal error no single view gets below, degrees (camera pose and calibration errors, the
#: smooth depth error of stereo sensors): added to each view's predicted error.
SIGMA_FLOOR_DEG = 0.05
#: Robust averaging drops a view whose normal is more than this many combined predicted
#: standard errors from the reference, ...
GATE_SIGMAS = 4.0  # (tuned on the plate generator's seeds 0–249; 3–12 give the same)
#: ... but never one within this angle of it, degrees.
MIN_GATE_DEG = 1.0


def _sigma(quality: EstimateQuality) -> float:
    """Predicted normal error of a view, degrees (NaN when the estimate did not record one)."""
    s = float(quality.normal_sigma_deg)
    return float(np.hypot(s, SIGMA_FLOOR_DEG)) if np.isfinite(s) else float("nan")


def quality_weight(quality: EstimateQuality) -> float:
    """Weight of a single-view estimate in robust averaging.

    The inverse variance ``1 / σ²`` of its predicted normal error ``σ`` (``normal_sigma_deg``
    plus a floor of ``SIGMA_FLOOR_DEG``), which tracks the measured error (see
    ``benchmarks/pose_protruding.py``, section ``predictors``); without one, the inlier share ×
    depth validity share.
    """
    s = _sigma(quality)
    if np.isfinite(s):
        return float(1.0 / max(s * s, 1e-12))
    return max(float(quality.inlier_ratio) * float(quality.valid_fraction), 1e-6)


def _as_pose_list(
    poses: Sequence[ElementPose | PoseEstimate], weights: Sequence[float] | None
) -> tuple[list[ElementPose], FloatArray, FloatArray]:
    """The poses, their weights and their predicted normal errors (degrees; NaN if unknown)."""
    items = list(poses)
    if not items:
        raise PoseError(
            "average_poses: no poses to average (every view was rejected?)",
            failure=PoseFailure.NO_POSES,
        )
    out: list[ElementPose] = []
    auto: list[float] = []
    sig: list[float] = []
    for i, p in enumerate(items):
        if isinstance(p, PoseEstimate):
            out.append(p.pose)
            auto.append(quality_weight(p.quality))
            sig.append(_sigma(p.quality))
        elif isinstance(p, ElementPose):
            out.append(p)
            auto.append(1.0)
            sig.append(float("nan"))
        else:
            raise InvalidInputError(
                f"poses[{i}]: expected an ElementPose or PoseEstimate, got {type(p).__name__}",
                argument="poses",
            )
    if weights is None:
        w = np.asarray(auto, dtype=np.float64)
    else:
        w = np.asarray(weights, dtype=np.float64).reshape(-1)
        if w.shape != (len(out),):
            raise InvalidInputError(
                f"weights: need one per pose ({len(out)}), got {w.shape}", argument="weights"
            )
        if not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
            raise InvalidInputError(
                "weights: must be finite, non-negative and not all zero", argument="weights"
            )
    return out, w, np.asarray(sig, dtype=np.float64)


def _weighted_mean(centers: FloatArray, normals: FloatArray, w: FloatArray) -> ElementPose:
    ws = w / w.sum()
    c = ws @ centers
    nrm = ws @ normals
    length = float(np.linalg.norm(nrm))
    if length < 1e-6:
        raise PoseError(
            "average_poses: the normals cancel out; no mean direction",
            failure=PoseFailure.DEGENERATE,
        )
    return ElementPose(c, nrm / length)


def _gates(sig: FloatArray, ref: int, max_angle: float) -> FloatArray:
    """Per view, the largest normal deviation (radians) from view ``ref`` that keeps it.

    ``GATE_SIGMAS`` combined predicted errors, at least ``MIN_GATE_DEG``, at most ``max_angle``
    (``max_angle`` alone where a view has no predicted error).
    """
    comb = GATE_SIGMAS * np.hypot(sig, sig[ref])
    gate = np.clip(np.deg2rad(comb), np.deg2rad(MIN_GATE_DEG), max_angle)
    out: FloatArray = np.where(np.isfinite(gate), gate, max_angle)
    return out


def average_poses(
    poses: Sequence[ElementPose | PoseEstimate],
    *,
    method: Literal["mean", "robust"] = "mean",
    weights: Sequence[float] | None = None,
    max_angle_deg: float = 8.0,
    max_distance: float = 0.015,
    reference: ElementPose | None = None,
) -> ElementPose:
    """Fuse single-view poses of one element into one pose (world frame).

    ``"mean"`` is the paper's: arithmetic mean of the centres and of the normals, renormalised
    (weights are ignored). ``"robust"``: take as reference the view whose normal has the least
    summed angle to the others (ties broken by weight) and the per-axis median centre, drop
    views whose normal deviates more than ``max_angle_deg`` from the reference or whose centre
    lies farther than ``max_distance`` from it, and return the weighted mean of the rest. With
    two views only the normal test applies (the better-weighted view is the reference), and
    with two equal weights the result is the mean. A ``reference`` pose (the coarse estimate
    the views refine) takes part in choosing the reference normal and centre, not in the mean,
    which makes two views robust too.
    With :class:`~spotlight.pose.PoseEstimate` inputs each view also carries its predicted normal
    error ``σ`` (``quality.normal_sigma_deg`` plus a 0.05° floor), the quantity that tracks a
    view's actual error (``benchmarks/pose_protruding.py``): a view is then dropped already when
    its normal lies more than 4 combined ``σ`` (at least 1°) from the reference, and, with no
    ``weights``, weighted by ``1 / σ²`` (:func:`quality_weight`).

    Args:
        poses: One pose (or estimate) per accepted view.
        method: ``"mean"`` or ``"robust"``.
        weights: Optional non-negative weight per pose (robust only).
        max_angle_deg: Robust: normal deviation that rejects any view, degrees.
        max_distance: Robust: centre distance that rejects a view, metres.
        reference: Robust: an extra vote for the reference (e.g. the coarse pose).

    Returns:
        The fused :class:`~spotlight.types.ElementPose`.

    Raises:
        PoseError: If ``poses`` is empty or the normals cancel out.
        InvalidInputError: For a bad ``method``, weights or threshold.
    """
    if method not in ("mean", "robust"):
        raise InvalidInputError(
            f"method: must be 'mean' or 'robust', got {method!r}", argument="method"
        )
    max_angle = np.deg2rad(check_positive("max_angle_deg", max_angle_deg))
    max_dist = check_positive("max_distance", max_distance)
    items, w, sig = _as_pose_list(poses, weights)
    centers = np.stack([p.center for p in items])
    normals = np.stack([p.normal for p in items])
    if method == "mean":
        return _weighted_mean(centers, normals, np.ones(len(items)))
    if len(items) == 1:
        return items[0]
    if reference is not None and not isinstance(reference, ElementPose):
        raise InvalidInputError(
            f"reference: expected an ElementPose, got {type(reference).__name__}",
            argument="reference",
        )
    vote_c, vote_n = centers, normals
    if reference is not None:  # the coarse pose votes on the reference, not in the mean
        vote_c = np.vstack([centers, reference.center])
        vote_n = np.vstack([normals, reference.normal])
    n_votes = len(vote_c)
    ang = np.arccos(np.clip(normals @ vote_n.T, -1.0, 1.0))  # (n, votes)
    score = ang.sum(axis=1) - 1e-9 * w  # medoid; weight breaks ties
    if n_votes == 2:
        if w[0] == w[-1] and reference is None:
            return _weighted_mean(centers, normals, w)
        score = -w  # two views: a medoid is a tie, trust the better-weighted one
    ref = int(np.argmin(score))
    normal_ok = ang[ref, : len(items)] <= _gates(sig, ref, max_angle)
    normal_ok[ref] = True
    if n_votes == 2:
        # two views: a centre disagreement cannot say which is right (the mean is the best
        # guess), a normal disagreement beyond max_angle is settled by the weights
        keep = normal_ok
    else:
        dist = np.linalg.norm(centers - np.median(vote_c, axis=0), axis=1)
        keep = normal_ok & (dist <= max_dist)
        if not keep.any():
            keep = np.zeros(len(items), dtype=bool)
            keep[int(np.argmin(np.where(normal_ok, dist, np.inf)))] = True
    if not keep.all():
        logger.debug("robust average: dropped %d of %d views", int((~keep).sum()), len(items))
    return _weighted_mean(centers[keep], normals[keep], w[keep])
