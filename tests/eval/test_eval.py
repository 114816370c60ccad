from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from spotlight import sim
from spotlight.errors import InvalidInputError
from spotlight.eval import EXPERIMENTS, ExperimentResult, robot_placement, run_experiment
from spotlight.eval._experiments import PAPER_SUCCESS_RATES, AttemptRecord
from spotlight.eval._noise import BoxNoise
from spotlight.eval._report import format_table, save_figure
from spotlight.eval._stats import normal_interval, wilson_interval
from spotlight.types import BBox, Detection


def test_intervals_match_hand_computed_values() -> None:
    # the paper's CF: 84 % of 90 → p ± 1.96·sqrt(p(1-p)/n)
    lo, hi = normal_interval(76, 90)
    p = 76 / 90
    half = 1.959963984540054 * math.sqrt(p * (1 - p) / 90)
    assert (lo, hi) == pytest.approx((p - half, p + half))
    wlo, whi = wilson_interval(76, 90)
    assert wlo == pytest.approx(0.7557, abs=1e-3)  # by hand: centre 0.8303, half 0.0747
    assert whi == pytest.approx(0.9050, abs=1e-3)
    assert normal_interval(90, 90) == (1.0, 1.0)  # the Wald interval collapses at the edges ...
    assert wilson_interval(90, 90)[0] < 1.0  # ... Wilson's does not
    with pytest.raises(InvalidInputError, match="successes"):
        wilson_interval(5, 0)
    with pytest.raises(InvalidInputError, match="successes"):
        normal_interval(6, 5)


def _record(model: str, success: bool, failure: str | None) -> AttemptRecord:
    return AttemptRecord(
        "CF", model, model, 0, 1.5, 0.0, success, failure, failure, "", None, None, None
    )


def test_result_summary_and_table(tmp_path: Path) -> None:
    result = ExperimentResult(
        "CF",
        [
            _record("a", True, None),
            _record("a", False, "refinement"),
            _record("b", True, None),
            _record("b", False, "affordance"),
        ],
    )
    assert result.success_rate == 0.5
    assert result.failures == {"detection": 0, "refinement": 1, "affordance": 1, "interaction": 0}
    assert result.per_switch() == {"a": 0.5, "b": 0.5}
    summary = result.summary()
    assert summary["paper_success_rate"] == PAPER_SUCCESS_RATES["CF"]
    assert len(summary["attempts"]) == 4
    table = format_table([result])
    assert "CF" in table
    assert "50.0%" in table
    assert "84%" in table
    out = save_figure([result], tmp_path / "bars.png")
    assert out.stat().st_size > 1000


def test_experiments_are_the_papers_six() -> None:
    assert list(EXPERIMENTS) == ["CF", "CA", "FA", "CF-NBB", "CF-2R", "CF-1R"]
    assert EXPERIMENTS["FA"].radius > EXPERIMENTS["CF"].radius
    assert not EXPERIMENTS["CF-NBB"].refine_boxes
    assert EXPERIMENTS["CF-1R"].viewpoints == 1
    assert EXPERIMENTS["CF-2R"].viewpoints == 2
    # Table II varies only start, views and box optimisation: every row keeps the 5 tries
    assert {s.max_tries for s in EXPERIMENTS.values()} == {5}


def test_robot_placement_is_polar_around_the_rig() -> None:
    world = sim.make_world("test_rig", seed=0)
    base0, T0 = robot_placement(world, 1.5, 0.0)
    base1, _ = robot_placement(world, 1.5, math.radians(20))
    switches = [e for e in world.elements if e.kind == "switch"]
    centre = np.mean([e.pose.center for e in switches], axis=0)
    for base in (base0, base1):
        assert math.hypot(base.x - centre[0], base.y - centre[1]) == pytest.approx(1.5)
    assert math.degrees(abs(math.atan2(base1.y - centre[1], base1.x - centre[0]))) == pytest.approx(
        20, abs=1e-6
    )
    # the camera looks at the rig
    d = centre - T0.translation
    assert T0.rotation[:, 2] @ d / (d @ d) ** 0.5 == pytest.approx(1.0)


def test_run_experiment_rejects_bad_arguments() -> None:
    with pytest.raises(InvalidInputError, match="unknown experiment"):
        run_experiment("XX")
    with pytest.raises(InvalidInputError, match="trials"):
        run_experiment("CF", trials=0)
    with pytest.raises(InvalidInputError, match="trials: must be a positive integer"):
        run_experiment("CF", trials=2.5)  # not silently truncated to 2
    with pytest.raises(InvalidInputError, match="box_noise"):
        run_experiment("CF", box_noise=-0.1)


class _FixedDetector:
    def __init__(self, boxes: list[BBox]) -> None:
        self.boxes = boxes
        self.kwargs: dict[str, object] = {}

    def detect(self, rgb: object, **kwargs: object) -> list[Detection]:
        self.kwargs = kwargs
        return [Detection(b, 0.9, 0, "switch") for b in self.boxes]


def test_box_noise_moves_edges_by_sigma_times_size_and_keeps_boxes_valid() -> None:
    box = BBox(100.0, 200.0, 140.0, 260.0)  # 40 x 60 px
    inner = _FixedDetector([box] * 2000)
    noisy = BoxNoise(inner, 0.1, np.random.default_rng(0))
    rgb = np.zeros((480, 640, 3), np.uint8)
    out = noisy.detect(rgb, conf=0.3)
    assert inner.kwargs == {"conf": 0.3}  # keyword arguments reach the wrapped detector
    assert [(d.score, d.class_id, d.label) for d in out[:1]] == [(0.9, 0, "switch")]
    e = np.array(
        [[d.bbox.x1 - 100, d.bbox.y1 - 200, d.bbox.x2 - 140, d.bbox.y2 - 260] for d in out]
    )
    np.testing.assert_allclose(e.std(axis=0), [4.0, 6.0, 4.0, 6.0], rtol=0.1)
    np.testing.assert_allclose(e.mean(axis=0), 0.0, atol=0.5)
    # no noise: the boxes come back unchanged; huge noise: boxes stay valid and inside the image
    assert BoxNoise(inner, 0.0, np.random.default_rng(0)).detect(rgb)[0].bbox == box
    for d in BoxNoise(inner, 3.0, np.random.default_rng(1)).detect(rgb):
        assert 0 <= d.bbox.x1 < d.bbox.x2 <= 640 and 0 <= d.bbox.y1 < d.bbox.y2 <= 480
    with pytest.raises(InvalidInputError, match="sigma"):
        BoxNoise(inner, -1.0, np.random.default_rng(0))


@pytest.mark.slow
def test_same_result_for_any_worker_count() -> None:
    one = run_experiment("CA", trials=1, switches=[0, 3], workers=1, progress=False)
    two = run_experiment("CA", trials=1, switches=[0, 3], workers=2, progress=False)
    strip = [
        (a.element_id, a.angle_deg, a.success, a.failure, a.center_error) for a in one.attempts
    ]
    assert strip == [
        (a.element_id, a.angle_deg, a.success, a.failure, a.center_error) for a in two.attempts
    ]
    assert one.n == 2


@pytest.mark.slow
def test_box_noise_changes_the_boxes_not_the_placements() -> None:
    clean = run_experiment("CA", trials=1, switches=[0], progress=False)
    noisy = run_experiment("CA", trials=1, switches=[0], box_noise=0.3, progress=False)
    (a,), (b,) = clean.attempts, noisy.attempts
    assert a.angle_deg == b.angle_deg  # the attempt's own random draws are unchanged
    assert a.center_error != b.center_error  # the boxes, hence the poses, differ
