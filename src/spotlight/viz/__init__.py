"""Figures (matplotlib, extra ``viz``). Each function draws from results and returns the Figure.

Nothing in the library imports this module; it imports matplotlib lazily inside functions.
"""

from __future__ import annotations

from spotlight.viz._detect import plot_pr_curve, plot_training_history
from spotlight.viz._graph import plot_exploration_timeline, plot_scene_graph
from spotlight.viz._refine import plot_refinement
from spotlight.viz._sim import plot_frame, plot_world_map

__all__: list[str] = [
    "plot_exploration_timeline",
    "plot_frame",
    "plot_pr_curve",
    "plot_refinement",
    "plot_scene_graph",
    "plot_training_history",
    "plot_world_map",
]
# Each area adds its figures from a private part module below, e.g.
# from spotlight.viz._sim import plot_frame, plot_world_map
