"""Record/replay cache, predict_affordance / query_state_change, photometric pre-check."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from spotlight.affordance import (
    AffordanceConfig,
    AffordanceQuery,
    CachedVLMClient,
    OpenAICompatibleClient,
    StateChange,
    StateChangeConfig,
    SwitchAffordance,
    crop_image,
    predict_affordance,
    query_state_change,
)
from spotlight.affordance._cache import cache_key
from spotlight.affordance._predict import photometric_change
from spotlight.affordance._prompts import (
    AFFORDANCE_PROMPT,
    PAPER_AFFORDANCE_PROMPT,
    PAPER_STATE_CHANGE_PROMPT,
    STATE_CHANGE_PROMPT,
)
from spotlight.errors import InvalidInputError, VLMError, VLMResponseError
from spotlight.testing import ScriptedVLM
from spotlight.types import BBox

from .conftest import Reply, StubServer, completion

GOOD = '{"switch_type": "push_button", "button_count": 2, "arrangement": "stacked", "symbol_hint": "none"}'


def test_predict_affordance_paths(image: np.ndarray) -> None:
    c = ScriptedVLM([GOOD], repeat_last=True)
    q = predict_affordance(c, image)
    assert isinstance(q, AffordanceQuery) and q.attempts == 1 and q.answers == (GOOD,)
    a = q.affordance
    assert a == SwitchAffordance(
        switch_type="push_button", button_count=2, arrangement="stacked", symbol_hint="none"
    )
    (call,) = c.calls
    assert call.prompt == AFFORDANCE_PROMPT
    assert len(call.images) == 1
    assert call.schema == SwitchAffordance.json_schema()
    c2 = ScriptedVLM(["push button switch, single, none, top/bot push"], repeat_last=True)
    assert (
        predict_affordance(
            c2, image, config=AffordanceConfig(variant="paper", structured=False)
        ).affordance.symbol_hint
        == "top_bottom"
    )
    assert c2.calls[0].prompt == PAPER_AFFORDANCE_PROMPT
    assert c2.calls[0].schema is None


def test_reask_once_then_raise(image: np.ndarray) -> None:
    c = ScriptedVLM(["I don't know", GOOD], repeat_last=True)
    q = predict_affordance(c, image)
    assert q.affordance.button_count == 2
    assert q.answers == ("I don't know", GOOD)
    assert len(q.prompts) == 2 and q.attempts == 2
    assert "previous answer could not be used" in q.prompts[1]
    c3 = ScriptedVLM(["no idea", "still no idea", GOOD], repeat_last=True)
    with pytest.raises(VLMResponseError) as info:
        predict_affordance(c3, image)
    assert info.value.raw == "still no idea"
    assert len(c3.calls) == 2
    c4 = ScriptedVLM([VLMResponseError("cut off", raw="push butt"), GOOD], repeat_last=True)
    assert predict_affordance(c4, image).affordance.arrangement == "stacked"
    c5 = ScriptedVLM(["nope"], repeat_last=True)
    with pytest.raises(VLMResponseError):
        predict_affordance(c5, image, config=AffordanceConfig(max_reasks=0))
    assert len(c5.calls) == 1


def test_transport_errors_not_reasked(image: np.ndarray) -> None:
    c = ScriptedVLM([VLMError("down", status_code=503)], repeat_last=True)
    with pytest.raises(VLMError):
        predict_affordance(c, image)
    assert len(c.calls) == 1


def test_bad_crop(image: np.ndarray) -> None:
    with pytest.raises(InvalidInputError) as err:
        predict_affordance(ScriptedVLM([GOOD], repeat_last=True), image.astype(np.float32))
    assert err.value.argument == "crop"
    with pytest.raises(InvalidInputError, match="max_reasks"):
        AffordanceConfig(max_reasks=-1)


@pytest.mark.parametrize(
    ("cls", "kwargs", "field"),
    [
        (AffordanceConfig, {"max_reasks": -1}, "max_reasks"),
        (AffordanceConfig, {"max_reasks": 6}, "max_reasks"),
        (AffordanceConfig, {"variant": "fancy"}, "variant"),
        (StateChangeConfig, {"max_reasks": -1}, "max_reasks"),
        (StateChangeConfig, {"precheck_threshold": 1.5}, "precheck_threshold"),
        (StateChangeConfig, {"variant": "fancy"}, "variant"),
    ],
    ids=["reasks-neg", "reasks-big", "variant", "sc-reasks", "sc-threshold", "sc-variant"],
)
def test_bad_settings_name_the_field(cls: type, kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(InvalidInputError, match=field) as info:
        cls(**kwargs)
    assert info.value.argument == field
    with pytest.raises(InvalidInputError, match="Extra inputs"):
        cls(unknown=1)


def test_non_config_raises_naming_config(image: np.ndarray) -> None:
    with pytest.raises(InvalidInputError) as info:
        predict_affordance(ScriptedVLM([GOOD], repeat_last=True), image, config={"max_reasks": 0})  # type: ignore[arg-type]
    assert info.value.argument == "config"
    with pytest.raises(InvalidInputError) as info:
        query_state_change(
            ScriptedVLM([GOOD], repeat_last=True), image, image, config=AffordanceConfig()
        )  # type: ignore[arg-type]
    assert info.value.argument == "config"


def lamp_pair(
    rng: np.random.Generator, *, lamp_on_after: bool, exposure: float
) -> tuple[np.ndarray, np.ndarray, BBox]:
    base = rng.integers(60, 120, size=(120, 160, 3)).astype(np.float64)
    before = base.copy()
    after = base * exposure
    if lamp_on_after:
        after[30:70, 60:100] = 250
    noise = rng.normal(0, 2, size=base.shape)
    return (
        np.clip(before, 0, 255).astype(np.uint8),
        np.clip(after + noise, 0, 255).astype(np.uint8),
        BBox(55, 25, 105, 75),
    )


@pytest.mark.parametrize("exposure", [0.7, 1.0, 1.4])
def test_photometric_change(rng: np.random.Generator, exposure: float) -> None:
    b, a, box = lamp_pair(rng, lamp_on_after=False, exposure=exposure)
    r = photometric_change(b, a, box)
    assert not r.changed
    assert r.direction == 0
    assert r.gain == pytest.approx(exposure, rel=0.05)
    b, a, box = lamp_pair(rng, lamp_on_after=True, exposure=exposure)
    r = photometric_change(b, a, box)
    assert r.changed
    assert r.direction == 1
    assert r.delta > 0.2
    r2 = photometric_change(a, b, box)
    assert r2.changed
    assert r2.direction == -1


def test_photometric_bad_input(image: np.ndarray) -> None:
    with pytest.raises(InvalidInputError) as err:
        photometric_change(image, image[:10])
    assert err.value.argument == "after"
    with pytest.raises(InvalidInputError) as err:
        photometric_change(image, image, (0, 0, 5, 5))  # type: ignore[arg-type]
    assert err.value.argument == "region"
    with pytest.raises(InvalidInputError) as err:
        photometric_change(image, image, BBox(1000, 1000, 1010, 1010))
    assert err.value.argument == "bbox"


def test_query_state_change_with_and_without_precheck(rng: np.random.Generator) -> None:
    b, a, box = lamp_pair(rng, lamp_on_after=False, exposure=1.3)
    c = ScriptedVLM(["The lamp turned on. VERDICT: off_to_on"], repeat_last=True)
    q = query_state_change(c, b, a, region=box, config=StateChangeConfig(precheck=True))
    assert q.change == StateChange(change="no_change")
    assert q.skipped_vlm
    assert not c.calls
    assert query_state_change(c, b, a).change.change == "off_to_on"
    call = c.calls[0]
    assert len(call.images) == 2
    assert call.prompt == STATE_CHANGE_PROMPT
    assert call.schema is None
    b, a, box = lamp_pair(rng, lamp_on_after=True, exposure=1.0)
    q = query_state_change(c, b, a, region=box, config=StateChangeConfig(precheck=True))
    assert not q.skipped_vlm
    assert q.change.change == "off_to_on"
    assert q.photometric is not None
    c2 = ScriptedVLM(['{"change": "on_to_off"}'], repeat_last=True)
    paper = StateChangeConfig(structured=True, variant="paper")
    assert query_state_change(c2, b, a, config=paper).change.change == "on_to_off"
    assert c2.calls[0].schema == StateChange.json_schema()
    assert c2.calls[0].prompt == PAPER_STATE_CHANGE_PROMPT


def test_crop_image(image: np.ndarray) -> None:
    out = crop_image(image, BBox(10, 10, 30, 20), margin=0.0)
    assert out.shape == (10, 20, 3)
    np.testing.assert_array_equal(out, image[10:20, 10:30])
    assert crop_image(image, BBox(10, 10, 30, 20), margin=0.5).shape == (20, 40, 3)
    assert crop_image(image, BBox(-50, -50, 5, 5)).shape[:2] == (11, 11)


# --- cache ------------------------------------------------------------------------------------------
def test_cache_hit_miss_and_replay(tmp_path: Path, image: np.ndarray) -> None:
    inner = ScriptedVLM(["first", "second"], repeat_last=True)
    c = CachedVLMClient(inner, tmp_path)
    assert c.complete("p", [image]) == "first"
    assert c.complete("p", [image]) == "first"  # from disk
    assert (c.hits, c.misses) == (1, 1)
    assert len(inner.calls) == 1
    assert (
        c.complete("p", [image], schema={"type": "object"}) == "second"
    )  # schema is part of the key
    other = image.copy()
    other[0, 0, 0] ^= 1
    assert c.lookup("p", [other]) is None  # one bit of one pixel changes the key
    replay = CachedVLMClient(None, tmp_path, mode="replay", model="scripted")
    assert replay.complete("p", [image]) == "first"
    with pytest.raises(VLMError, match="no recorded answer"):
        replay.complete("unseen", [image])
    files = list(tmp_path.rglob("*.json"))
    assert len(files) == 2
    rec = json.loads(files[0].read_text())
    assert rec["model"] == "scripted"
    assert rec["n_images"] == 1
    assert not list(tmp_path.rglob("*.tmp"))


def test_cache_record_mode_overwrites(tmp_path: Path, image: np.ndarray) -> None:
    CachedVLMClient(ScriptedVLM(["old"], repeat_last=True), tmp_path).complete("p", [image])
    rec = CachedVLMClient(ScriptedVLM(["new"], repeat_last=True), tmp_path, mode="record")
    assert rec.complete("p", [image]) == "new"
    assert (
        CachedVLMClient(None, tmp_path, mode="replay", model="scripted").complete("p", [image])
        == "new"
    )


def test_cache_key_depends_on_model_prompt_images(image: np.ndarray) -> None:
    k = cache_key("m", "p", [image])
    assert k != cache_key("m2", "p", [image])
    assert k != cache_key("m", "p2", [image])
    assert k != cache_key("m", "p", [image, image])
    assert k != cache_key("m", "p", [image[:, :-1]])
    assert k == cache_key("m", "p", [image.copy()])


def test_cache_concurrent_writers(tmp_path: Path, image: np.ndarray) -> None:
    c = CachedVLMClient(ScriptedVLM(["same"], repeat_last=True), tmp_path)
    with ThreadPoolExecutor(8) as pool:
        outs = list(pool.map(lambda i: c.complete(f"p{i % 3}", [image]), range(48)))
    assert set(outs) == {"same"}
    assert len(list(tmp_path.rglob("*.json"))) == 3
    for f in tmp_path.rglob("*.json"):
        assert json.loads(f.read_text())["answer"] == "same"
    assert not list(tmp_path.rglob("*.tmp"))


def test_cache_ignores_corrupt_record(
    tmp_path: Path, image: np.ndarray, caplog: pytest.LogCaptureFixture
) -> None:
    c = CachedVLMClient(ScriptedVLM(["fresh"], repeat_last=True), tmp_path)
    path = (
        tmp_path
        / cache_key("scripted", "p", [image])[:2]
        / f"{cache_key('scripted', 'p', [image])}.json"
    )
    path.parent.mkdir(parents=True)
    path.write_text("{truncated")
    assert c.complete("p", [image]) == "fresh"
    assert "unreadable cache record" in caplog.text
    assert json.loads(path.read_text())["answer"] == "fresh"


def test_cache_bad_args(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError) as err:
        CachedVLMClient(ScriptedVLM(["x"], repeat_last=True), tmp_path, mode="sometimes")  # type: ignore[arg-type]
    assert err.value.argument == "mode"
    with pytest.raises(InvalidInputError) as err:
        CachedVLMClient(None, tmp_path)
    assert err.value.argument == "client"


def test_cache_over_http_costs_nothing_on_rerun(
    stub: StubServer, tmp_path: Path, image: np.ndarray
) -> None:
    stub.reply(Reply(body=completion(GOOD)))
    with OpenAICompatibleClient(base_url=stub.url, model="m", api_key="k") as http:
        cached = CachedVLMClient(http, tmp_path)
        a1 = predict_affordance(cached, image).affordance
        a2 = predict_affordance(cached, image).affordance
    assert a1 == a2
    assert len(stub.seen) == 1
