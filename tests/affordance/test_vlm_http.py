"""OpenAICompatibleClient against a real HTTP stub on 127.0.0.1."""

from __future__ import annotations

import asyncio
import base64
import inspect
import json
import logging
from collections.abc import Iterator
from typing import Any, Literal
from urllib.parse import quote, quote_plus

import cv2
import httpx
import numpy as np
import pytest
from pydantic import SecretStr

from spotlight.affordance import (
    AsyncOpenAICompatibleClient,
    OpenAICompatibleClient,
    SwitchAffordance,
    VLMClient,
    VLMClientConfig,
    predict_affordance,
)
from spotlight.affordance._vlm import AsyncVLMClient, VLMRequest, acomplete_many, complete_many
from spotlight.errors import InvalidInputError, VLMError, VLMResponseError, VLMTimeoutError

from .conftest import Reply, StubServer, completion

GOOD = '{"switch_type": "rocker", "button_count": 1, "arrangement": "single", "symbol_hint": "top_bottom"}'


_HANDLES = ("base_url", "model", "api_key", "http_client", "sleep", "rng")


def make(stub: StubServer, sleeps: list[float] | None = None, **kw: Any) -> OpenAICompatibleClient:
    """A client on ``stub`` with fast retries; keywords go to the client or to its config."""
    args: dict[str, Any] = {
        "base_url": stub.url,
        "model": "test-model",
        "api_key": "sk-test-secret",
        "sleep": (sleeps.append if sleeps is not None else (lambda s: None)),
        "rng": np.random.default_rng(0),
    }
    settings: dict[str, Any] = {
        "timeout_s": 2.0,
        "backoff_initial_s": 0.001,
        "backoff_max_s": 0.004,
    }
    for name, value in kw.items():
        (args if name in _HANDLES else settings)[name] = value
    return OpenAICompatibleClient(**args, config=VLMClientConfig(**settings))


def decode_data_url(url: str) -> tuple[str, bytes]:
    head, b64 = url.split(",", 1)
    assert head.startswith("data:")
    assert head.endswith(";base64")
    return head[5:-7], base64.b64decode(b64)


def test_protocol_conformance(stub: StubServer) -> None:
    with make(stub) as c:
        _: VLMClient = c
        assert isinstance(c, VLMClient)
    ac = AsyncOpenAICompatibleClient(base_url=stub.url, model="m", api_key="k")
    _a: AsyncVLMClient = ac
    assert inspect.iscoroutinefunction(ac.complete)
    asyncio.run(ac.aclose())


def test_request_body_and_success(stub: StubServer, image: np.ndarray) -> None:
    stub.reply(Reply(body=completion("hello")))
    with make(stub) as c:
        out = c.complete("describe", [image, image[:20]])
    assert out == "hello"
    seen = stub.seen[0]
    assert seen.path == "/v1/chat/completions"
    assert seen.headers["authorization"] == "Bearer sk-test-secret"
    body = seen.body
    assert body["model"] == "test-model"
    assert "response_format" not in body
    msg = body["messages"][0]
    assert msg["role"] == "user"
    parts = msg["content"]
    assert [p["type"] for p in parts] == ["text", "image_url", "image_url"]
    assert parts[0]["text"] == "describe"
    mime, data = decode_data_url(parts[1]["image_url"]["url"])
    assert parts[1]["image_url"]["detail"] == "low"
    assert mime == "image/png"
    assert data.startswith(b"\x89PNG")
    decoded = cv2.cvtColor(
        cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB
    )
    # aspect kept, long side 512 (90x60 → 512x341)
    assert decoded.shape == (341, 512, 3)
    # RGB order: the left third is pure red
    np.testing.assert_array_equal(decoded[170, 20], [255, 0, 0])
    _, data2 = decode_data_url(parts[2]["image_url"]["url"])
    d2 = cv2.imdecode(np.frombuffer(data2, np.uint8), cv2.IMREAD_COLOR)
    assert d2.shape[:2] == (114, 512)


def test_jpeg_mime_matches_bytes(stub: StubServer, image: np.ndarray) -> None:
    stub.reply(Reply())
    with make(stub, image_format="jpeg", detail=None, max_image_side=64, upscale=False) as c:
        c.complete("x", [image])
    part = stub.seen[0].body["messages"][0]["content"][1]["image_url"]
    assert "detail" not in part
    mime, data = decode_data_url(part["url"])
    assert mime == "image/jpeg"
    assert data.startswith(b"\xff\xd8\xff")
    assert cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR).shape[:2] == (43, 64)


