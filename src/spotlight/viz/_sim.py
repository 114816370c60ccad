"""Simulator figures: a rendered frame with its ground-truth boxes, a top-down world map.

Duck-typed on the simulator's objects (this module must not import ``spotlight.sim``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from spotlight.errors import InvalidInputError
from spotlight.viz._mpl import pyplot

__all__ = ["plot_frame", "plot_world_map"]

_KIND_COLORS = {"switch": "#e6194b", "door_handle": "#3cb44b", "drawer_handle": "#4363d8"}


def plot_frame(
    rendered: Any,
    *,
    truth: Sequence[Any] | None = None,
    show_depth: bool = True,
    title: str | None = None,
) -> Any:
    """Show an RGB-D frame with ground-truth element boxes (and the depth image).

    Args:
        rendered: A ``spotlight.sim.RenderedFrame`` (``.frame`` and ``.truth``) or an
            :class:`~spotlight.types.RGBDFrame`.
        truth: Element truths to draw (objects with ``element_id``, ``kind``, ``bbox``);
            default ``rendered.truth``.
        show_depth: Add a depth panel (0 = invalid shown black).
        title: Figure title.

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidInputError: If ``rendered`` has no RGB image.
    """
    frame = getattr(rendered, "frame", rendered)
    if not hasattr(frame, "rgb"):
        raise InvalidInputError(
            "rendered: expected a RenderedFrame or an RGBDFrame", argument="rendered"
        )
    items = list(truth if truth is not None else getattr(rendered, "truth", []))
    plt = pyplot()
    n = 2 if show_depth else 1
    fig, axes = plt.subplots(1, n, figsize=(6.4 * n, 5.0), squeeze=False)
    ax = axes[0, 0]
    ax.imshow(frame.rgb)
    for t in items:
        b = t.bbox
        color = _KIND_COLORS.get(t.kind, "#f58231")
        ax.add_patch(plt.Rectangle((b.x1, b.y1), b.width, b.height, fill=False, ec=color, lw=1.2))
        ax.text(b.x1, b.y1 - 2, t.element_id, color=color, fontsize=7, va="bottom")
    ax.set_title(f"RGB, {len(items)} ground-truth boxes")
    ax.axis("off")
    if show_depth:
        d = np.where(frame.depth > 0, frame.depth, np.nan)
        im = axes[0, 1].imshow(d, cmap="viridis")
        axes[0, 1].set_title("depth (m); invalid = white")
        axes[0, 1].axis("off")
        fig.colorbar(im, ax=axes[0, 1], fraction=0.035)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def _box_corners(center: Sequence[float], size: Sequence[float], yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = size[0] / 2, size[1] / 2
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    R = np.array([[c, -s], [s, c]])
    out: np.ndarray = local @ R.T + np.asarray(center[:2])
    return out


def plot_world_map(
    world: Any, *, robot: Any = None, show_wiring: bool = True, title: str | None = None
) -> Any:
    """Top-down map of a simulated world: geometry, switches, handles, lamps, doors, wiring.

    Args:
        world: A ``spotlight.sim.World``.
        robot: Optional robot with ``base_pose`` (and ``true_base_pose``) to draw.
        show_wiring: Draw the hidden switch → lamp wiring as dashed lines.
        title: Axes title (default: the world's name).

    Returns:
        The matplotlib Figure.

    Raises:
        InvalidInputError: If ``world`` does not look like a simulated world.
    """
    for attr in ("boxes", "elements", "lamps", "wiring"):
        if not hasattr(world, attr):
            raise InvalidInputError(
                f"world: expected a spotlight.sim.World (no {attr!r})", argument="world"
            )
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 6))
    for box in world.boxes:
        if box.name in ("floor", "ceiling") or box.size[2] < 0.02:
            continue
        low = box.center[2] - box.size[2] / 2
        wall = box.name.startswith("wall")
        poly = _box_corners(box.center, box.size, box.yaw)
        ax.add_patch(
            plt.Polygon(
                poly,
                closed=True,
                fc="#555555" if wall else "#c8b89a",
                ec="none",
                alpha=0.9 if wall else (0.6 if low < 0.5 else 0.3),
            )
        )
    for d in getattr(world, "doors", []):
        _, _, R = d.leaf_box()
        along = R[:, 0]
        h = np.asarray(d.hinge_origin)
        tip = h + along * d.width
        ax.plot([h[0], tip[0]], [h[1], tip[1]], color="#8B4513", lw=3)
        ax.plot(h[0], h[1], "o", color="#8B4513", ms=4)
        ax.text(tip[0], tip[1], f" {d.door_id} {math.degrees(d.angle):.0f}°", fontsize=7)
    for dr in getattr(world, "drawers", []):
        fc = dr.front_center()
        ax.plot(fc[0], fc[1], "s", color="#8B4513", ms=5)
        ax.text(fc[0], fc[1], f" {dr.drawer_id} {dr.extension * 100:.0f} cm", fontsize=6)
    pos: dict[str, np.ndarray] = {}
    for e in world.elements:
        c = np.asarray(e.center)
        pos[e.element_id] = c
        n = np.asarray(e.normal)
        color = _KIND_COLORS.get(e.kind, "#f58231")
        on = e.kind == "switch" and any(e.state)
        ax.plot(
            c[0],
            c[1],
            "^" if e.kind == "switch" else "D",
            color=color,
            ms=7,
            mfc=color if on else "white",
        )
        ax.arrow(c[0], c[1], 0.25 * n[0], 0.25 * n[1], color=color, width=0.005, head_width=0.05)
        if e.kind == "switch":
            ax.text(c[0] + 0.3 * n[0], c[1] + 0.3 * n[1], e.element_id, fontsize=7, color=color)
    for lp in world.lamps:
        p = np.asarray(lp.position)
        pos[lp.lamp_id] = p
        ax.plot(
            p[0],
            p[1],
            "o",
            ms=14 if lp.kind == "ceiling" else 10,
            mfc="#ffd700" if lp.state else "#eeeeee",
            mec="#aa8800",
        )
        ax.text(p[0], p[1] - 0.25, lp.lamp_id, fontsize=7, ha="center")
    if show_wiring:
        for s_id, l_id in sorted(world.wiring):
            a, b = pos.get(s_id), pos.get(l_id)
            if a is not None and b is not None:
                ax.plot([a[0], b[0]], [a[1], b[1]], ls="--", color="#999999", lw=0.8)
    if robot is not None and hasattr(robot, "base_pose"):
        for pose, col, lab in (
            (getattr(robot, "true_base_pose", None), "#000000", "true"),
            (robot.base_pose, "#911eb4", "believed"),
        ):
            if pose is None:
                continue
            ax.arrow(
                pose.x,
                pose.y,
                0.35 * math.cos(pose.yaw),
                0.35 * math.sin(pose.yaw),
                color=col,
                width=0.02,
                label=f"robot ({lab})",
            )
    ax.set_aspect("equal")
    ax.autoscale()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        title
        if title is not None
        else f"{getattr(world, 'name', 'world')}: {len(world.elements)} elements, {len(world.lamps)} lamps, wiring dashed"
    )
    fig.tight_layout()
    return fig
