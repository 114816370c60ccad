"""End to end with the simulator's SimulatedVLM: every answer style parses, every switch maps."""

from __future__ import annotations

import numpy as np
import pytest

from spotlight import sim
from spotlight.affordance import (
    AffordanceConfig,
    StateChangeConfig,
    SwitchAffordance,
    VLMClient,
    crop_image,
    motion_primitives,
    predict_affordance,
    query_state_change,
)
from spotlight.sim._catalog import model_affordance


@pytest.fixture(scope="module")
def rig_crops() -> list[tuple[str, SwitchAffordance, np.ndarray, object]]:
    world = sim.make_world("test_rig", seed=0)
    K = sim.default_intrinsics()
    out = []
    for el in world.switches:
        frame = sim.render(
            world,
            sim.look_at_element(world, el.element_id, distance=0.5),
            K,
            rng=np.random.default_rng(1),
        )
        (truth,) = [t for t in frame.truth if t.element_id == el.element_id]
        m = model_affordance(el.model)
        expect = SwitchAffordance(
            switch_type=m.switch_type,
            button_count=m.button_count,
            arrangement=m.arrangement,
            symbol_hint=m.symbol_hint,
        )
        out.append(
            (el.element_id, expect, crop_image(frame.frame.rgb, truth.bbox, margin=0.1), truth.pose)
        )
    return out


@pytest.fixture(scope="module")
def vlm() -> object:
    return sim.SimulatedVLM(None, seed=3)  # builds its templates once per module


@pytest.mark.parametrize(
    ("variant", "structured"), [("default", True), ("default", False), ("paper", False)]
)
def test_rig_answers_parse_and_map(
    rig_crops: list, vlm: VLMClient, variant: str, structured: bool
) -> None:
    correct = 0
    for _, expect, crop, pose in rig_crops:
        q = predict_affordance(
            vlm,
            crop,
            config=AffordanceConfig(variant=variant, structured=structured),  # type: ignore[arg-type]
        )  # never raises: every style parses
        assert len(q.answers) == 1  # no re-ask was needed
        correct += q.affordance.switch_type == expect.switch_type
        prims = motion_primitives(q.affordance, pose)
        assert prims
    assert correct >= len(rig_crops) - 1  # the simulated VLM may confuse one look-alike


def test_lamp_answers_parse(vlm: VLMClient) -> None:
    world = sim.make_world("apartment", seed=0)
    lamp = world.lamps[0]
    from spotlight.geometry import look_at

    K = sim.default_intrinsics(320, 240)
    T = look_at(np.asarray(lamp.position) + np.array([0.0, -1.5, -0.9]), lamp.position)
    lamp.state = False
    before = sim.render(world, T, K, rng=np.random.default_rng(0)).frame.rgb
    lamp.state = True
    after = sim.render(world, T, K, rng=np.random.default_rng(1)).frame.rgb
    verdicts = {
        query_state_change(
            vlm, before, after, config=StateChangeConfig(variant=v, structured=s)
        ).change.change
        for v in ("default", "paper")
        for s in (True, False)
        for _ in range(3)
    }
    assert verdicts == {"off_to_on"}
    assert query_state_change(vlm, after, before).change.change == "on_to_off"