def test_schema_sent_and_validated(stub: StubServer, image: np.ndarray) -> None:
    stub.reply(Reply(body=completion(GOOD)))
    schema = SwitchAffordance.json_schema()
    with make(stub) as c:
        assert c.complete("x", [image], schema=schema) == GOOD
    rf = stub.seen[0].body["response_format"]
    assert rf["type"] == "json_schema"
    assert rf["json_schema"]["strict"] is True
    assert rf["json_schema"]["name"] == "switch_affordance"
    assert rf["json_schema"]["schema"]["properties"]["switch_type"]["enum"] == [
        "push_button",
        "rocker",
        "rotary",
        "toggle",
        "not_a_switch",
    ]
    assert rf["json_schema"]["schema"]["additionalProperties"] is False


@pytest.mark.parametrize(
    "content",
    [
        '{"switch_type": "lever", "button_count": 1, "arrangement": "single", "symbol_hint": "none"}',
        '{"switch_type": "rocker", "button_count": 9, "arrangement": "single", "symbol_hint": "none"}',
        '{"switch_type": "rocker", "button_count": 1, "arrangement": "single"}',
        '{"switch_type": "rocker", "button_count": 1, "arrangement": "single", "symbol_hint": "none", "x": 1}',
        "a rocker switch, I think",
    ],
    ids=["bad-enum", "count-out-of-range", "missing-key", "extra-key", "not-json"],
)
def test_schema_invalid_answer(stub: StubServer, image: np.ndarray, content: str) -> None:
    stub.reply(Reply(body=completion(content)))
    with make(stub) as c, pytest.raises(VLMResponseError) as info:
        c.complete("x", [image], schema=SwitchAffordance.json_schema())
    assert info.value.raw == content


def test_schema_rejected_falls_back_to_plain_text(
    stub: StubServer, image: np.ndarray, caplog: pytest.LogCaptureFixture
) -> None:
    stub.reply(
        Reply(
            400,
            {
                "error": {
                    "message": "response_format json_schema is not supported",
                    "type": "invalid_request_error",
                }
            },
        ),
        Reply(body=completion("It is a rocker with arrows up and down, one paddle.")),
        Reply(body=completion("again plain")),
    )
    with make(stub) as c, caplog.at_level(logging.WARNING):
        out = c.complete("x", [image], schema=SwitchAffordance.json_schema())
        assert out.startswith("It is a rocker")
        assert c.complete("y", [image], schema=SwitchAffordance.json_schema()) == "again plain"
    assert "response_format" in stub.seen[0].body
    assert "response_format" not in stub.seen[1].body
    assert "JSON Schema" in stub.seen[1].body["messages"][0]["content"][0]["text"]
    assert "response_format" not in stub.seen[2].body  # remembered per client
    assert len(stub.seen) == 3
    assert "falling back" in caplog.text


def test_429_retry_after_honoured(stub: StubServer, image: np.ndarray) -> None:
    stub.reply(
        Reply(429, {"error": {"message": "slow down"}}, {"Retry-After": "0.02"}),
        Reply(body=completion("done")),
    )
    sleeps: list[float] = []
    with make(stub, sleeps) as c:
        assert c.complete("x", [image]) == "done"
    assert sleeps == [pytest.approx(0.02)]
    assert len(stub.seen) == 2


@pytest.mark.parametrize(
    ("headers", "expect_header"),
    [
        ({"retry-after-ms": "7"}, 0.007),
        ({"Retry-After": "120"}, None),  # above 60 s: ignored, backoff used
        ({"Retry-After": "-1"}, None),
        ({"Retry-After": "nan"}, None),
        ({"Retry-After": "garbage"}, None),
    ],
    ids=["ms", "too-long", "negative", "nan", "garbage"],
)
def test_retry_after_variants(
    stub: StubServer, image: np.ndarray, headers: dict[str, str], expect_header: float | None
) -> None:
    stub.reply(Reply(429, {"error": {"message": "x"}}, headers), Reply())
    sleeps: list[float] = []
    with make(stub, sleeps) as c:
        c.complete("x", [image])
    assert len(sleeps) == 1
    if expect_header is None:
        assert 0.00075 <= sleeps[0] <= 0.001  # 0.001 · (1 − 0.25·U)
    else:
        assert sleeps[0] == pytest.approx(expect_header)


