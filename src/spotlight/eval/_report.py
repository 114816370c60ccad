"""Table II and the pipeline-evaluation figure from experiment results."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from spotlight.eval._experiments import EXPERIMENTS, PAPER_SUCCESS_RATES, ExperimentResult
from spotlight.pipeline import Stage

__all__ = ["format_table", "save_figure"]


def format_table(results: Sequence[ExperimentResult]) -> str:
    """A text table shaped like the paper's Table II, with the paper's figure beside ours."""
    head = f"{'exp':8} {'r [m]':>5} {'α [°]':>6} {'views':>5} {'NBB':>4} {'SR':>6} {'CI95 (normal)':>15} {'CI95 (Wilson)':>15} {'paper':>6}  failures (det/ref/aff/int)"
    lines = [head, "-" * len(head)]
    for r in results:
        spec = EXPERIMENTS[r.name]
        lo, hi = r.ci95
        wlo, whi = r.wilson95
        f = r.failures
        paper = PAPER_SUCCESS_RATES.get(r.name)
        lines.append(
            f"{r.name:8} {spec.radius:5.1f} {'±' + format(spec.max_angle_deg, 'g') if spec.max_angle_deg else '0':>6} "
            f"{spec.viewpoints:5d} {'yes' if not spec.refine_boxes else 'no':>4} {r.success_rate:6.1%} "
            f"{f'[{lo:.0%}, {hi:.0%}]':>15} {f'[{wlo:.0%}, {whi:.0%}]':>15} {f'{paper:.0%}' if paper else '-':>6}  "
            f"{f[Stage.DETECTION.value]}/{f[Stage.REFINEMENT.value]}/{f[Stage.AFFORDANCE.value]}/{f[Stage.INTERACTION.value]}"
            f"  (n={r.n})"
        )
    return "\n".join(lines)


def save_figure(results: Sequence[ExperimentResult], path: str | Path) -> Path:
    """Stacked bars of success and failure shares per experiment, like the paper's Fig. 6."""
    from spotlight.viz._mpl import pyplot

    plt = pyplot()
    names = [r.name for r in results]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    bottom = [0.0] * len(results)
    parts = [("success", "#4c9f70", [r.success_rate for r in results])]
    colours = {
        "detection": "#d1495b",
        "refinement": "#edae49",
        "affordance": "#00798c",
        "interaction": "#7b6d8d",
    }
    for stage, colour in colours.items():
        parts.append(
            (f"{stage} failure", colour, [r.failures[stage] / r.n if r.n else 0.0 for r in results])
        )
    for label, colour, values in parts:
        ax.bar(names, values, bottom=bottom, color=colour, label=label)
        bottom = [b + v for b, v in zip(bottom, values, strict=True)]
    ax.set_ylim(0, 1)
    ax.set_ylabel("share of attempts")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8, frameon=False)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=150)
    plt.close(fig)
    return out
