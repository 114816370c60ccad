from __future__ import annotations

import numpy as np
import pytest

from spotlight.scene_graph import NodeKind

sim = pytest.importorskip("spotlight.sim")


def test_initial_scene_graph_apartment() -> None:
    world = sim.make_world("apartment", seed=0)
    g = sim.initial_scene_graph(world, seed=3)
    assert {n.id for n in g.lamps()} == {lp.lamp_id for lp in world.lamps}
    assert {n.id for n in g.switches()} == {s.element_id for s in world.switches}
    assert g.wiring() == set()
    assert {s for s, _ in world.wiring} <= {n.id for n in g.switches()}
    for s in world.switches:
        node = g.node(s.element_id)
        assert node.pose is not None
        assert float(np.linalg.norm(node.pose.center - s.pose.center)) < 0.02
        assert node.pose.angle_to(s.pose) < np.deg2rad(10)
        assert node.primitives
    assert all(n.state is None for n in g.lamps())
    assert len(g.nodes(kind=NodeKind.DOOR)) == len(world.doors)
    assert not any(n.label.startswith("wall") for n in g)
    g2 = sim.initial_scene_graph(world, seed=3)
    assert g2.to_dict() == g.to_dict()  # seeded
    assert sim.initial_scene_graph(world, seed=4).to_dict() != g.to_dict()
