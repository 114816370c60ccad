"""Scene-graph figures: a top-down map with learned edges in red, and the exploration timeline."""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from spotlight.viz._mpl import pyplot

if TYPE_CHECKING:
    from spotlight.explore import WiringReport
    from spotlight.scene_graph import SceneGraph

__all__ = ["plot_exploration_timeline", "plot_scene_graph"]

_STYLE = {
    "object": {"color": "0.55", "marker": "s", "size": 30},
    "lamp": {"color": "gold", "marker": "o", "size": 90},
    "switch": {"color": "tab:blue", "marker": "^", "size": 60},
    "door": {"color": "tab:brown", "marker": "D", "size": 40},
    "drawer": {"color": "tab:olive", "marker": "P", "size": 40},
}


def plot_scene_graph(
    graph: SceneGraph,
    *,
    truth: Iterable[tuple[str, str]] | None = None,
    ax: Any = None,
    labels: bool = True,
    boxes: bool = True,
) -> Any:
    """Draw a scene graph from above (world x/y): objects, switches, lamps, learned edges in red.

    Lamps that are on are drawn filled, off hollow, unknown hatched grey. With ``truth`` (the
    hidden wiring), missed edges are drawn dashed grey and wrong ones red dotted.

    Args:
        graph: The scene graph.
        truth: Optional true ``(switch_id, lamp_id)`` pairs.
        ax: A matplotlib Axes to draw into (default: a new figure).
        labels: Write node ids.
        boxes: Draw the oriented boxes' footprints.

    Returns:
        The matplotlib Figure.
    """
    plt = pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 6))
    else:
        fig = ax.figure
    for n in graph:
        if boxes and n.box is not None and n.kind.value in ("object", "door"):
            c = n.box.corners()
            bottom = c[c[:, 2] <= np.median(c[:, 2])][:4, :2]
            centre = bottom.mean(axis=0)
            order = np.argsort(np.arctan2(bottom[:, 1] - centre[1], bottom[:, 0] - centre[0]))
            poly = bottom[order]
            ax.fill(poly[:, 0], poly[:, 1], color="0.85", alpha=0.6, zorder=1, lw=0)
    for kind, style in _STYLE.items():
        nodes = [n for n in graph if n.kind.value == kind]
        if not nodes:
            continue
        xy = np.stack([n.position[:2] for n in nodes])
        if kind == "lamp":
            face = [
                "gold" if n.state == "on" else "white" if n.state == "off" else "0.8" for n in nodes
            ]
            ax.scatter(
                xy[:, 0],
                xy[:, 1],
                s=style["size"],
                marker=style["marker"],
                c=face,
                edgecolors="darkgoldenrod",
                linewidths=1.5,
                zorder=3,
                label="lamp",
            )
        else:
            ax.scatter(
                xy[:, 0],
                xy[:, 1],
                s=style["size"],
                marker=style["marker"],
                c=style["color"],
                zorder=3,
                label=kind,
            )
        if labels:
            for n, p in zip(nodes, xy, strict=True):
                ax.annotate(
                    n.id, p, fontsize=6, xytext=(3, 3), textcoords="offset points", zorder=4
                )
    learned = graph.wiring()
    true_set = set(truth) if truth is not None else None
    for s, lamp in sorted(learned):
        a, b = graph.node(s).position[:2], graph.node(lamp).position[:2]
        wrong = true_set is not None and (s, lamp) not in true_set
        ax.plot([a[0], b[0]], [a[1], b[1]], color="red", lw=2, ls=":" if wrong else "-", zorder=2)
    if true_set is not None:
        for s, lamp in sorted(true_set - learned):
            if s in graph and lamp in graph:
                a, b = graph.node(s).position[:2], graph.node(lamp).position[:2]
                ax.plot([a[0], b[0]], [a[1], b[1]], color="0.4", lw=1, ls="--", zorder=2)
    ax.plot([], [], color="red", lw=2, label="learned 'controls'")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best", fontsize=7)
    ax.set_title(f"scene graph: {len(graph)} nodes, {len(learned)} learned edges")
    return fig


def plot_exploration_timeline(report: WiringReport, *, ax: Any = None) -> Any:
    """Draw an exploration as a timeline: one row per lamp, one column per interaction.

    Each cell is a verdict (green = off→on, red = on→off, light grey = no change, orange =
    uncertain); failed interactions are marked with a black x on the switch row at the top.

    Args:
        report: What :func:`spotlight.explore.discover_wiring` returned.
        ax: A matplotlib Axes (default: a new figure).

    Returns:
        The matplotlib Figure.
    """
    plt = pyplot()
    lamps = sorted({v.lamp_id for v in report.verdicts} | set(report.lamp_states))
    ops = list(report.interactions)
    if ax is None:
        fig, ax = plt.subplots(figsize=(max(6, 0.18 * len(ops) + 2), 0.35 * len(lamps) + 1.8))
    else:
        fig = ax.figure
    col = {r.id: i for i, r in enumerate(ops)}
    row = {lamp: i for i, lamp in enumerate(lamps)}
    colors = {
        "off_to_on": "tab:green",
        "on_to_off": "tab:red",
        "no_change": "0.85",
        "uncertain": "tab:orange",
    }
    for v in report.verdicts:
        if v.interaction in col:
            ax.scatter(
                col[v.interaction], row[v.lamp_id], marker="s", s=40, c=colors.get(v.change, "k")
            )
    for r in ops:
        if not r.ok:
            ax.scatter(col[r.id], -1, marker="x", c="k", s=30)
    switches = [r.switch_id for r in ops]
    starts = [i for i, s in enumerate(switches) if i == 0 or switches[i - 1] != s]
    for i in starts:
        ax.axvline(i - 0.5, color="0.7", lw=0.5)
        ax.annotate(switches[i], (i - 0.4, len(lamps) - 0.3), fontsize=6, rotation=30)
    ax.set_yticks(range(len(lamps)), lamps, fontsize=7)
    ax.set_xlabel("interaction")
    ax.set_ylim(-1.5, len(lamps) + 0.8)
    for name, c in colors.items():
        ax.scatter([], [], marker="s", c=c, label=name)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7)
    ax.set_title(
        f"{report.strategy}: {len(report.edges)} edges, {report.robot_actions} robot actions, "
        f"{report.vlm_calls} VLM calls"
    )
    fig.tight_layout()
    return fig
