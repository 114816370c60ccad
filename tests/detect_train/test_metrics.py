"""The COCO adapter on awkward cases; expected values computed by hand from the COCO rules."""

from __future__ import annotations

import numpy as np
import pytest

from spotlight.detect.metrics import evaluate_detections
from spotlight.errors import InvalidInputError
from spotlight.types import BBox, Detection

B = BBox(10, 10, 50, 50)
B2 = BBox(100, 100, 140, 160)


def D(b: BBox, s: float, c: int = 0) -> Detection:
    return Detection(b, s, c)


def test_perfect_detections_give_one() -> None:
    gt = {"a": [(0, B)], "b": [(0, B2)]}
    m = evaluate_detections(gt, {"a": [D(B, 0.9)], "b": [D(B2, 0.8)]})
    assert m.map50 == pytest.approx(1.0)
    assert m.map50_95 == pytest.approx(1.0)
    assert (m.precision, m.recall) == (1.0, 1.0)
    assert m.per_class[0].n_gt == 2


def test_empty_predictions() -> None:
    m = evaluate_detections({"a": [(0, B)]}, {})
    assert m.map50 == 0.0
    assert m.map50_95 == 0.0
    assert m.precision == 0.0
    assert m.recall == 0.0
    assert m.n_pred == 0
    assert m.f1_max == 0.0


def test_image_without_gt_false_positive_lowers_ap() -> None:
    # FP (0.9) on the GT-free image ranks first, then the TP (0.5): precision 0.5 at recall 1.
    gt = {"a": [(0, B)], "b": []}
    m = evaluate_detections(gt, {"a": [D(B, 0.5)], "b": [D(B, 0.9)]})
    assert m.map50 == pytest.approx(0.5)
    assert m.precision == pytest.approx(0.5)
    assert m.recall == pytest.approx(1.0)
    # at conf 0.6 only the FP is left
    m2 = evaluate_detections(gt, {"a": [D(B, 0.5)], "b": [D(B, 0.9)]}, conf=0.6)
    assert (m2.precision, m2.recall) == (0.0, 0.0)


def test_class_with_gt_but_no_predictions_counts_zero() -> None:
    gt = {"a": [(0, B), (1, B2)]}
    m = evaluate_detections(gt, {"a": [D(B, 0.9, 0)]})
    assert m.per_class[0].ap50 == pytest.approx(1.0)
    assert m.per_class[1].ap50 == 0.0
    assert m.map50 == pytest.approx(0.5)


def test_class_without_gt_is_excluded_from_the_mean() -> None:
    gt = {"a": [(0, B)]}
    m = evaluate_detections(gt, {"a": [D(B, 0.9, 0), D(B2, 0.8, 3)]})
    assert set(m.per_class) == {0}
    assert m.map50 == pytest.approx(1.0)
    assert m.precision == pytest.approx(0.5)  # the class-3 box is a pooled false positive


def test_duplicate_detections_on_one_gt() -> None:
    gt = {"a": [(0, B)]}
    dup = BBox(11, 11, 50, 50)
    m = evaluate_detections(gt, {"a": [D(B, 0.9), D(dup, 0.8)]})
    assert m.map50 == pytest.approx(1.0)  # the duplicate comes after recall 1
    assert m.precision == pytest.approx(0.5)
    assert m.precision_max_f1 == pytest.approx(1.0)
    assert m.conf_max_f1 == pytest.approx(0.9)


def test_tied_scores_are_not_split_by_max_f1() -> None:
    gt = {"a": [(0, B)], "b": []}
    m = evaluate_detections(gt, {"a": [D(B, 0.5)], "b": [D(B, 0.5)]})
    # a threshold cannot keep one of two tied detections: P = 0.5 at max-F1
    assert m.precision_max_f1 == pytest.approx(0.5)
    assert m.recall_max_f1 == pytest.approx(1.0)
    assert 0.0 < m.map50 <= 1.0


def test_boxes_partly_outside_the_image_are_scored_as_given() -> None:
    out = BBox(-20, -20, 30, 30)
    gt = {"a": [(0, out)]}
    m = evaluate_detections(gt, {"a": [D(out, 0.9)]})
    assert m.map50 == pytest.approx(1.0)
    shifted = BBox(-10, -10, 40, 40)  # IoU 900/4100... below 0.5 → miss
    iou = out.iou(shifted)
    m2 = evaluate_detections(gt, {"a": [D(shifted, 0.9)]})
    assert (m2.map50 > 0) == (iou >= 0.5)


def test_iou_between_thresholds_gives_partial_map50_95() -> None:
    # IoU 0.8 → matched at thresholds 0.50 … 0.80 (7 of 10).
    gt = {"a": [(0, BBox(0, 0, 100, 100))]}
    m = evaluate_detections(gt, {"a": [D(BBox(0, 0, 100, 80), 0.9)]})
    assert m.map50 == pytest.approx(1.0)
    assert m.map50_95 == pytest.approx(0.7)


def test_curve_is_monotone_in_recall() -> None:
    rng = np.random.default_rng(0)
    gt = {i: [(0, BBox(10 * i, 0, 10 * i + 8, 8))] for i in range(10)}
    preds = {
        i: [D(BBox(10 * i + rng.uniform(-3, 3), 0, 10 * i + 8, 8), float(rng.uniform(0.01, 1)))]
        for i in range(10)
    }
    m = evaluate_detections(gt, preds)
    c = m.curves[-1]
    assert np.all(np.diff(c.recall) >= 0)
    assert np.all(np.diff(c.confidence) <= 0)
    assert 0 <= m.map50 <= 1


@pytest.mark.parametrize(
    ("gt", "preds", "arg"),
    [
        ({"a": [(0, B)]}, {"zzz": []}, "predictions"),
        ({"a": []}, {}, "ground_truth"),
        ({"a": [(-1, B)]}, {}, "ground_truth"),
        ({"a": [("x", B)]}, {}, "ground_truth"),
        ({"a": [(0, B)]}, {"a": ["not a detection"]}, "predictions"),
        ([], {}, "ground_truth"),
    ],
    ids=["unknown-image", "no-gt", "negative-class", "str-class", "bad-pred", "not-mapping"],
)
def test_bad_input(gt: object, preds: object, arg: str) -> None:
    with pytest.raises(InvalidInputError) as ei:
        evaluate_detections(gt, preds)  # type: ignore[arg-type]
    assert ei.value.argument == arg


def test_bad_conf() -> None:
    with pytest.raises(InvalidInputError) as err:
        evaluate_detections({"a": [(0, B)]}, {}, conf=1.5)
    assert err.value.argument == "conf"


def test_pr_curve_figure() -> None:
    pytest.importorskip("matplotlib")
    from spotlight.viz import plot_pr_curve

    gt = {"a": [(0, B)], "b": [(0, B2)]}
    m = evaluate_detections(gt, {"a": [D(B, 0.9)], "b": [D(B, 0.7)]})
    fig = plot_pr_curve({"test": m})
    ax = fig.axes[0]
    assert ax.get_xlabel().startswith("recall")
    assert any("AP50 0.50" in t.get_text() for t in ax.get_legend().get_texts())
    with pytest.raises(InvalidInputError):
        plot_pr_curve({})
