"""Detection metrics: COCO mAP through faster-coco-eval, plus P/R at a confidence and at max-F1.

mAP50 and mAP50-95 come from ``faster_coco_eval.COCOeval_faster`` (a maintained drop-in for
pycocotools' ``COCOeval``, bbox mode, 101-point recall sampling, ``maxDets=100``, area
``w·h``); this module is only the adapter from the library's types to COCO dictionaries.
What COCOeval does not report is added here and named as such:

* ``precision`` / ``recall`` at a stated confidence ``conf`` (IoU 0.5),
* ``precision_max_f1`` / ``recall_max_f1`` at the confidence that maximises F1 (IoU 0.5),
* a precision-recall curve per class at IoU 0.5 (:class:`PRCurve`).

The matching for P/R and the curves is COCO's greedy rule: per image and class, detections in
descending score order (stable for ties) each take the unmatched ground-truth box of highest
IoU ≥ 0.5.
"""

from __future__ import annotations

import logging
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spotlight._deps import require
from spotlight._typing import FloatArray
from spotlight.errors import InvalidInputError
from spotlight.types import BBox, Detection

__all__ = [
    "DetectionMetrics",
    "evaluate_detections",
]

logger = logging.getLogger(__name__)

GroundTruth = Mapping[Any, Sequence[tuple[int, BBox]]]
Predictions = Mapping[Any, Sequence[Detection]]


@dataclass(frozen=True)
class PRCurve:
    """Precision and recall at IoU 0.5 after each detection, sorted by descending score.

    Attributes:
        confidence: (N,) detection scores, descending.
        precision: (N,) cumulative precision after the first ``k+1`` detections.
        recall: (N,) cumulative recall after the first ``k+1`` detections.
        n_gt: Number of ground-truth boxes.
    """

    confidence: FloatArray
    precision: FloatArray
    recall: FloatArray
    n_gt: int

    def at_confidence(self, conf: float) -> tuple[float, float]:
        """(precision, recall) counting only detections with score ≥ ``conf``."""
        k = int(np.count_nonzero(self.confidence >= conf))
        if k == 0:
            return 0.0, 0.0
        return float(self.precision[k - 1]), float(self.recall[k - 1])

    def max_f1(self) -> tuple[float, float, float, float]:
        """(f1, precision, recall, confidence) at the detection that maximises F1.

        Only cut points at the end of a run of tied scores count (a confidence threshold cannot
        split ties). All zeros when there are no detections.
        """
        if self.confidence.size == 0:
            return 0.0, 0.0, 0.0, 0.0
        last_of_tie = np.ones(self.confidence.size, dtype=bool)
        last_of_tie[:-1] = self.confidence[:-1] != self.confidence[1:]
        p, r = self.precision[last_of_tie], self.recall[last_of_tie]
        f1 = np.where(p + r > 0, 2 * p * r / np.maximum(p + r, 1e-12), 0.0)
        i = int(np.argmax(f1))
        return float(f1[i]), float(p[i]), float(r[i]), float(self.confidence[last_of_tie][i])


@dataclass(frozen=True)
class ClassMetrics:
    """Metrics of one class (only classes with at least one ground-truth box get one)."""

    class_id: int
    name: str
    n_gt: int
    n_pred: int
    ap50: float
    ap50_95: float
    precision: float
    recall: float
    precision_max_f1: float
    recall_max_f1: float
    conf_max_f1: float


