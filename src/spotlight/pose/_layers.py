"""Parallel-layer plane fit: one normal shared by the wall, a plate's face and a knob's face.

A switch plate stands 5–15 mm proud of its wall and a knob more; their faces are parallel to
the wall. A single RANSAC plane with a threshold of a few millimetres can then win by slicing
diagonally through plate and wall (tilt ≈ atan(protrusion / plate size)), because the slice
holds more inliers than either surface alone. Scoring a normal by the points lying within
``± threshold`` of its best few *parallel* planes (layers) removes that optimum: at the true
normal the wall and the face each collapse into one narrow peak of the offsets ``n · p``,
while a slicing normal smears both. The winner is refined by least squares on all layers at
once (each layer centred on its own mean); the final normal is the least-squares plane of the
best-supported layer (the wall or the face) alone, the most precise on the simulator's frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from spotlight._typing import FloatArray, PointsF64, Vec3
from spotlight.pose._ransac import PlaneFit, _draw_samples, _hypotheses

__all__ = ["LayerFit", "fit_layers", "layer_plane", "normal_sigma_deg"]

IntArray = npt.NDArray[np.int64]

_BINS_PER_THR = 4  # histogram bins per threshold (sharpness score)
_VALLEY = 0.75  # a second layer needs a density valley below this share of the lower peak
_REFINE_TOP = 1
_SAME = float(np.cos(np.deg2rad(0.5)))  # starts closer than this are one start
#: The textbook formula underestimates the error ~3.4× (correlated depth error, inliers cut at
#: the threshold): median measured error / formula = 4.0 on the generator's tuning seeds 0–249,
#: and the median of a 2-D angle error is 1.18 σ.
_SIGMA_CALIBRATION = 3.4  # candidates refined on all points
_REFINE_STEPS = 1


@dataclass(frozen=True, slots=True)
class LayerFit:
    """Parallel planes ``normal · p = offsets[k]`` (same frame as the input points).

    Attributes:
        normal: (3,) unit normal shared by every layer (sign as fitted; callers orient it).
        offsets: (L,) layer offsets along ``normal``, metres, ascending.
        support: (L,) points within ``± threshold`` of each layer.
        labels: (N,) index of each point's layer, -1 for points on none.
        score: Sharpness of the offsets along ``normal`` (higher is better; see ``_sharpness``).
    """

    normal: Vec3
    offsets: FloatArray
    support: IntArray
    labels: IntArray
    score: float


def _sharpness(s: FloatArray, thr: float) -> FloatArray:
    """How concentrated the offsets ``s`` (m, B) are along each of B normals.

    The collision probability ``Σ_bins p²`` of a histogram of bin ``thr / 4`` smoothed by ``[1, 2, 1] / 4``
    (a Parzen estimate of ``∫ f²``; sharp parallel layers score high, a slice smears them).
    """
    m, B = s.shape
    h = thr / _BINS_PER_THR
    lo = s.min(axis=0)
    k = ((s - lo) / h).astype(np.int64) + 1
    nb = int(k.max()) + 2
    k += np.arange(B)[None, :] * nb
    counts = np.bincount(k.ravel(), minlength=B * nb).reshape(B, nb).astype(np.float64)
    smooth = 0.5 * counts
    smooth[:, 1:] += 0.25 * counts[:, :-1]
    smooth[:, :-1] += 0.25 * counts[:, 1:]
    out: FloatArray = np.einsum("bk,bk->b", counts, smooth) / float(m * m)
    return out


def _find_layers(
    s: FloatArray, thr: float, max_layers: int, min_support: int
) -> tuple[FloatArray, IntArray]:
    """Offsets (ascending) and supports of up to ``max_layers`` layers in the 1-D offsets ``s``.

    A layer is a peak of the histogram (bin ``thr / 4``) smoothed over ``± thr / 4``, with at
    least ``min_support`` points within ``± thr``, separated from every stronger layer by a
    valley (its emptiest bin) below ``_VALLEY`` of the lower peak (a noisy surface's shoulders are no layers);
    its offset is the mean of the points within ``± thr / 4`` of the peak.
    """
    h = thr / _BINS_PER_THR
    lo = float(s.min())
    k = ((s - lo) / h).astype(np.int64) + 2 * _BINS_PER_THR  # room for the kernels
    nb = int(k.max()) + 2 * _BINS_PER_THR + 1
    counts = np.bincount(k, minlength=nb).astype(np.float64)
    sums = np.bincount(k, weights=s, minlength=nb)
    half = _BINS_PER_THR // 4
    narrow = np.ones(2 * half + 1)
    dens = np.convolve(counts, narrow, "same")
    dsum = np.convolve(sums, narrow, "same")
    support = np.convolve(counts, np.ones(2 * _BINS_PER_THR + 1), "same")
    pad = np.concatenate([[-1.0], dens, [-1.0]])
    peaks = np.flatnonzero((dens >= pad[:-2]) & (dens > pad[2:]) & (support >= min_support))
    peaks = peaks[np.argsort(-dens[peaks], kind="stable")]
    chosen: list[int] = []
    for j in peaks:
        if len(chosen) == max_layers:
            break
        ok = True
        for i in chosen:
            a, b = (i, j) if i < j else (j, i)
            low = counts[a : b + 1].min() * len(narrow)  # the emptiest bin between them
            if b - a < _BINS_PER_THR or low >= _VALLEY * min(dens[i], dens[j]):
                ok = False
                break
        if ok:
            chosen.append(int(j))
    chosen.sort()
    offs = np.array([dsum[j] / dens[j] for j in chosen], dtype=np.float64)
    sup = np.array([support[j] for j in chosen], dtype=np.int64)
    return offs, sup


def _label(s: FloatArray, offsets: FloatArray, thr: float) -> IntArray:
    """Each offset's nearest layer within ``thr`` (-1 if none)."""
    if not len(offsets):
        return np.full(len(s), -1, dtype=np.int64)
    d = np.abs(s[:, None] - offsets[None, :])
    out: IntArray = np.where(d.min(axis=1) < thr, np.argmin(d, axis=1), -1)
    return out


def _pooled_normal(pts: PointsF64, labels: IntArray, n_layers: int) -> Vec3 | None:
    """Least-squares normal of parallel planes (None if degenerate).

    The smallest eigenvector of the pooled scatter of every layer's points about that layer's
    own mean.
    """
    on = labels >= 0
    q = pts[on]
    lab = labels[on]
    if len(q) < 3:
        return None
    cnt = np.bincount(lab, minlength=n_layers).astype(np.float64)
    mu: FloatArray = np.stack(
        [np.bincount(lab, weights=q[:, i], minlength=n_layers) for i in range(3)], 1
    ).astype(np.float64)
    mu /= np.maximum(cnt, 1.0)[:, None]
    cov = q.T @ q - np.einsum("k,ki,kj->ij", cnt, mu, mu)
    w, V = np.linalg.eigh(cov)
    if not np.all(np.isfinite(w)) or w[1] <= 0:
        return None
    n: Vec3 = V[:, 0]
    return n


def _cross(a: Vec3, b: Vec3) -> Vec3:
    """``a × b`` for two (3,) vectors (``np.cross`` costs ~20× more at this size)."""
    out: Vec3 = np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )
    return out