def test_500_then_200(stub: StubServer, image: np.ndarray) -> None:
    stub.reply(
        Reply(500, {"error": {"message": "boom"}}),
        Reply(503, "oops"),
        Reply(body=completion("fine")),
    )
    sleeps: list[float] = []
    with make(stub, sleeps) as c:
        assert c.complete("x", [image]) == "fine"
    assert len(sleeps) == 2
    assert sleeps[1] > sleeps[0]  # exponential: 0.001·(..), then 0.002·(..)


def test_retries_exhausted_keeps_status_and_body(stub: StubServer, image: np.ndarray) -> None:
    stub.default = Reply(
        502, {"error": {"message": "bad gateway upstream"}}, {"x-request-id": "req-42"}
    )
    sleeps: list[float] = []
    with make(stub, sleeps, max_retries=2) as c, pytest.raises(VLMError) as info:
        c.complete("x", [image])
    assert info.value.status_code == 502
    assert "bad gateway upstream" in str(info.value)
    assert "req-42" in str(info.value)
    assert info.value.body is not None
    assert "bad gateway" in info.value.body
    assert len(stub.seen) == 3
    assert len(sleeps) == 2
    assert not isinstance(info.value, VLMResponseError)


@pytest.mark.parametrize("status", [400, 404, 422])
def test_non_retryable_4xx(stub: StubServer, image: np.ndarray, status: int) -> None:
    stub.default = Reply(status, {"error": {"message": "nope"}})
    with make(stub) as c, pytest.raises(VLMError) as info:
        c.complete("x", [image])
    assert info.value.status_code == status
    assert len(stub.seen) == 1


def test_x_should_retry_header(stub: StubServer, image: np.ndarray) -> None:
    stub.reply(Reply(400, {"error": {"message": "retry me"}}, {"x-should-retry": "true"}), Reply())
    with make(stub) as c:
        assert c.complete("x", [image]) == "ok"
    stub.reply(Reply(503, {"error": {"message": "no"}}, {"x-should-retry": "false"}))
    with make(stub) as c, pytest.raises(VLMError):
        c.complete("x", [image])
    assert len(stub.seen) == 3


def test_slow_response_times_out(stub: StubServer, image: np.ndarray) -> None:
    stub.default = Reply(body=completion("late"), delay_s=0.5)
    sleeps: list[float] = []
    with (
        make(stub, sleeps, timeout_s=0.1, max_retries=1) as c,
        pytest.raises(VLMTimeoutError) as info,
    ):
        c.complete("x", [image])
    assert "0.1 s" in str(info.value)
    assert len(sleeps) == 1  # one retry after the first timeout


def test_connection_refused_is_vlm_error(image: np.ndarray) -> None:
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    sleeps: list[float] = []
    c = OpenAICompatibleClient(
        base_url=f"http://127.0.0.1:{port}/v1",
        model="m",
        api_key="k",
        config=VLMClientConfig(backoff_initial_s=0.001),
        sleep=sleeps.append,
    )
    with c, pytest.raises(VLMError) as info:
        c.complete("x", [image])
    assert "could not reach" in str(info.value)
    assert len(sleeps) == 2


@pytest.mark.parametrize(
    ("reply", "fragment"),
    [
        (Reply(body="{not json"), "not JSON"),
        (Reply(body={"choices": []}), "no choices"),
        (Reply(body={"id": "x"}), "no choices"),
        (Reply(body=completion("partial", finish_reason="length")), "finish_reason 'length'"),
        (Reply(body=completion(None, refusal="I can't help with that.")), "refused"),
        (Reply(body=completion("")), "empty content"),
        (Reply(body=completion(None)), "empty content"),
        (Reply(body=completion("x", finish_reason="content_filter")), "content filter"),
        (Reply(body=[1, 2]), "not a JSON object"),
    ],
    ids=[
        "malformed-json",
        "empty-choices",
        "no-choices-key",
        "length",
        "refusal",
        "empty",
        "null",
        "filter",
        "list",
    ],
)
def test_unusable_answers(stub: StubServer, image: np.ndarray, reply: Reply, fragment: str) -> None:
    stub.reply(reply)
    with make(stub) as c, pytest.raises(VLMResponseError) as info:
        c.complete("x", [image])
    assert fragment in str(info.value)
    assert len(stub.seen) == 1  # an answer is not retried by the client