@dataclass(frozen=True)
class DetectionMetrics:
    """Detection quality over a dataset.

    Attributes:
        map50: COCO mAP at IoU 0.5 (faster-coco-eval), mean over classes that have ground truth.
        map50_95: COCO mAP averaged over IoU 0.50:0.05:0.95.
        precision: Precision at IoU 0.5 of detections with score ≥ ``conf`` (all classes pooled).
        recall: Recall at IoU 0.5 of detections with score ≥ ``conf`` (all classes pooled).
        conf: The stated confidence of ``precision``/``recall``.
        precision_max_f1: Precision at the pooled confidence that maximises F1.
        recall_max_f1: Recall at that confidence.
        f1_max: That maximum F1.
        conf_max_f1: That confidence.
        per_class: class id → :class:`ClassMetrics` (classes with ground truth).
        curves: class id → :class:`PRCurve` at IoU 0.5; key ``-1`` pools all classes.
        n_images: Number of images evaluated.
        n_gt: Number of ground-truth boxes.
        n_pred: Number of predictions.
    """

    map50: float
    map50_95: float
    precision: float
    recall: float
    conf: float
    precision_max_f1: float
    recall_max_f1: float
    f1_max: float
    conf_max_f1: float
    per_class: dict[int, ClassMetrics] = field(default_factory=dict)
    curves: dict[int, PRCurve] = field(default_factory=dict, repr=False)
    n_images: int = 0
    n_gt: int = 0
    n_pred: int = 0

    def as_dict(self) -> dict[str, object]:
        """Scalar fields and per-class rows as plain JSON-able values (no curves)."""
        out: dict[str, object] = {
            k: getattr(self, k)
            for k in (
                "map50",
                "map50_95",
                "precision",
                "recall",
                "conf",
                "precision_max_f1",
                "recall_max_f1",
                "f1_max",
                "conf_max_f1",
                "n_images",
                "n_gt",
                "n_pred",
            )
        }
        out["per_class"] = {
            str(c): {k: getattr(m, k) for k in m.__dataclass_fields__}
            for c, m in self.per_class.items()
        }
        return out


