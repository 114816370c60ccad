from __future__ import annotations

import numpy as np
import pytest

from spotlight.errors import InvalidInputError, PoseError, PoseFailure
from spotlight.pose import average_poses, estimate_pose
from spotlight.pose._average import quality_weight
from spotlight.types import ElementPose

TRUTH = ElementPose(np.array([1.0, 0.5, 1.1]), np.array([-1.0, 0.0, 0.0]))


def _tilted(deg: float, axis: int = 2, shift: float = 0.0) -> ElementPose:
    a = np.radians(deg)
    n = (
        np.array([-np.cos(a), np.sin(a), 0.0])
        if axis == 2
        else np.array([-np.cos(a), 0.0, np.sin(a)])
    )
    return ElementPose(TRUTH.center + np.array([0.0, shift, 0.0]), n)


def test_mean_is_the_papers_formula() -> None:
    poses = [_tilted(4), _tilted(-2, shift=0.01), _tilted(1, axis=1)]
    got = average_poses(poses, method="mean")
    c = np.mean([p.center for p in poses], axis=0)
    n = np.mean([p.normal for p in poses], axis=0)
    np.testing.assert_allclose(got.center, c)
    np.testing.assert_allclose(got.normal, n / np.linalg.norm(n))


def test_single_pose_is_returned() -> None:
    for method in ("mean", "robust"):
        assert average_poses([TRUTH], method=method) == TRUTH  # type: ignore[arg-type]


def test_robust_rejects_an_outlier_view() -> None:
    poses = [_tilted(0.5), _tilted(-0.5), _tilted(0.2, axis=1), _tilted(25.0, shift=0.03)]
    mean = average_poses(poses, method="mean")
    robust = average_poses(poses, method="robust")
    assert np.degrees(robust.angle_to(TRUTH)) < 0.5
    assert np.degrees(mean.angle_to(TRUTH)) > 5
    assert robust.distance_to(TRUTH) < 1e-9
    assert mean.distance_to(TRUTH) > 0.005


def test_robust_equals_mean_when_views_agree() -> None:
    poses = [_tilted(0.5), _tilted(-0.5), _tilted(0.3, axis=1)]
    a = average_poses(poses, method="mean")
    b = average_poses(poses, method="robust")
    np.testing.assert_allclose(a.center, b.center)
    np.testing.assert_allclose(a.normal, b.normal)


def test_two_views_trust_the_better_weight() -> None:
    poses = [_tilted(20.0), _tilted(0.0)]
    assert average_poses(poses, method="robust", weights=[0.2, 0.9]) == poses[1]
    # equal weights: nothing to choose by, the mean
    eq = average_poses(poses, method="robust")
    assert np.degrees(eq.angle_to(TRUTH)) == pytest.approx(10.0, abs=1e-6)


def test_estimates_carry_their_quality_weights(make_wall, rng: np.random.Generator) -> None:
    good = estimate_pose(*make_wall(noise=0.001, rng=rng)[:2])
    poor_frame, poor_box, _ = make_wall(noise=0.001, dropout=0.7, rng=rng)
    poor = estimate_pose(poor_frame, poor_box)
    assert quality_weight(good.quality) > quality_weight(poor.quality)
    fused = average_poses([good, poor], method="robust")
    assert isinstance(fused, ElementPose)


def test_errors() -> None:
    with pytest.raises(PoseError) as failed:
        average_poses([])
    assert failed.value.failure is PoseFailure.NO_POSES
    with pytest.raises(PoseError) as failed:
        average_poses([TRUTH, ElementPose(TRUTH.center, -TRUTH.normal)])
    assert failed.value.failure is PoseFailure.DEGENERATE
    with pytest.raises(InvalidInputError) as err:
        average_poses([TRUTH], method="median")  # type: ignore[arg-type]
    assert err.value.argument == "method"
    with pytest.raises(InvalidInputError) as err:
        average_poses([TRUTH, TRUTH], method="robust", weights=[1.0])
    assert err.value.argument == "weights"
    with pytest.raises(InvalidInputError) as err:
        average_poses([TRUTH, TRUTH], method="robust", weights=[1.0, -1.0])
    assert err.value.argument == "weights"
    with pytest.raises(InvalidInputError) as err:
        average_poses([TRUTH.center])  # type: ignore[list-item]
    assert err.value.argument == "poses"


def test_reference_pose_makes_two_views_robust() -> None:
    good = _tilted(0.3)
    bad = _tilted(0.2, shift=0.03)  # a bad box: the centre is 3 cm off, the normal fine
    coarse = _tilted(1.0, shift=0.004)
    plain = average_poses([good, bad], method="robust")
    assert plain.distance_to(TRUTH) == pytest.approx(0.015, abs=1e-6)  # no way to tell: the mean
    fused = average_poses([good, bad], method="robust", reference=coarse)
    assert fused == good
    # the reference votes but is not averaged in
    three = average_poses([good, _tilted(-0.3)], method="robust", reference=coarse)
    np.testing.assert_allclose(three.center, TRUTH.center)
    with pytest.raises(InvalidInputError) as err:
        average_poses([good, bad], method="robust", reference=TRUTH.center)  # type: ignore[arg-type]
    assert err.value.argument == "reference"