def test_content_parts_are_joined(stub: StubServer, image: np.ndarray) -> None:
    stub.reply(
        Reply(body=completion([{"type": "text", "text": "a"}, {"type": "text", "text": "b"}]))
    )
    with make(stub) as c:
        assert c.complete("x", [image]) == "ab"


def test_missing_key_for_openai_is_clear(
    monkeypatch: pytest.MonkeyPatch, image: np.ndarray
) -> None:
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    c = OpenAICompatibleClient(model="gpt-4o")
    with c, pytest.raises(VLMError) as info:
        c.complete("x", [image])
    assert "OPENAI_API_KEY" in str(info.value)
    assert "api_key=" in str(info.value)


def test_401_without_key_says_how_to_set_it(
    stub: StubServer, monkeypatch: pytest.MonkeyPatch, image: np.ndarray
) -> None:
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    stub.reply(Reply(401, {"error": {"message": "Missing bearer token"}}))
    with make(stub, api_key=None) as c, pytest.raises(VLMError) as info:
        c.complete("x", [image])
    assert info.value.status_code == 401
    assert "OPENAI_API_KEY" in str(info.value)
    assert "authorization" not in stub.seen[0].headers


def test_key_from_env_and_redacted(
    stub: StubServer,
    monkeypatch: pytest.MonkeyPatch,
    image: np.ndarray,
    caplog: pytest.LogCaptureFixture,
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", "sk-from-env-123")
    stub.reply(Reply(500, "x"), Reply())
    with caplog.at_level(logging.DEBUG), make(stub, api_key=None) as c:
        assert "sk-from-env" not in repr(c)
        assert "**********" in repr(c)
        c.complete("x", [image])
    assert stub.seen[0].headers["authorization"] == "Bearer sk-from-env-123"
    assert "sk-from-env" not in caplog.text
    with make(stub, api_key=SecretStr("sk-secretstr")) as c2:
        assert "sk-secretstr" not in repr(c2)


def test_azure_style_api_key_header(stub: StubServer, image: np.ndarray) -> None:
    stub.reply(Reply())
    with make(stub, auth="api-key") as c:
        c.complete("x", [image])
    assert stub.seen[0].headers["api-key"] == "sk-test-secret"
    assert "authorization" not in stub.seen[0].headers


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((8, 8, 3), np.float32),
        np.zeros((8, 8), np.uint8),
        np.zeros((8, 8, 4), np.uint8),
        [[1, 2, 3]],
        np.zeros((0, 5, 3), np.uint8),
    ],
    ids=["float", "gray", "rgba", "list", "empty"],
)
def test_bad_image_is_invalid_input(stub: StubServer, bad: Any) -> None:
    with make(stub) as c, pytest.raises(InvalidInputError) as info:
        c.complete("x", [bad])
    assert "images[0]" in str(info.value)
    assert not stub.seen


def test_bad_arguments(stub: StubServer, image: np.ndarray) -> None:
    with pytest.raises(InvalidInputError) as err:
        OpenAICompatibleClient(base_url="localhost:8000", model="m")
    assert err.value.argument == "base_url"
    with pytest.raises(InvalidInputError, match="timeout_s"):
        OpenAICompatibleClient(base_url=stub.url, model="m", config=VLMClientConfig(timeout_s=0))
    with make(stub) as c:
        with pytest.raises(InvalidInputError) as err:
            c.complete("x", image)  # a bare array, not a list
        assert err.value.argument == "images"
        with pytest.raises(InvalidInputError) as err:
            c.complete("", [image])
        assert err.value.argument == "prompt"
        with pytest.raises(InvalidInputError) as err:
            c.complete("x", [image], schema="json")  # type: ignore[arg-type]
        assert err.value.argument == "schema"


