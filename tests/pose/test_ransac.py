from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from spotlight.errors import InvalidInputError
from spotlight.pose import fit_plane_ransac


def _plane_with_outliers(
    rng: np.random.Generator, n: int = 2000, outliers: float = 0.3, noise: float = 0.002
):
    normal = np.array([0.2, -0.4, 0.9])
    normal /= np.linalg.norm(normal)
    a = np.cross(normal, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    uv = rng.uniform(-0.5, 0.5, (n, 2))
    pts = 2.0 + uv[:, :1] * a + uv[:, 1:] * b + rng.normal(0, noise, (n, 1)) * normal
    k = int(outliers * n)
    pts[:k] = rng.uniform(1.0, 3.0, (k, 3))
    return pts, normal, k


@pytest.mark.parametrize("max_score_points", [None, 256], ids=["full-scoring", "preemptive"])
def test_recovers_plane_among_outliers(
    rng: np.random.Generator, max_score_points: int | None
) -> None:
    pts, normal, k = _plane_with_outliers(rng)
    fit = fit_plane_ransac(pts, threshold=0.01, rng=rng, max_score_points=max_score_points)
    assert fit.success, fit.reason
    assert np.degrees(np.arccos(abs(fit.normal @ normal))) < 1.0
    assert abs(np.linalg.norm(fit.normal) - 1) < 1e-12
    # most true inliers found, few outliers included
    assert fit.inlier_mask[k:].mean() > 0.98
    assert fit.inlier_mask[:k].mean() < 0.05
    assert 0.6 < fit.inlier_ratio < 0.75
    assert fit.rms < 0.004
    np.testing.assert_allclose(fit.distances(pts[k:]), 0.0, atol=0.01)


def test_deterministic_for_a_given_rng() -> None:
    pts, _, _ = _plane_with_outliers(np.random.default_rng(1))
    a = fit_plane_ransac(pts, rng=np.random.default_rng(7))
    b = fit_plane_ransac(pts, rng=np.random.default_rng(7))
    np.testing.assert_array_equal(a.normal, b.normal)
    np.testing.assert_array_equal(a.inlier_mask, b.inlier_mask)
    assert a.offset == b.offset
    c = fit_plane_ransac(pts, rng=3)
    d = fit_plane_ransac(pts, rng=3)
    np.testing.assert_array_equal(c.normal, d.normal)


def test_refit_beats_minimal_sample(rng: np.random.Generator) -> None:
    pts, normal, _ = _plane_with_outliers(rng, outliers=0.0, noise=0.003)
    raw = fit_plane_ransac(pts, rng=np.random.default_rng(0), iterations=20, refit=False)
    ref = fit_plane_ransac(pts, rng=np.random.default_rng(0), iterations=20, refit=True)
    assert abs(ref.normal @ normal) >= abs(raw.normal @ normal)
    assert np.degrees(np.arccos(min(1.0, abs(ref.normal @ normal)))) < 0.3


def test_confidence_stops_early(rng: np.random.Generator) -> None:
    pts, _, _ = _plane_with_outliers(rng, outliers=0.1)
    full = fit_plane_ransac(pts, rng=0, iterations=1000)
    early = fit_plane_ransac(pts, rng=0, iterations=1000, confidence=0.999)
    assert full.iterations == 1000
    assert early.iterations < 1000
    assert early.success
    assert abs(early.normal @ full.normal) > 0.9999


@pytest.mark.parametrize("sample_size", [3, 5, 10], ids=["s3", "s5", "s10"])
def test_sample_sizes(rng: np.random.Generator, sample_size: int) -> None:
    pts, normal, _ = _plane_with_outliers(rng, outliers=0.2)
    fit = fit_plane_ransac(pts, rng=rng, sample_size=sample_size, iterations=300)
    assert fit.success
    assert abs(fit.normal @ normal) > 0.9998


def test_non_finite_points_are_ignored_and_counted(rng: np.random.Generator) -> None:
    pts, normal, _ = _plane_with_outliers(rng, n=500, outliers=0.0)
    pts[:10, 0] = np.nan
    pts[10:15, 2] = np.inf
    fit = fit_plane_ransac(pts, rng=rng)
    assert fit.success
    assert fit.n_ignored == 15
    assert fit.n_points == 485
    assert not fit.inlier_mask[:15].any()
    assert np.all(np.isfinite(fit.normal))
    assert abs(fit.normal @ normal) > 0.999


def test_min_support_gives_reason(rng: np.random.Generator) -> None:
    pts = rng.uniform(0, 1, (300, 3))
    fit = fit_plane_ransac(pts, threshold=0.001, min_inlier_ratio=0.5, rng=rng)
    assert not fit.success
    assert "support" in fit.reason
    assert np.isnan(fit.normal).all()
    assert not fit.inlier_mask.any()


@pytest.mark.parametrize(
    ("points", "word"),
    [
        (np.zeros((0, 3)), "too few"),
        (np.zeros((2, 3)), "too few"),
        (np.ones((50, 3)), "identical"),
        (np.c_[np.linspace(0, 1, 40), 2 * np.linspace(0, 1, 40), np.full(40, 0.3)], "collinear"),
        (np.full((20, 3), np.nan), "too few"),
    ],
    ids=["empty", "two", "identical", "collinear", "all-nan"],
)
def test_degenerate_sets_fail_with_reason(points: np.ndarray, word: str) -> None:
    fit = fit_plane_ransac(points, rng=0)
    assert not fit.success
    assert word in fit.reason
    assert fit.inlier_mask.shape == (len(points),)


@pytest.mark.parametrize(
    ("kwargs", "arg"),
    [
        ({"threshold": 0.0}, "threshold"),
        ({"threshold": float("nan")}, "threshold"),
        ({"iterations": 0}, "iterations"),
        ({"sample_size": 2}, "sample_size"),
        ({"confidence": 1.0}, "confidence"),
        ({"min_inlier_ratio": 1.5}, "min_inlier_ratio"),
        ({"min_inliers": 2}, "min_inliers"),
    ],
    ids=lambda v: str(v),
)
def test_bad_parameters(kwargs: dict[str, float], arg: str) -> None:
    with pytest.raises(InvalidInputError) as err:
        fit_plane_ransac(np.zeros((10, 3)), **kwargs)  # type: ignore[arg-type]
    assert err.value.argument == arg


@pytest.mark.parametrize(
    "bad",
    [np.zeros((5, 2)), np.zeros(3), "abc", [[1, 2, 3], [4, 5]]],
    ids=["n2", "flat", "str", "ragged"],
)
def test_bad_shapes(bad: object) -> None:
    with pytest.raises(InvalidInputError) as err:
        fit_plane_ransac(bad)
    assert err.value.argument == "points"


_coords = st.one_of(
    st.floats(-10, 10, allow_nan=False),
    st.sampled_from([0.0, 1.0, np.nan, np.inf, -np.inf, 1e300, -1e300, 1e-300]),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    pts=arrays(np.float64, st.tuples(st.integers(0, 40), st.just(3)), elements=_coords),
    dup=st.integers(0, 3),
    sample_size=st.integers(3, 6),
    seed=st.integers(0, 2**16),
)
def test_never_crashes_or_hangs(pts: np.ndarray, dup: int, sample_size: int, seed: int) -> None:
    if dup and len(pts):
        pts = np.concatenate([pts] * (dup + 1))
    fit = fit_plane_ransac(pts, iterations=50, sample_size=sample_size, rng=seed)
    assert fit.inlier_mask.shape == (len(pts),)
    assert fit.n_points + fit.n_ignored == len(pts)
    finite = np.isfinite(pts).all(axis=1)
    assert not fit.inlier_mask[~finite].any()
    if fit.success:
        assert np.isfinite(fit.normal).all()
        assert abs(np.linalg.norm(fit.normal) - 1.0) < 1e-9
        assert fit.n_inliers >= 3
        assert 0.0 < fit.inlier_ratio <= 1.0
    else:
        assert fit.reason
        assert not fit.inlier_mask.any()
