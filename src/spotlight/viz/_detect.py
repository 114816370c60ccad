"""Detection figures: precision-recall curves and training history."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from spotlight.errors import InvalidInputError
from spotlight.viz._mpl import pyplot

if TYPE_CHECKING:  # importing spotlight.detect would pull in torch
    from spotlight.detect.metrics import DetectionMetrics

__all__ = ["plot_pr_curve", "plot_training_history"]


def plot_pr_curve(
    metrics: DetectionMetrics | Mapping[str, DetectionMetrics],
    *,
    per_class: bool = False,
    title: str | None = None,
) -> Any:
    """Precision-recall curves at IoU 0.5, with the max-F1 and stated-confidence points marked.

    Args:
        metrics: One :class:`~spotlight.detect.metrics.DetectionMetrics` or a mapping
            label → metrics (e.g. ``{"synthetic": m1, "real": m2}``) drawn in one axes.
        per_class: Draw one curve per class instead of the pooled curve.
        title: Axes title.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidInputError: If ``metrics`` is empty or of the wrong type.
    """
    runs: dict[str, DetectionMetrics] = (
        {"": metrics} if hasattr(metrics, "curves") else dict(metrics)  # type: ignore[dict-item]
    )
    if not runs or not all(hasattr(m, "curves") for m in runs.values()):
        raise InvalidInputError(
            "metrics: expected DetectionMetrics or a non-empty mapping of them", argument="metrics"
        )
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    for label, m in runs.items():
        keys = [c for c in m.per_class] if per_class else [-1]
        for c in keys:
            cv = m.curves.get(c)
            if cv is None or cv.recall.size == 0:
                continue
            name = label if c == -1 else f"{label} {m.per_class[c].name}".strip()
            ap = m.map50 if c == -1 else m.per_class[c].ap50
            ax.plot(cv.recall, cv.precision, lw=1.5, label=f"{name or 'all'} (AP50 {ap:.3f})")
        if not per_class:
            ax.plot(m.recall_max_f1, m.precision_max_f1, "o", ms=6, color="k")
            ax.annotate(
                f"max F1 {m.f1_max:.2f} @ {m.conf_max_f1:.2f}",
                (m.recall_max_f1, m.precision_max_f1),
                textcoords="offset points",
                xytext=(5, -12),
                fontsize=8,
            )
            ax.plot(m.recall, m.precision, "s", ms=5, mfc="none", color="k")
            ax.annotate(
                f"conf {m.conf:.2f}",
                (m.recall, m.precision),
                textcoords="offset points",
                xytext=(5, 4),
                fontsize=8,
            )
    ax.set_xlim(0, 1.02)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("recall (IoU 0.5)")
    ax.set_ylabel("precision")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig


def plot_training_history(history: Sequence[Mapping[str, Any]], *, title: str | None = None) -> Any:
    """Loss components and validation mAP per epoch (from ``TrainResult.history``/``history.json``).

    Raises:
        InvalidInputError: If ``history`` is empty.
    """
    if not history:
        raise InvalidInputError("history: no epochs", argument="history")
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.5))
    ep = [int(h["epoch"]) for h in history]
    for k in ("box", "cls", "dfl"):
        a1.plot(ep, [float(h[k]) for h in history], label=k)
    a1.set_xlabel("epoch")
    a1.set_ylabel("loss")
    a1.legend()
    val = [h for h in history if "map50" in h]
    if val:
        a2.plot([h["epoch"] for h in val], [h["map50"] for h in val], "o-", label="mAP50")
        a2.plot([h["epoch"] for h in val], [h["map50_95"] for h in val], "o-", label="mAP50-95")
        a2.set_ylim(0, 1)
        a2.legend()
    a2.set_xlabel("epoch")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