_PHI = np.arange(8) * (np.pi / 4)
_COS, _SIN = np.cos(_PHI)[:, None], np.sin(_PHI)[:, None]


def _tilts(normal: Vec3, angle_deg: float) -> FloatArray:
    """(9, 3) unit normals: ``normal`` and its tilts by ``angle_deg`` in 8 directions."""
    a = _cross(normal, np.array([1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0]))
    a /= np.sqrt(a @ a)
    b = _cross(normal, a)
    out = np.empty((9, 3))
    out[0] = normal
    out[1:] = normal + np.tan(np.deg2rad(angle_deg)) * (_COS * a + _SIN * b)
    res: FloatArray = out / np.sqrt(np.einsum("ij,ij->i", out, out))[:, None]
    return res


def _refine(
    pts: PointsF64, normal: Vec3, thr: float, max_layers: int, need: int
) -> tuple[Vec3, float]:
    """Refine a normal; returns it and its sharpness.

    Pooled least squares on the layers, then a local search for the sharpest offsets (tilts of
    2°, 1°, 0.5°, 0.25°), then least squares again.
    """
    for step in range(_REFINE_STEPS + 1):
        s = pts @ normal
        offs, _sup = _find_layers(s, thr, max_layers, need)
        n2 = _pooled_normal(pts, _label(s, offs, thr), len(offs))
        if n2 is not None:
            normal = n2 if n2 @ normal >= 0 else -n2
        if step == 0:
            for ang in (2.0, 1.0, 0.5, 0.25):
                cand = _tilts(normal, ang)
                normal = cand[int(np.argmax(_sharpness(pts @ cand.T, thr)))]
    score = float(_sharpness((pts @ normal)[:, None], thr)[0])
    return normal, score


