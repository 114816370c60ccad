"""Vectorised numpy RANSAC plane fit with a least-squares refit on the inliers.

Chosen over open3d's ``PointCloud.segment_plane`` by measurement (``benchmarks/pose.py``):
it is deterministic for a given ``numpy.random.Generator``, needs no guard against open3d's
crashes on tiny inputs, and with pre-emptive scoring (hypotheses scored on a fixed random
subset, the best few rescored on all points) it is faster on 1k–50k points.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from spotlight._checks import check_positive
from spotlight._typing import BoolArray, FloatArray, PointsF64, Vec3
from spotlight.errors import InvalidInputError

__all__ = ["PlaneFit", "fit_plane_ransac"]

logger = logging.getLogger(__name__)

IntArray = npt.NDArray[np.int64]

_BATCH = 128  # hypotheses scored per block (keeps the (n, batch) distance block in cache)
_RESCORE_TOP = 16  # pre-emptive scoring: this many best hypotheses are rescored on all points


@dataclass(frozen=True, slots=True)
class PlaneFit:
    """Result of :func:`fit_plane_ransac`: the plane ``normal · p + offset = 0``.

    Attributes:
        normal: (3,) unit normal (sign arbitrary; callers orient it). NaN when ``success`` is False.
        offset: Plane offset ``d`` in metres (NaN when ``success`` is False).
        inlier_mask: (N,) bool over the *input* points; non-finite points are never inliers.
        inlier_ratio: Inliers / finite points, in [0, 1].
        rms: Root-mean-square point-to-plane distance of the inliers, metres.
        n_points: Finite points that took part.
        n_ignored: Input points dropped because they held NaN or inf.
        iterations: Hypotheses evaluated (fewer than asked when ``confidence`` stopped early).
        success: Whether a plane with enough support was found.
        reason: Why not, when ``success`` is False (empty otherwise).
    """

    normal: Vec3
    offset: float
    inlier_mask: BoolArray
    inlier_ratio: float
    rms: float
    n_points: int
    n_ignored: int
    iterations: int
    success: bool
    reason: str = ""

    @property
    def n_inliers(self) -> int:
        """Number of inliers."""
        return int(np.count_nonzero(self.inlier_mask))

    def distances(self, points: Any) -> FloatArray:
        """Signed distances (N,) of ``points`` (N, 3) to the plane, metres."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out: FloatArray = _dot3(pts, self.normal) + self.offset
        return out


def _dot3(P: FloatArray, n: FloatArray) -> FloatArray:
    """``P @ n`` for (m, 3) points and a (3,) vector, without BLAS.

    OpenBLAS threads even these thin products, which on a busy machine costs 10× more than the
    arithmetic; three fused multiply-adds do not.
    """
    out: FloatArray = P[:, 0] * n[0] + P[:, 1] * n[1] + P[:, 2] * n[2]
    return out


def _dist_block(P: FloatArray, N: FloatArray, d: FloatArray) -> FloatArray:
    """|P @ N.T + d| for (m, 3) points and (B, 3) normals, without BLAS (see :func:`_dot3`)."""
    D = np.multiply.outer(P[:, 0], N[:, 0])
    D += np.multiply.outer(P[:, 1], N[:, 1])
    D += np.multiply.outer(P[:, 2], N[:, 2])
    D += d
    np.abs(D, out=D)
    out: FloatArray = D
    return out


def _failed(n_in: int, n_fin: int, reason: str, iterations: int = 0) -> PlaneFit:
    mask = np.zeros(n_in, dtype=bool)
    mask.setflags(write=False)
    nan3 = np.full(3, np.nan)
    nan3.setflags(write=False)
    return PlaneFit(
        nan3, float("nan"), mask, 0.0, float("nan"), n_fin, n_in - n_fin, iterations, False, reason
    )


def _refit(pts: PointsF64) -> tuple[Vec3, float, float] | None:
    """Least-squares plane of ``pts``: (normal, offset, planarity ratio s2/s1) or None if degenerate."""
    c = pts.mean(axis=0)
    q = pts - c
    cov = np.einsum("ni,nj->ij", q, q)
    w, V = np.linalg.eigh(cov)  # ascending eigenvalues
    if not np.all(np.isfinite(w)) or w[2] <= 0:
        return None
    n = V[:, 0]
    return n, float(-n @ c), float(w[1] / w[2])