@pytest.mark.parametrize("cls", [OpenAICompatibleClient, AsyncOpenAICompatibleClient])
@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"config": {"timeout_s": 5.0}}, "config"),
        ({"config": None}, "config"),
        ({"config": SwitchAffordance}, "config"),
        ({"model": ""}, "model"),
        ({"model": 3}, "model"),
        ({"base_url": 8000}, "base_url"),
        ({"base_url": "ftp://host/v1"}, "base_url"),
        ({"api_key": 123}, "api_key"),
    ],
    ids=[
        "dict-config",
        "none-config",
        "class-config",
        "empty-model",
        "int-model",
        "int-url",
        "ftp-url",
        "int-key",
    ],
)
def test_bad_constructor_arguments_name_the_argument(
    stub: StubServer, cls: type, kwargs: dict[str, Any], argument: str
) -> None:
    args: dict[str, Any] = {"base_url": stub.url, "model": "m", "api_key": "k", **kwargs}
    with pytest.raises(InvalidInputError) as info:
        cls(**args)
    assert info.value.argument == argument


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("timeout_s", 0),
        ("timeout_s", float("nan")),
        ("connect_timeout_s", -1.0),
        ("max_retries", -1),
        ("max_retries", 11),
        ("backoff_initial_s", -0.1),
        ("backoff_max_s", -1.0),
        ("max_retry_after_s", -1.0),
        ("max_image_side", 8),
        ("max_image_side", 10_000),
        ("image_format", "gif"),
        ("detail", "medium"),
        ("temperature", -0.5),
        ("max_tokens", 0),
        ("max_tokens_field", "tokens"),
        ("auth", "basic"),
        ("max_concurrency", 0),
        ("max_concurrency", 65),
        ("api_key_env", ""),
    ],
)
def test_config_rejects_impossible_values(field: str, value: Any) -> None:
    with pytest.raises(InvalidInputError, match=field):
        VLMClientConfig(**{field: value})


def test_config_forbids_unknown_fields_and_is_frozen() -> None:
    with pytest.raises(InvalidInputError, match="Extra inputs"):
        VLMClientConfig(base_url="http://x/v1")  # type: ignore[call-arg]
    cfg = VLMClientConfig()
    with pytest.raises(InvalidInputError, match="frozen"):
        cfg.timeout_s = 1.0  # type: ignore[misc]


def test_injected_http_client_not_closed(stub: StubServer, image: np.ndarray) -> None:
    stub.reply(Reply(), Reply())
    http = httpx.Client()
    with make(stub, http_client=http) as c:
        c.complete("x", [image])
    assert not http.is_closed
    http.close()


def test_default_config_and_short_signatures(stub: StubServer, image: np.ndarray) -> None:
    for cls in (OpenAICompatibleClient, AsyncOpenAICompatibleClient):
        params = inspect.signature(cls.__init__).parameters
        assert list(params)[1:5] == ["base_url", "model", "api_key", "config"]
        assert len(params) - 1 <= 10
        assert params["config"].default == VLMClientConfig()
    stub.reply(Reply())
    with OpenAICompatibleClient(base_url=stub.url, model="m", api_key="k") as c:
        assert c.config == VLMClientConfig()
        assert c.base_url == stub.url
        c.complete("x", [image])
    body = stub.seen[0].body
    assert body["temperature"] == 0.0
    assert body["max_tokens"] == 300
    assert "seed" not in body
    assert body["messages"][0]["content"][1]["image_url"]["detail"] == "low"


def test_config_is_used(stub: StubServer, image: np.ndarray) -> None:
    cfg = VLMClientConfig(max_retries=0, max_tokens_field="max_completion_tokens", seed=7)
    stub.reply(Reply())
    c = OpenAICompatibleClient(base_url=stub.url, model="cfg-model", api_key="k", config=cfg)
    with c:
        c.complete("x", [image])
    assert c.config is cfg
    body = stub.seen[0].body
    assert body["model"] == "cfg-model"
    assert body["max_completion_tokens"] == 300
    assert "max_tokens" not in body
    assert body["seed"] == 7
    assert VLMClientConfig.model_validate_json(cfg.model_dump_json()) == cfg


def test_complete_many_bounded_concurrency(stub: StubServer, image: np.ndarray) -> None:
    stub.default = Reply(body=completion("same"), delay_s=0.15)
    with make(stub, max_concurrency=2) as c:
        out = c.complete_many([VLMRequest(f"p{i}", [image]) for i in range(6)])
    assert out == ["same"] * 6
    assert stub.max_in_flight == 2
    assert sorted(s.body["messages"][0]["content"][0]["text"] for s in stub.seen) == [
        f"p{i}" for i in range(6)
    ]


