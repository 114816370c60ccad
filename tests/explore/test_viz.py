from __future__ import annotations

import pytest

pytest.importorskip("matplotlib")

from spotlight.explore import WiringConfig, discover_wiring
from spotlight.viz import plot_exploration_timeline, plot_scene_graph

from ._toy import ToyRobot, ToyVLM, ToyWorld


def test_figures() -> None:
    w = ToyWorld({"s0": [{"l0"}, {"l1"}], "s1": [set()]}, ["l0", "l1"])
    g = w.graph()
    cfg = WiringConfig(strategy="single", progress=False)
    report = discover_wiring(ToyRobot(w), g, ToyVLM(0.3, 1), cfg)  # type: ignore[arg-type]
    fig = plot_scene_graph(g, truth=w.wiring)
    ax = fig.axes[0]
    red = [ln for ln in ax.lines if ln.get_color() == "red" and len(ln.get_xdata()) == 2]
    assert len(red) == len(g.wiring())
    fig2 = plot_exploration_timeline(report)
    assert fig2.axes[0].get_title().startswith("single")
    import matplotlib.pyplot as plt

    plt.close(fig)
    plt.close(fig2)