def _hypotheses(
    pts: PointsF64, idx: IntArray, sample_size: int
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Planes through each row of samples ``idx`` (B, s): normals (B, 3), offsets (B,), valid (B,)."""
    S = pts[idx]  # (B, s, 3)
    if sample_size == 3:
        n = np.cross(S[:, 1] - S[:, 0], S[:, 2] - S[:, 0])
        c = S[:, 0]
    else:
        c = S.mean(axis=1)
        Q = S - c[:, None, :]
        cov = np.einsum("bsi,bsj->bij", Q, Q)
        w, V = np.linalg.eigh(cov)
        n = V[:, :, 0]
    norm = np.linalg.norm(n, axis=1)
    if sample_size == 3:
        scale = np.abs(S - c[:, None, :]).max(axis=(1, 2))
        valid = norm > 1e-9 * scale * scale
    else:
        # a sample that is itself (nearly) collinear has a vanishing middle eigenvalue
        valid = (w[:, 2] > 0) & (w[:, 1] > 1e-12 * w[:, 2])
    n = n / np.where(valid, norm, 1.0)[:, None]
    d = -np.einsum("bi,bi->b", n, c)
    return n, d, valid


def fit_plane_ransac(
    points: Any,
    *,
    threshold: float = 0.01,
    iterations: int = 1000,
    sample_size: int = 3,
    rng: np.random.Generator | int | None = None,
    confidence: float | None = None,
    min_inliers: int = 3,
    min_inlier_ratio: float = 0.0,
    max_score_points: int | None = 1024,
    refit: bool = True,
) -> PlaneFit:
    """Fit a plane to 3D points with RANSAC, then refit it by least squares on the inliers.

    Non-finite points are dropped (and counted). Never raises for degenerate point sets (empty,
    fewer than ``sample_size`` points, all identical, collinear): the result then has
    ``success=False`` and a ``reason``.

    Args:
        points: (N, 3) points, metres, any frame (the plane comes back in the same frame).
        threshold: Inlier distance to the plane, metres (> 0).
        iterations: Number of minimal-sample hypotheses (>= 1).
        sample_size: Points per hypothesis (>= 3); more than 3 fits each sample by least squares.
        rng: A ``numpy.random.Generator`` or seed; the result is deterministic for a given one.
            ``None`` means seed 0 (deterministic too).
        confidence: If set (in (0, 1)), stop once the standard RANSAC bound says a better plane is
            found with less than ``1 - confidence`` probability (checked every 128 hypotheses).
        min_inliers: A plane needs at least this many inliers (>= 3).
        min_inlier_ratio: A plane needs at least this share of the finite points as inliers.
        max_score_points: Pre-emptive scoring: with more finite points than this, hypotheses are
            scored on a random subset of this size and the 16 best are rescored on all points.
            ``None`` scores every hypothesis on every point.
        refit: Refit the plane on the inliers (least squares) and recompute the inliers.

    Returns:
        A :class:`PlaneFit`.

    Raises:
        InvalidInputError: If ``points`` is not an (N, 3) numeric array or a parameter is out of
            range.

    Examples:
        >>> rng = np.random.default_rng(0)
        >>> xy = rng.uniform(-1, 1, (200, 2))
        >>> fit = fit_plane_ransac(np.c_[xy, np.full(200, 0.5)], rng=rng)
        >>> bool(fit.success), np.round(np.abs(fit.normal), 6).tolist()
        (True, [0.0, 0.0, 1.0])
    """
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            "points: expected a numeric (N, 3) array", argument="points"
        ) from exc
    if arr.size == 0:
        arr = arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidInputError(
            f"points: expected shape (N, 3), got {arr.shape}", argument="points"
        )
    thr = check_positive("threshold", threshold)
    iters = _check_int("iterations", iterations, 1)
    s = _check_int("sample_size", sample_size, 3)
    min_in = _check_int("min_inliers", min_inliers, 3)
    if isinstance(min_inlier_ratio, bool) or not 0.0 <= float(min_inlier_ratio) <= 1.0:
        raise InvalidInputError(
            f"min_inlier_ratio: must be in [0, 1], got {min_inlier_ratio!r}",
            argument="min_inlier_ratio",
        )
    if confidence is not None and not 0.0 < float(confidence) < 1.0:
        raise InvalidInputError(
            f"confidence: must be in (0, 1) or None, got {confidence!r}", argument="confidence"
        )
    if max_score_points is not None:
        max_score_points = _check_int("max_score_points", max_score_points, 16)
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng or 0)

    n_in = len(arr)
    finite = np.isfinite(arr).all(axis=1)
    pts = arr[finite]
    n = len(pts)
    if n < max(s, 3):
        return _failed(n_in, n, f"too few finite points: {n} < {max(s, 3)}")
    # centre for numerical stability (large world coordinates)
    origin = pts.mean(axis=0)
    local = pts - origin
    extent = float(np.abs(local).max())
    if extent == 0.0:
        return _failed(n_in, n, "all points are identical")
    if not extent < 1e100:
        return _failed(n_in, n, f"coordinates too large to fit (extent {extent:.3g} m)")
    need = max(min_in, math.ceil(float(min_inlier_ratio) * n))

    # scoring set
    if max_score_points is not None and n > max_score_points:
        score_idx = gen.choice(n, size=max_score_points, replace=False)
        score_pts = local[score_idx].astype(np.float32)
    else:
        score_idx = None
        score_pts = local.astype(np.float32)
    m = len(score_pts)

    best_count = -1
    all_n: list[FloatArray] = []
    all_d: list[FloatArray] = []
    all_c: list[FloatArray] = []
    done = 0
    limit = iters
    while done < limit:
        b = min(_BATCH, limit - done)
        idx = _draw_samples(gen, n, b, s)
        nrm, off, valid = _hypotheses(local, idx, s)
        done += b
        if not valid.any():
            continue
        nrm, off = nrm[valid], off[valid]
        D = _dist_block(score_pts, nrm.astype(np.float32), off.astype(np.float32))
        counts = np.count_nonzero(thr > D, axis=0)
        all_n.append(nrm)
        all_d.append(off)
        all_c.append(counts)
        cmax = int(counts.max())
        if cmax > best_count:
            best_count = cmax
            if confidence is not None and cmax > 0:
                w = cmax / m
                p_fail = 1.0 - w**s
                if p_fail <= 0.0:
                    limit = done
                else:
                    needed = math.log(1.0 - float(confidence)) / math.log(p_fail)
                    limit = min(iters, max(done, math.ceil(needed)))
    if not all_n:
        return _failed(n_in, n, "all points are collinear: no plane hypothesis", done)
    N = np.concatenate(all_n)
    Dd = np.concatenate(all_d)
    C = np.concatenate(all_c)
    if score_idx is not None:
        top = np.argsort(-C, kind="stable")[:_RESCORE_TOP]
        full = _dist_block(local, N[top], Dd[top]) < thr
        k = int(np.argmax(full.sum(axis=0)))
        normal, offset = N[top[k]], float(Dd[top[k]])
    else:
        k = int(np.argmax(C))
        normal, offset = N[k], float(Dd[k])
    inl = np.abs(_dot3(local, normal) + offset) < thr
    if refit and np.count_nonzero(inl) >= 3:
        for _ in range(2):
            res = _refit(local[inl])
            if res is None:
                break
            n2, d2, _ratio = res
            inl2 = np.abs(_dot3(local, n2) + d2) < thr
            if np.count_nonzero(inl2) < np.count_nonzero(inl) * 0.9 or np.count_nonzero(inl2) < 3:
                break
            normal, offset, inl = n2, d2, inl2
    n_inl = int(np.count_nonzero(inl))
    # collinear inliers do not define a plane
    inlier_pts = local[inl]
    if n_inl >= 3:
        q = inlier_pts - inlier_pts.mean(axis=0)
        ev = np.linalg.eigvalsh(np.einsum("ni,nj->ij", q, q))  # ascending; singular values²
        sv = np.sqrt(np.maximum(ev[::-1], 0.0))
        if sv[1] <= 1e-6 * max(sv[0], 1e-300) or sv[1] < 1e-12:
            return _failed(n_in, n, "inlier points are collinear: no unique plane", done)
    if n_inl < need:
        return _failed(
            n_in, n, f"no plane with enough support: best has {n_inl} inliers, need {need}", done
        )
    normal = normal / np.linalg.norm(normal)
    offset_world = float(offset - normal @ origin)
    mask = np.zeros(n_in, dtype=bool)
    mask[np.flatnonzero(finite)[inl]] = True
    mask.setflags(write=False)
    resid = _dot3(inlier_pts, normal) + offset
    normal = normal.copy()
    normal.setflags(write=False)
    return PlaneFit(
        normal,
        offset_world,
        mask,
        n_inl / n,
        float(np.sqrt(np.mean(resid**2))),
        n,
        n_in - n,
        done,
        True,
    )


def _draw_samples(gen: np.random.Generator, n: int, b: int, s: int) -> IntArray:
    """(b, s) indices in [0, n), distinct within each row."""
    if s == 3 and n >= 3:
        i0 = gen.integers(0, n, b)
        i1 = (i0 + gen.integers(1, n, b)) % n
        i2 = gen.integers(0, n - 2, b)
        # map i2 into [0, n) minus {i0, i1}
        lo, hi = np.minimum(i0, i1), np.maximum(i0, i1)
        i2 = i2 + (i2 >= lo)
        i2 = i2 + (i2 >= hi)
        return np.stack([i0, i1, i2], axis=1)
    if n > 10 * s:  # duplicates are rare and harmless to a least-squares sample fit
        return gen.integers(0, n, (b, s))
    if n == s:
        return np.tile(np.arange(n), (b, 1))
    keys = gen.random((b, n))
    out: IntArray = np.argpartition(keys, s - 1, axis=1)[:, :s]
    return out


def _check_int(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise InvalidInputError(
            f"{name}: must be an integer >= {low}, got {value!r}", argument=name
        )
    return int(value)