def box_overlaps(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(N, M) intersection areas of xyxy boxes ``a`` (N, 4) and ``b`` (M, 4), and their areas."""
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    wh = np.clip(rb - lt, 0.0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    return wh[..., 0] * wh[..., 1], area_a, area_b


def _iou_matrix(a: FloatArray, b: FloatArray) -> FloatArray:
    """(N, M) IoU of xyxy boxes ``a`` (N, 4) and ``b`` (M, 4)."""
    inter, area_a, area_b = box_overlaps(a, b)
    union = area_a[:, None] + area_b[None, :] - inter
    out: FloatArray = inter / np.maximum(union, 1e-12)
    return out


def _match_image(gt: FloatArray, det: FloatArray, iou_thr: float) -> np.ndarray:
    """TP flags of ``det`` (already in descending-score order) against ``gt`` by COCO's greedy rule."""
    tp = np.zeros(det.shape[0], dtype=bool)
    if gt.shape[0] == 0 or det.shape[0] == 0:
        return tp
    ious = _iou_matrix(det, gt)
    taken = np.zeros(gt.shape[0], dtype=bool)
    for d in range(det.shape[0]):
        cand = np.where(taken, -1.0, ious[d])
        g = int(np.argmax(cand))
        if cand[g] >= iou_thr:
            taken[g] = True
            tp[d] = True
    return tp


def _curve(scores: FloatArray, tp: np.ndarray, n_gt: int) -> PRCurve:
    order = np.argsort(-scores, kind="mergesort")
    s, t = scores[order], tp[order].astype(np.float64)
    ctp = np.cumsum(t)
    cfp = np.cumsum(1.0 - t)
    prec = ctp / np.maximum(ctp + cfp, 1e-12)
    rec = ctp / max(n_gt, 1)
    return PRCurve(confidence=s, precision=prec, recall=rec, n_gt=n_gt)


def _check_inputs(
    ground_truth: GroundTruth, predictions: Predictions
) -> tuple[list[Hashable], int]:
    if not isinstance(ground_truth, Mapping):
        raise InvalidInputError(
            "ground_truth: expected a mapping image id -> list of (class_id, BBox)",
            argument="ground_truth",
        )
    if not isinstance(predictions, Mapping):
        raise InvalidInputError(
            "predictions: expected a mapping image id -> list of Detection", argument="predictions"
        )
    ids = list(ground_truth)
    unknown = [k for k in predictions if k not in ground_truth]
    if unknown:
        raise InvalidInputError(
            f"predictions: image ids not in ground_truth: {unknown[:5]!r}"
            + (f" (+{len(unknown) - 5} more)" if len(unknown) > 5 else ""),
            argument="predictions",
        )
    n_gt = 0
    for k, boxes in ground_truth.items():
        for item in boxes:
            if (
                not isinstance(item, tuple)
                or len(item) != 2
                or not isinstance(item[1], BBox)
                or isinstance(item[0], bool)
                or not isinstance(item[0], (int, np.integer))
                or item[0] < 0
            ):
                raise InvalidInputError(
                    f"ground_truth: image {k!r}: expected (class_id >= 0, BBox) pairs, got {item!r}",
                    argument="ground_truth",
                )
            n_gt += 1
    for k, dets in predictions.items():
        for d in dets:
            if not isinstance(d, Detection):
                raise InvalidInputError(
                    f"predictions: image {k!r}: expected Detection, got {type(d).__name__}",
                    argument="predictions",
                )
    if n_gt == 0:
        raise InvalidInputError(
            "ground_truth: no ground-truth boxes at all; mAP is undefined", argument="ground_truth"
        )
    return ids, n_gt


def _coco_eval(
    ids: list[Hashable],
    ground_truth: GroundTruth,
    predictions: Predictions,
    class_ids: list[int],
) -> tuple[dict[int, float], dict[int, float]]:
    """Per-class AP50 and AP50-95 from faster-coco-eval (classes with GT only)."""
    fce = require("faster_coco_eval", extra="train")
    index = {k: i + 1 for i, k in enumerate(ids)}
    images = [{"id": index[k], "width": 1, "height": 1, "file_name": str(k)} for k in ids]
    anns: list[dict[str, Any]] = []
    for k in ids:
        for cls, b in ground_truth[k]:
            anns.append(
                {
                    "id": len(anns) + 1,
                    "image_id": index[k],
                    "category_id": int(cls) + 1,
                    "bbox": [b.x1, b.y1, b.width, b.height],
                    "area": b.width * b.height,
                    "iscrowd": 0,
                }
            )
    cats = [{"id": c + 1, "name": str(c)} for c in class_ids]
    gt = fce.COCO()
    gt.dataset = {"images": images, "annotations": anns, "categories": cats}
    gt.createIndex()
    res: list[dict[str, Any]] = []
    for k, dets in predictions.items():
        for d in dets:
            b = d.bbox
            res.append(
                {
                    "image_id": index[k],
                    "category_id": d.class_id + 1,
                    "bbox": [b.x1, b.y1, b.width, b.height],
                    "area": b.width * b.height,
                    "score": float(d.score),
                }
            )
    dt = gt.loadRes(res)
    ev = fce.COCOeval_faster(gt, dt, "bbox", print_function=logger.debug)
    ev.evaluate()
    ev.accumulate()
    # precision: [T, R, K, A, M]; area "all" = 0, maxDets 100 = last.
    prec = np.asarray(ev.eval["precision"])[:, :, :, 0, -1]
    cat_order = list(ev.params.catIds)
    ap50: dict[int, float] = {}
    ap: dict[int, float] = {}
    for j, cat in enumerate(cat_order):
        p = prec[:, :, j]
        if np.all(p < 0):
            continue  # no GT for this class: excluded, as COCO does
        p = np.where(p < 0, 0.0, p)
        ap50[cat - 1] = float(p[0].mean())
        ap[cat - 1] = float(p.mean())
    return ap50, ap


def evaluate_detections(
    ground_truth: GroundTruth,
    predictions: Predictions,
    *,
    conf: float = 0.25,
    names: Sequence[str] | None = None,
) -> DetectionMetrics:
    """Score predictions against ground truth, COCO-style, plus P/R at ``conf`` and at max-F1.

    Args:
        ground_truth: image id → list of ``(class_id, BBox)`` in full-image pixels. Every
            evaluated image must be a key, also those without boxes (empty list).
        predictions: image id → list of :class:`~spotlight.types.Detection`; a missing key
            means no detections on that image. Predictions should come from a low confidence
            threshold (e.g. 0.001) for a faithful mAP; COCO keeps the top 100 per image/class.
        conf: Confidence of the reported ``precision``/``recall``.
        names: Optional class names, indexed by class id.

    Returns:
        :class:`DetectionMetrics`. Classes without ground truth are excluded from the mean (as
        in COCO); a class with ground truth and no predictions has AP 0.

    Raises:
        InvalidInputError: If the inputs are malformed, a prediction names an image not in
            ``ground_truth``, or there is no ground-truth box at all.
        MissingDependencyError: If faster-coco-eval is not installed (extra ``train``).
    """
    if isinstance(conf, bool) or not isinstance(conf, (int, float)) or not 0.0 <= conf <= 1.0:
        raise InvalidInputError(f"conf: must be a number in [0, 1], got {conf!r}", argument="conf")
    ids, n_gt = _check_inputs(ground_truth, predictions)
    gt_classes = sorted({int(c) for boxes in ground_truth.values() for c, _ in boxes})
    pred_classes = sorted({d.class_id for dets in predictions.values() for d in dets})
    class_ids = sorted(set(gt_classes) | set(pred_classes))
    ap50, ap = _coco_eval(ids, ground_truth, predictions, class_ids)

    # IoU-0.5 TP flags per class for P/R and curves (COCO greedy rule, maxDets 100).
    scores: dict[int, list[float]] = {c: [] for c in class_ids}
    tps: dict[int, list[bool]] = {c: [] for c in class_ids}
    gts: dict[int, int] = dict.fromkeys(class_ids, 0)
    for k in ids:
        g_all = ground_truth[k]
        d_all = predictions.get(k, [])
        for c in class_ids:
            g = np.array([b.xyxy() for cc, b in g_all if cc == c]).reshape(-1, 4)
            dets = [d for d in d_all if d.class_id == c]
            s = np.array([d.score for d in dets], dtype=np.float64)
            order = np.argsort(-s, kind="mergesort")[:100]
            dbox = np.array([dets[i].bbox.xyxy() for i in order]).reshape(-1, 4)
            tp = _match_image(g, dbox, 0.5)
            scores[c].extend(s[order].tolist())
            tps[c].extend(tp.tolist())
            gts[c] += g.shape[0]

    curves: dict[int, PRCurve] = {}
    per_class: dict[int, ClassMetrics] = {}
    for c in class_ids:
        cv = _curve(np.asarray(scores[c], dtype=np.float64), np.asarray(tps[c], bool), gts[c])
        curves[c] = cv
        if gts[c] == 0:
            continue
        p, r = cv.at_confidence(conf)
        _, pf, rf, cf = cv.max_f1()
        per_class[c] = ClassMetrics(
            class_id=c,
            name=names[c] if names is not None and c < len(names) else str(c),
            n_gt=gts[c],
            n_pred=len(scores[c]),
            ap50=ap50.get(c, 0.0),
            ap50_95=ap.get(c, 0.0),
            precision=p,
            recall=r,
            precision_max_f1=pf,
            recall_max_f1=rf,
            conf_max_f1=cf,
        )
    all_s = np.concatenate([np.asarray(scores[c], dtype=np.float64) for c in class_ids])
    all_t = np.concatenate([np.asarray(tps[c], dtype=bool) for c in class_ids])
    pooled = _curve(all_s, all_t, n_gt)
    curves[-1] = pooled
    p, r = pooled.at_confidence(conf)
    f1, pf, rf, cf = pooled.max_f1()
    m50 = float(np.mean([m.ap50 for m in per_class.values()]))
    m = float(np.mean([m.ap50_95 for m in per_class.values()]))
    return DetectionMetrics(
        map50=m50,
        map50_95=m,
        precision=p,
        recall=r,
        conf=float(conf),
        precision_max_f1=pf,
        recall_max_f1=rf,
        f1_max=f1,
        conf_max_f1=cf,
        per_class=per_class,
        curves=curves,
        n_images=len(ids),
        n_gt=n_gt,
        n_pred=int(all_s.size),
    )