def test_complete_many_errors(stub: StubServer, image: np.ndarray) -> None:
    stub.reply(
        Reply(body=completion("a")),
        Reply(400, {"error": {"message": "bad"}}),
        Reply(body=completion("c")),
    )
    with make(stub) as c:
        out = complete_many(c, [("x", [image])] * 3, max_concurrency=1, return_exceptions=True)
    assert out[0] == "a"
    assert out[2] == "c"
    assert isinstance(out[1], VLMError)
    stub.reply(Reply(400, {"error": {"message": "bad"}}))
    with make(stub) as c, pytest.raises(VLMError):
        complete_many(c, [("x", [image])], max_concurrency=1)
    with pytest.raises(InvalidInputError) as err:
        complete_many(c, ["nope"])  # type: ignore[list-item]
    assert err.value.argument == "requests"


def test_async_client(stub: StubServer, image: np.ndarray) -> None:
    stub.reply(Reply(429, {"error": {"message": "x"}}, {"retry-after-ms": "1"}))
    stub.default = Reply(body=completion(GOOD), delay_s=0.15)
    sleeps: list[float] = []

    async def fake_sleep(s: float) -> None:
        sleeps.append(s)

    async def main() -> list[Any]:
        async with AsyncOpenAICompatibleClient(
            base_url=stub.url,
            model="m",
            api_key="k",
            config=VLMClientConfig(max_concurrency=3),
            sleep=fake_sleep,
        ) as c:
            first = await c.complete("x", [image], schema=SwitchAffordance.json_schema())
            rest = await c.complete_many([("y", [image])] * 6)
            return [first, *rest]

    out = asyncio.run(main())
    assert out == [GOOD] * 7
    assert sleeps == [pytest.approx(0.001)]
    assert 2 <= stub.max_in_flight <= 3


def test_async_timeout(stub: StubServer, image: np.ndarray) -> None:
    stub.default = Reply(delay_s=0.5)

    async def nosleep(s: float) -> None:
        return None

    async def main() -> None:
        async with AsyncOpenAICompatibleClient(
            base_url=stub.url,
            model="m",
            api_key="k",
            config=VLMClientConfig(timeout_s=0.1, max_retries=0),
            sleep=nosleep,
        ) as c:
            await c.complete("x", [image])

    with pytest.raises(VLMTimeoutError):
        asyncio.run(main())


def test_acomplete_many_generic() -> None:
    class Echo:
        async def complete(self, prompt: str, images: Any, *, schema: Any = None) -> str:
            await asyncio.sleep(0)
            return prompt[::-1]

    out = asyncio.run(acomplete_many(Echo(), [("ab", []), ("cd", [])], max_concurrency=1))
    assert out == ["ba", "dc"]


def test_predict_affordance_end_to_end_reask(stub: StubServer, image: np.ndarray) -> None:
    bad = '{"switch_type": "lever", "button_count": 1, "arrangement": "single", "symbol_hint": "none"}'
    stub.reply(Reply(body=completion(bad)), Reply(body=completion(GOOD)))
    with make(stub) as c:
        aff = predict_affordance(c, image).affordance
    assert aff.switch_type == "rocker"
    assert aff.symbol_hint == "top_bottom"
    assert len(stub.seen) == 2
    second = stub.seen[1].body["messages"][0]["content"][0]["text"]
    assert "previous answer could not be used" in second
    json.dumps(stub.seen[1].body)  # serialisable


# -- redirects: never followed, whatever the caller's client says --------------------------------
@pytest.fixture
def other() -> Iterator[StubServer]:
    """A second stub: another origin (another port)."""
    server = StubServer()
    server.thread.start()
    try:
        yield server
    finally:
        server.httpd.shutdown()
        server.httpd.server_close()
        server.thread.join(timeout=5)


def _complete_either(
    flavour: str, url: str, image: np.ndarray, cfg: VLMClientConfig, key: str
) -> None:
    """One request through a caller-supplied client that follows redirects (sync or async)."""
    if flavour == "sync":
        with (
            httpx.Client(follow_redirects=True) as http,
            OpenAICompatibleClient(
                base_url=url, model="m", api_key=key, config=cfg, http_client=http
            ) as c,
        ):
            c.complete("x", [image])
        return

    async def main() -> None:
        async with httpx.AsyncClient(follow_redirects=True) as http:
            c = AsyncOpenAICompatibleClient(
                base_url=url, model="m", api_key=key, config=cfg, http_client=http
            )
            await c.complete("x", [image])

    asyncio.run(main())


