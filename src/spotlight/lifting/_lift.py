"""Lifting detections into the world frame: box centres at their window-median depth."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from spotlight._checks import check_positive
from spotlight._typing import FloatArray, PointsF64
from spotlight.errors import InvalidInputError
from spotlight.types import Detection, RGBDFrame

__all__ = ["LiftedDetections", "lift_boxes", "lift_detections"]

IntArray = npt.NDArray[np.int64]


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
