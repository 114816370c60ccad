from __future__ import annotations

import json

import numpy as np
import pytest

from spotlight import sim
from spotlight.affordance import parse_affordance, parse_state_change
from spotlight.affordance._prompts import (
    AFFORDANCE_PROMPT,
    PAPER_AFFORDANCE_PROMPT,
    STATE_CHANGE_PROMPT,
)
from spotlight.errors import InvalidInputError
from spotlight.geometry import look_at
from spotlight.sim._catalog import model_affordance

AFF_SCHEMA = {
    "type": "object",
    "properties": {k: {} for k in ("switch_type", "button_count", "arrangement", "symbol_hint")},
}
CHANGE_SCHEMA = {"type": "object", "properties": {"change": {}}}


def _crop(frame_rgb: np.ndarray, box, margin: float = 0.25) -> np.ndarray:
    b = box.expand(1 + 2 * margin).clip(frame_rgb.shape[1], frame_rgb.shape[0])
    return frame_rgb[int(b.y1) : int(np.ceil(b.y2)), int(b.x1) : int(np.ceil(b.x2))]


@pytest.fixture(scope="module")
def rig_crops() -> dict[str, np.ndarray]:
    world = sim.make_world("test_rig")
    K = sim.default_intrinsics()
    rng = np.random.default_rng(0)
    crops = {}
    for s in world.switches:
        out = sim.render(
            world, sim.look_at_element(world, s.element_id, distance=0.45, yaw_deg=10), K, rng=rng
        )
        box = next(t.bbox for t in out.truth if t.element_id == s.element_id)
        crops[s.model] = _crop(out.frame.rgb, box)
    return crops


def _tuple(a) -> tuple:
    return (a.switch_type, a.button_count, a.arrangement, a.symbol_hint)


def test_affordance_from_crops_all_models(rig_crops) -> None:
    vlm = sim.SimulatedVLM(seed=0)
    for model, crop in rig_crops.items():
        truth = _tuple(model_affordance(model))
        for _ in range(4):  # several phrasings
            text = vlm.complete(AFFORDANCE_PROMPT.replace("JSON", "text"), [crop])
            assert _tuple(parse_affordance(text)) == truth, (model, text)
        js = json.loads(vlm.complete(AFFORDANCE_PROMPT, [crop], schema=AFF_SCHEMA))
        assert set(js) == {"switch_type", "button_count", "arrangement", "symbol_hint"}
        assert (
            js["switch_type"],
            js["button_count"],
            js["arrangement"],
            js["symbol_hint"],
        ) == truth
        paper = vlm.complete(PAPER_AFFORDANCE_PROMPT, [crop])
        assert paper.count(",") == 3
        assert _tuple(parse_affordance(paper)) == truth


def test_phrasings_vary(rig_crops) -> None:
    vlm = sim.SimulatedVLM(seed=1)
    texts = {
        vlm.complete("Describe this light switch.", [rig_crops["push_double_side"]])
        for _ in range(12)
    }
    assert len(texts) >= 3


def test_bad_crops_give_not_a_switch() -> None:
    world = sim.make_world("apartment")
    K = sim.default_intrinsics()
    out = sim.render(
        world, look_at((0.55, 1.0, 0.35), (0.0, 1.0, 0.3)), K, rng=np.random.default_rng(0)
    )
    ys, xs = np.nonzero(out.labels == 3)  # the socket
    socket = out.frame.rgb[ys.min() - 15 : ys.max() + 15, xs.min() - 15 : xs.max() + 15]
    wall = out.frame.rgb[20:120, 20:120]
    vlm = sim.SimulatedVLM()
    for crop in (socket, wall):
        js = json.loads(vlm.complete(AFFORDANCE_PROMPT, [crop], schema=AFF_SCHEMA))
        assert js["switch_type"] == "not_a_switch"


def test_lamp_change_from_images() -> None:
    world = sim.make_world("apartment")
    K = sim.default_intrinsics(320, 240)
    T = look_at((5.2, 2.0, 1.4), (5.6, 1.25, 2.3))
    rng = np.random.default_rng(0)
    off_a = sim.render(world, T, K, rng=rng).frame.rgb
    off_b = sim.render(world, T, K, rng=rng).frame.rgb  # same state, another exposure
    world.operate_button("sw_kitchen/b0", True)
    on = sim.render(world, T, K, rng=rng).frame.rgb
    vlm = sim.SimulatedVLM(world)
    cases = [((off_a, on), "off_to_on"), ((on, off_b), "on_to_off"), ((off_a, off_b), "no_change")]
    for (a, b), want in cases:
        assert parse_state_change(vlm.complete(STATE_CHANGE_PROMPT, [a, b])).change == want
        js = json.loads(vlm.complete(STATE_CHANGE_PROMPT, [a, b], schema=CHANGE_SCHEMA))
        assert js == {"change": want}
    # a darker second exposure alone is not a lamp change
    darker = (off_a.astype(np.float32) * 0.8).astype(np.uint8)
    assert vlm.compare_lamp(off_a, darker) == "no_change"


def test_error_rate_gives_wrong_but_well_formed(rig_crops) -> None:
    vlm = sim.SimulatedVLM(error_rate=1.0, seed=2)
    crop = rig_crops["rocker_arrows"]
    truth = _tuple(model_affordance("rocker_arrows"))
    for _ in range(5):
        assert _tuple(parse_affordance(vlm.complete(AFFORDANCE_PROMPT, [crop]))) != truth
    a = np.zeros((40, 40, 3), np.uint8)
    assert parse_state_change(vlm.complete(STATE_CHANGE_PROMPT, [a, a])).change != "no_change"
    assert vlm.calls == 6


def test_bad_input() -> None:
    vlm = sim.SimulatedVLM()
    with pytest.raises(InvalidInputError, match="images"):
        vlm.complete("Describe the switch", [])
    with pytest.raises(InvalidInputError, match="error_rate"):
        sim.SimulatedVLM(error_rate=1.5)
    with pytest.raises(InvalidInputError, match="images"):
        vlm.complete("Describe the switch", [np.zeros((4, 4), np.float32)])