def fit_layers(
    points: PointsF64,
    *,
    threshold: float,
    rng: np.random.Generator,
    initial: Vec3 | None = None,
    hypotheses: int = 128,
    max_layers: int = 3,
    score_points: int = 512,
    refine_points: int = 768,
    min_support: float = 0.03,
) -> LayerFit | None:
    """Fit up to ``max_layers`` parallel planes to ``points`` (N, 3), metres, any frame.

    Candidate normals are ``initial`` (e.g. a RANSAC plane's) and planes through random point
    triples; each is scored on a random subset by the points within ``± threshold`` of its best
    ``max_layers`` disjoint layers, and the best few are refined on all points (layers found,
    pooled least-squares normal, repeated) and rescored. A layer needs ``min_support`` of the
    points. Returns None when no candidate defines a plane.
    """
    n = len(points)
    if n < 3:
        return None
    origin = points.mean(axis=0)
    local = points - origin
    need = max(3, int(np.ceil(min_support * n)))
    idx = _draw_samples(rng, n, hypotheses, 3)
    N, _d, valid = _hypotheses(local, idx, 3)
    N = N[valid]
    if initial is not None and np.all(np.isfinite(initial)):
        N = np.vstack([np.asarray(initial, dtype=np.float64)[None, :], N])
    if not len(N):
        return None
    sub = local[rng.choice(n, size=score_points, replace=False)] if n > score_points else local
    scores = _sharpness(sub @ N.T, threshold)
    top = np.argsort(-scores, kind="stable")[:_REFINE_TOP]
    ref = local[rng.choice(n, size=refine_points, replace=False)] if n > refine_points else local
    need_ref = max(3, int(np.ceil(min_support * len(ref))))
    starts = [N[t] / np.linalg.norm(N[t]) for t in top]
    pca = _pooled_normal(ref, np.zeros(len(ref), dtype=np.int64), 1)
    if pca is not None and all(abs(pca @ v) < _SAME for v in starts):
        starts.append(pca)  # the plane of everything: a plate centred in the box does not tilt it
    best_n, best_score = starts[0], -1.0
    for normal in starts:
        normal, score = _refine(ref, normal, threshold, max_layers, need_ref)
        if score > best_score:
            best_n, best_score = normal, score
    s = local @ best_n
    offs, sup = _find_layers(s, threshold, max_layers, need)
    labels = _label(s, offs, threshold)
    if len(offs):  # the normal itself from the best-supported layer alone (on the simulator's
        # 0.3 m close-ups 0.032° against 0.082° pooled over all layers: a plate face is less flat)
        k = int(np.argmax(sup))
        n2 = _pooled_normal(local, np.where(labels == k, 0, -1), 1)
        if n2 is not None:
            best_n = n2 if n2 @ best_n >= 0 else -n2
            s = local @ best_n
            offs, sup = _find_layers(s, threshold, max_layers, need)
            labels = _label(s, offs, threshold)
    best = LayerFit(best_n.copy(), offs + float(best_n @ origin), sup, labels, best_score)
    return best


def layer_plane(points: PointsF64, layers: LayerFit, threshold: float) -> PlaneFit:
    """The best-supported layer of ``layers`` as a :class:`PlaneFit` over ``points`` (N, 3).

    Its inliers are the points on *any* layer (the model's inliers), ``rms`` their distance to
    their own layer; ``success`` is False when those points are collinear.
    """
    n_pts = len(points)
    k = int(np.argmax(layers.support))
    normal = np.asarray(layers.normal, dtype=np.float64).copy()
    mask = layers.labels >= 0
    s = points @ normal
    resid = s[mask] - layers.offsets[layers.labels[mask]]
    q = points[mask][:: max(1, int(np.count_nonzero(mask)) // 1024)]  # the spread, from ~1k
    q = q - q.mean(axis=0) if len(q) else q
    ev = np.linalg.eigvalsh(q.T @ q) if len(q) >= 3 else np.zeros(3)
    ok = bool(len(q) >= 3 and ev[1] > 1e-12 * max(float(ev[2]), 1e-300) and ev[1] > 1e-18)
    mask.setflags(write=False)
    normal.setflags(write=False)
    return PlaneFit(
        normal,
        -float(layers.offsets[k]),
        mask,
        float(np.count_nonzero(mask)) / max(n_pts, 1),
        float(np.sqrt(np.mean(resid**2))) if len(resid) else float("nan"),
        n_pts,
        0,
        0,
        ok,
        "" if ok else "inlier points are collinear: no unique plane",
    )


def normal_sigma_deg(inliers: PointsF64, normal: Vec3, rms: float) -> float:
    """Predicted standard error (degrees) of a least-squares normal.

    For ``inliers`` (N, 3) with residual ``rms`` metres: ``rms / sqrt(n · λ)`` with λ the smallest in-plane variance
    (tilt about the plane's long axis is the worst determined), times a calibration factor
    measured on the plate generator. NaN for fewer than 3 points.
    """
    if len(inliers) < 3 or not np.isfinite(rms):
        return float("nan")
    sub = inliers[:: max(1, len(inliers) // 1024)]
    q = sub - sub.mean(axis=0)
    q = q - np.outer(q @ normal, normal)  # in-plane
    lam = float(np.linalg.eigvalsh(q.T @ q / len(q))[1])  # [0] ~ 0 (the normal direction)
    if lam <= 0:
        return float("inf")
    return float(_SIGMA_CALIBRATION * np.degrees(rms / np.sqrt(len(inliers) * lam)))
