from __future__ import annotations

import numpy as np
import pytest

from spotlight import sim, viz
from spotlight.errors import InvalidInputError

pytest.importorskip("matplotlib")


def test_plot_frame_and_world_map(tmp_path) -> None:
    world = sim.make_world("apartment")
    world.operate_button("sw_kitchen/b0", True)
    world.set_door_angle("door_kitchen", 1.0)
    out = sim.render(
        world,
        sim.look_at_element(world, "sw_kitchen", distance=0.8),
        sim.default_intrinsics(320, 240),
        rng=np.random.default_rng(0),
    )
    fig = viz.plot_frame(out, title="kitchen")
    assert len(fig.axes) == 3  # rgb, depth, colorbar
    assert len(fig.axes[0].patches) == len(out.truth) > 0
    fig.savefig(tmp_path / "frame.png")
    robot = sim.SimulatedRobot(world)
    fig = viz.plot_world_map(world, robot=robot)
    fig.savefig(tmp_path / "map.png")
    assert (tmp_path / "map.png").stat().st_size > 1000
    import matplotlib.pyplot as plt

    plt.close("all")


def test_plot_bad_input() -> None:
    with pytest.raises(InvalidInputError, match="world"):
        viz.plot_world_map(object())
    with pytest.raises(InvalidInputError, match="rendered"):
        viz.plot_frame(object())
