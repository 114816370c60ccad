"""Pure retry / response helpers of the client (no server needed)."""

from __future__ import annotations

import email.utils
import json
import math
import time
from urllib.parse import quote, quote_plus

import pytest
from hypothesis import given
from hypothesis import strategies as st

from spotlight.affordance import VLMClientConfig
from spotlight.affordance import _http as proto
from spotlight.affordance._core import _Settings
from spotlight.errors import VLMResponseError

KW = {"initial_s": 0.5, "max_s": 8.0, "max_retry_after_s": 60.0}


@given(
    attempt=st.integers(0, 50),
    header=st.one_of(
        st.text(max_size=30),
        st.sampled_from(["-1", "nan", "inf", "1e999", "0", "61", "60", "0.001"]),
    ),
    name=st.sampled_from(["retry-after", "retry-after-ms"]),
    jitter=st.floats(0, 0.999),
)
def test_delay_is_always_bounded(attempt: int, header: str, name: str, jitter: float) -> None:
    d = proto.retry_delay(attempt, {name: header}, jitter=jitter, **KW)
    assert math.isfinite(d)
    assert 0 < d <= 60.0


@pytest.mark.parametrize(
    ("attempt", "expected"),
    [(0, 0.5), (1, 1.0), (2, 2.0), (3, 4.0), (4, 8.0), (9, 8.0)],
)
def test_backoff_schedule(attempt: int, expected: float) -> None:
    assert proto.retry_delay(attempt, None, jitter=0.0, **KW) == expected
    assert proto.retry_delay(attempt, None, jitter=0.999, **KW) == pytest.approx(expected * 0.75025)


def test_retry_after_http_date() -> None:
    when = email.utils.formatdate(time.time() + 5, usegmt=True)
    d = proto.retry_delay(0, {"retry-after": when}, jitter=0.0, **KW)
    assert 3.0 <= d <= 5.5
    past = email.utils.formatdate(time.time() - 100, usegmt=True)
    assert proto.retry_delay(0, {"retry-after": past}, jitter=0.0, **KW) == 0.5


def test_retry_after_ms_wins() -> None:
    assert (
        proto.retry_delay(0, {"retry-after-ms": "250", "retry-after": "9"}, jitter=0.0, **KW)
        == 0.25
    )


@pytest.mark.parametrize(
    ("status", "headers", "expected"),
    [
        (408, {}, True),
        (409, {}, True),
        (429, {}, True),
        (500, {}, True),
        (503, {}, True),
        (400, {}, False),
        (401, {}, False),
        (404, {}, False),
        (422, {}, False),
        (400, {"x-should-retry": "true"}, True),
        (503, {"x-should-retry": "false"}, False),
    ],
)
def test_should_retry(status: int, headers: dict[str, str], expected: bool) -> None:
    assert proto.should_retry(status, headers) is expected


def test_validate_json_subset() -> None:
    schema = {
        "type": "object",
        "properties": {
            "a": {"type": "integer", "minimum": 1, "maximum": 3},
            "b": {"enum": ["x", "y"]},
        },
        "required": ["a", "b"],
        "additionalProperties": False,
    }
    assert proto.validate_json({"a": 2, "b": "x"}, schema) is None
    assert "minimum" in (proto.validate_json({"a": 0, "b": "x"}, schema) or "")
    assert "not one of" in (proto.validate_json({"a": 1, "b": "z"}, schema) or "")
    assert "missing" in (proto.validate_json({"a": 1}, schema) or "")
    assert "unexpected" in (proto.validate_json({"a": 1, "b": "x", "c": 0}, schema) or "")
    assert "expected integer" in (proto.validate_json({"a": True, "b": "x"}, schema) or "")


def test_check_structured_accepts_fenced_json() -> None:
    schema = {
        "type": "object",
        "properties": {"change": {"enum": ["no_change"]}},
        "required": ["change"],
    }
    proto.check_structured('```json\n{"change": "no_change"}\n```', schema, status_code=200)
    with pytest.raises(VLMResponseError):
        proto.check_structured('{"change": "maybe"}', schema, status_code=200)


def test_schema_name_sanitised() -> None:
    assert proto.schema_name({"title": "switch affordance!"}) == "switch_affordance_"
    assert proto.schema_name({}) == "answer"
    assert len(proto.schema_name({"title": "x" * 100})) == 64


_KEY_CHARS = st.characters(
    min_codepoint=0x21, max_codepoint=0x7E, blacklist_characters="*"
)  # printable ASCII: what api_key accepts, minus the redaction mark itself


@given(
    key=st.text(_KEY_CHARS, min_size=8, max_size=60),
    before=st.text(max_size=80),
    after=st.text(max_size=80),
    form=st.sampled_from(["raw", "json", "url", "plus"]),
)
def test_scrub_removes_the_key_wherever_it_is(key: str, before: str, after: str, form: str) -> None:
    s = _Settings("http://127.0.0.1:1/v1", "m", VLMClientConfig(), key)
    shown = {
        "raw": key,
        "json": json.dumps(key)[1:-1],
        "url": quote(key, safe=""),
        "plus": quote_plus(key),
    }[form]
    out = s.scrub(before + shown + after)
    assert key not in out
    assert shown not in out


@given(text=st.text(max_size=200))
def test_scrub_without_a_key_changes_only_token_like_text(text: str) -> None:
    s = _Settings("http://127.0.0.1:1/v1", "m", VLMClientConfig(), None)
    out = s.scrub(text)
    if not any(w in text.lower() for w in ("bearer", "key", "authorization", "token", "sk-")):
        assert out == text


def test_unfence_is_linear_on_adversarial_fences() -> None:
    schema = {"type": "object"}
    for text in ("```" + " " * 1_000_000 + "x", "```" + "a" * 1_000_000 + "```x", "`" * 1_000_000):
        t0 = time.perf_counter()
        with pytest.raises(VLMResponseError):
            proto.check_structured(text, schema, status_code=200)
        assert time.perf_counter() - t0 < 5.0  # the old regex took minutes; linear is ms