@pytest.mark.parametrize("flavour", ["sync", "async"])
@pytest.mark.parametrize("auth", ["bearer", "api-key"])
@pytest.mark.parametrize("status", [301, 302, 303, 307, 308])
def test_cross_origin_redirect_refused_and_key_stays_put(
    stub: StubServer,
    other: StubServer,
    image: np.ndarray,
    flavour: str,
    auth: Literal["bearer", "api-key"],
    status: int,
) -> None:
    stub.default = Reply(status, "", {"Location": other.url + "/chat/completions"})
    other.default = Reply()
    cfg = VLMClientConfig(auth=auth, max_retries=2, backoff_initial_s=0.001)
    with pytest.raises(VLMError) as info:
        _complete_either(flavour, stub.url, image, cfg, "sk-test-secret")
    assert info.value.status_code == status
    assert "redirect" in str(info.value)
    assert other.url.split("//")[1].split("/")[0] in str(info.value)  # says where it pointed
    assert other.seen == []  # nothing, let alone the key, reached the other origin
    assert len(stub.seen) == 1  # a redirect is not retried


@pytest.mark.parametrize("flavour", ["sync", "async"])
def test_redirect_loop_is_a_typed_error(stub: StubServer, image: np.ndarray, flavour: str) -> None:
    stub.default = Reply(302, "", {"Location": stub.url + "/chat/completions"})
    with pytest.raises(VLMError) as info:
        _complete_either(flavour, stub.url, image, VLMClientConfig(), "sk-test-secret")
    assert not isinstance(info.value.__cause__, httpx.TooManyRedirects)
    assert info.value.status_code == 302
    assert len(stub.seen) == 1


def test_redirect_message_hides_credentials_in_location(
    stub: StubServer, image: np.ndarray
) -> None:
    stub.reply(Reply(307, "", {"Location": "https://u:hunter2hunter2@evil.example/v1?key=abc"}))
    with make(stub) as c, pytest.raises(VLMError) as info:
        c.complete("x", [image])
    assert "evil.example" in str(info.value)
    assert "hunter2" not in str(info.value)
    assert "key=abc" not in str(info.value)


# -- secrets: scrubbed from every text the client builds ------------------------------------------
SECRET = "Zx9/Secret+Key=42abcdef"  # not sk-shaped: the exact key must be scrubbed, not a pattern
SECRET_FORMS = (SECRET, quote(SECRET, safe=""), quote_plus(SECRET), "Zx9/Secret+Key")


def _echo_replies() -> list[Reply]:
    echoed = (
        f"invalid key {SECRET}; url-quoted {quote(SECRET, safe='')}; "
        f"header Authorization: Bearer {SECRET}; api-key: {SECRET}"
    )
    return [
        Reply(500, echoed),  # retried, then the 401
        Reply(401, {"error": {"message": echoed}}),
    ]


def _assert_no_secret(err: BaseException, logs: str) -> None:
    texts = [str(err), repr(err), str(getattr(err, "body", "")), str(getattr(err, "raw", "")), logs]
    for text in texts:
        for form in SECRET_FORMS:
            assert form not in text, text


@pytest.mark.parametrize("auth", ["bearer", "api-key"])
def test_key_echoed_in_error_body_is_scrubbed(
    stub: StubServer,
    image: np.ndarray,
    caplog: pytest.LogCaptureFixture,
    auth: str,
) -> None:
    stub.reply(*_echo_replies())
    with caplog.at_level(logging.DEBUG), make(stub, api_key=SECRET, auth=auth) as c:
        with pytest.raises(VLMError) as info:
            c.complete("x", [image])
        assert SECRET not in repr(c)
    assert info.value.status_code == 401
    assert "invalid key **********" in str(info.value)  # still says what the server said
    _assert_no_secret(info.value, caplog.text)
    assert len(stub.seen) == 2


def test_key_echoed_in_a_response_header_stays_out_of_transport_logs(
    stub: StubServer, image: np.ndarray, caplog: pytest.LogCaptureFixture
) -> None:
    # httpcore's DEBUG records print response headers verbatim
    stub.reply(Reply(headers={"x-debug-key": SECRET, "x-auth": f"Bearer {SECRET}"}))
    with caplog.at_level(logging.DEBUG), make(stub, api_key=SECRET) as c:
        c.complete("x", [image])
    transport = [r for r in caplog.records if r.name.startswith(("httpcore", "httpx"))]
    assert any("x-debug-key" in r.getMessage() for r in transport)  # the header was logged
    assert SECRET not in caplog.text


def test_key_echoed_in_answers_is_scrubbed(
    stub: StubServer, image: np.ndarray, caplog: pytest.LogCaptureFixture
) -> None:
    stub.reply(
        Reply(body=completion(None, refusal=f"I will not use {SECRET}")),
        Reply(body=f"not json {SECRET}"),
        Reply(body=completion(f"the key is {SECRET}", finish_reason="length")),
        Reply(body=completion(f"schema-less {SECRET}")),
    )
    errors: list[VLMError] = []
    with caplog.at_level(logging.DEBUG), make(stub, api_key=SECRET) as c:
        for _ in range(3):
            with pytest.raises(VLMResponseError) as info:
                c.complete("x", [image])
            errors.append(info.value)
        assert SECRET not in c.complete("x", [image])
    for err in errors:
        _assert_no_secret(err, caplog.text)


def test_async_key_echo_is_scrubbed(
    stub: StubServer, image: np.ndarray, caplog: pytest.LogCaptureFixture
) -> None:
    stub.reply(*_echo_replies())

    async def nosleep(s: float) -> None:
        return None

    async def main() -> None:
        async with AsyncOpenAICompatibleClient(
            base_url=stub.url,
            model="m",
            api_key=SECRET,
            config=VLMClientConfig(auth="api-key"),
            sleep=nosleep,
        ) as c:
            await c.complete("x", [image])

    with caplog.at_level(logging.DEBUG), pytest.raises(VLMError) as info:
        asyncio.run(main())
    _assert_no_secret(info.value, caplog.text)


def test_bearer_tokens_and_sk_keys_scrubbed_even_when_not_ours(
    stub: StubServer, image: np.ndarray
) -> None:
    leak = "proxy said Authorization: Bearer tok_0123456789abcdef and sk-abcdefghijklmnopqrstuvwx"
    stub.reply(Reply(400, {"error": {"message": leak}}))
    with make(stub) as c, pytest.raises(VLMError) as info:
        c.complete("x", [image])
    assert "tok_0123456789abcdef" not in str(info.value)
    assert "abcdefghijklmnopqrstuvwx" not in str(info.value)
    assert "abcdefghijklmnopqrstuvwx" not in str(info.value.body)


def test_key_with_control_characters_refused_without_echo() -> None:
    with pytest.raises(InvalidInputError) as info:
        OpenAICompatibleClient(base_url="http://127.0.0.1:1/v1", model="m", api_key="abc\r\nX: 1")
    assert info.value.argument == "api_key"
    assert "abc" not in str(info.value)


def test_url_credentials_hidden_in_repr_and_errors(image: np.ndarray) -> None:
    url = "http://user:pa55word-long@127.0.0.1:1/v1"
    c = OpenAICompatibleClient(
        base_url=url, model="m", api_key="k", config=VLMClientConfig(max_retries=0)
    )
    with c, pytest.raises(VLMError) as info:
        c.complete("x", [image])
    assert "pa55word" not in repr(c)
    assert "pa55word" not in str(info.value)
    assert c.base_url == url  # the property still returns what was passed


def test_key_echoed_in_a_header_stays_out_of_errors_and_our_logs(
    stub: StubServer, image: np.ndarray, caplog: pytest.LogCaptureFixture
) -> None:
    """The request id is quoted in errors: scrubbed too. (httpcore's own DEBUG trace prints
    response headers verbatim; that logger is not ours, so only ours and httpx's are checked.)"""
    stub.reply(Reply(400, {"error": {"message": "no"}}, {"x-request-id": f"req-{SECRET}"}))
    with (
        caplog.at_level(logging.DEBUG),
        make(stub, api_key=SECRET) as c,
        pytest.raises(VLMError) as info,
    ):
        c.complete("x", [image])
    assert "req-**********" in str(info.value)
    ours = "\n".join(r.getMessage() for r in caplog.records if not r.name.startswith("httpcore"))
    _assert_no_secret(info.value, ours)
