"""VLM transport: the :class:`VLMClient` Protocol and an OpenAI-compatible client on httpx.

The clients only move text: they send a prompt and RGB images and return the answer's content.
Parsing lives in :mod:`spotlight.affordance.parse`. Any server speaking OpenAI Chat Completions
works (OpenAI, Azure-style base URLs, vLLM, Ollama ``/v1``, LM Studio, llama.cpp ``llama-server``);
see ``docs/vlm-servers.md``.

Behaviour of :class:`OpenAICompatibleClient` (and its async twin):

* images are checked ((H, W, 3) uint8 RGB), resized so the long side is ``max_image_side``
  (aspect kept) and sent as base64 data URLs whose MIME type matches the encoded bytes;
* with ``schema`` it asks for ``response_format: json_schema`` (strict) and checks the answer
  against the schema; if the server rejects ``response_format`` it falls back, once per client,
  to plain text with the schema spelled out in the prompt (the answer is then returned unchecked
  for the parsers to read);
* timeouts: ``connect_timeout_s`` to connect and ``timeout_s`` for the whole attempt;
* retries (``max_retries``, default 2) on 408/409/429/5xx, connection errors and timeouts, with
  exponential backoff and jitter (``0.5·2ⁿ`` s capped at 8 s) or the server's ``Retry-After`` /
  ``retry-after-ms`` when it lies in (0, 60] s;
* errors: :class:`~spotlight.errors.VLMTimeoutError`, :class:`~spotlight.errors.VLMError`
  (status and body excerpt; for 401/403 a hint on how to set the key) and
  :class:`~spotlight.errors.VLMResponseError` (malformed body, no choices, refusal,
  ``finish_reason == "length"``, empty content, schema-invalid JSON);
* the API key comes from ``api_key`` or the ``OPENAI_API_KEY`` environment variable, is held as
  a :class:`pydantic.SecretStr`, never logged, and redacted in ``repr``.
"""

from __future__ import annotations

import asyncio
import logging
import os
import threading
import time
from collections.abc import Awaitable, Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Literal, NamedTuple, Protocol, TypeAlias, runtime_checkable
from urllib.parse import urlsplit

import httpx
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, SecretStr

from spotlight._checks import check_positive
from spotlight._typing import ImageU8
from spotlight.affordance import _http as proto
from spotlight.affordance._images import (
    ImageFormat,
    check_rgb,
    data_url,
    encode_image,
    resize_long_side,
)
from spotlight.errors import InvalidInputError, VLMError, VLMResponseError, VLMTimeoutError

__all__ = [
    "AsyncOpenAICompatibleClient",
    "AsyncVLMClient",
    "DEFAULT_BASE_URL",
    "OpenAICompatibleClient",
    "VLMClient",
    "VLMClientConfig",
    "VLMRequest",
    "acomplete_many",
    "complete_many",
]

logger = logging.getLogger(__name__)

DEFAULT_BASE_URL = "https://api.openai.com/v1"
_KEY_REQUIRED_HOSTS = ("api.openai.com", ".openai.azure.com", "api.groq.com", "openrouter.ai")
_MAX_BODY_BYTES = 16 * 1024 * 1024

Detail: TypeAlias = Literal["low", "high", "auto"]


@runtime_checkable
class VLMClient(Protocol):
    """Anything that answers a prompt about images with text (transport only)."""

    def complete(
        self, prompt: str, images: Sequence[ImageU8], *, schema: Mapping[str, Any] | None = None
    ) -> str:
        """Answer ``prompt`` about ``images`` ((H, W, 3) uint8 RGB each); ``schema`` asks for JSON."""
        ...


@runtime_checkable
class AsyncVLMClient(Protocol):
    """The async variant of :class:`VLMClient`."""

    async def complete(
        self, prompt: str, images: Sequence[ImageU8], *, schema: Mapping[str, Any] | None = None
    ) -> str:
        """Answer ``prompt`` about ``images``; ``schema`` asks for JSON."""
        ...


class VLMRequest(NamedTuple):
    """One prompt with its images, for :func:`complete_many`."""

    prompt: str
    images: Sequence[ImageU8]


class VLMClientConfig(BaseModel):
    """Settings of :class:`OpenAICompatibleClient` (everything but the secret key and injected objects).

    Field names and defaults equal the client's keyword arguments; ``OpenAICompatibleClient.from_config``
    builds a client. The key is never part of the config: pass it or set ``api_key_env``.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    base_url: str = DEFAULT_BASE_URL
    model: str = "gpt-4o"
    api_key_env: str = "OPENAI_API_KEY"
    timeout_s: float = Field(default=60.0, gt=0)
    connect_timeout_s: float = Field(default=5.0, gt=0)
    max_retries: int = Field(default=2, ge=0, le=10)
    backoff_initial_s: float = Field(default=0.5, ge=0)
    backoff_max_s: float = Field(default=8.0, ge=0)
    max_retry_after_s: float = Field(default=60.0, ge=0)
    max_image_side: int = Field(default=512, ge=16, le=4096)
    upscale: bool = True
    image_format: ImageFormat = "png"
    detail: Detail | None = "low"
    temperature: float | None = 0.0
    max_tokens: int | None = Field(default=300, ge=1)
    max_tokens_field: Literal["max_tokens", "max_completion_tokens"] = "max_tokens"
    seed: int | None = None
    structured_output: bool = True
    auth: Literal["bearer", "api-key"] = "bearer"
    max_concurrency: int = Field(default=4, ge=1, le=64)


class _Settings:
    """Validated settings plus the request-building logic shared by both clients."""

    def __init__(self, cfg: VLMClientConfig, api_key: str | SecretStr | None) -> None:
        self.cfg = cfg
        if api_key is None:
            env = os.environ.get(cfg.api_key_env, "").strip()
            self.api_key: SecretStr | None = SecretStr(env) if env else None
        elif isinstance(api_key, SecretStr):
            self.api_key = api_key if api_key.get_secret_value() else None
        elif isinstance(api_key, str):
            self.api_key = SecretStr(api_key) if api_key.strip() else None
        else:
            raise InvalidInputError(
                f"api_key: expected str or SecretStr, got {type(api_key).__name__}",
                argument="api_key",
            )
        parts = urlsplit(cfg.base_url)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise InvalidInputError(
                f"base_url: expected an http(s) URL such as {DEFAULT_BASE_URL!r}, got {cfg.base_url!r}",
                argument="base_url",
            )
        self.url = cfg.base_url.rstrip("/") + "/chat/completions"
        self.host = parts.hostname or ""
        self.structured_ok = cfg.structured_output
        self.lock = threading.Lock()

    def repr(self, cls: str) -> str:
        key = "**********" if self.api_key is not None else "None"
        return f"{cls}(base_url={self.cfg.base_url!r}, model={self.cfg.model!r}, api_key={key})"

    def timeout(self) -> httpx.Timeout:
        c = self.cfg
        return httpx.Timeout(c.timeout_s, connect=min(c.connect_timeout_s, c.timeout_s))

    def headers(self) -> dict[str, str]:
        h = {"Content-Type": "application/json", "Accept": "application/json"}
        if self.api_key is not None:
            secret = self.api_key.get_secret_value()
            if self.cfg.auth == "bearer":
                h["Authorization"] = f"Bearer {secret}"
            else:
                h["api-key"] = secret
        return h

    def require_key(self) -> None:
        if self.api_key is None and any(
            self.host == h or (h.startswith(".") and self.host.endswith(h))
            for h in _KEY_REQUIRED_HOSTS
        ):
            raise VLMError(
                f"{self.cfg.base_url} needs an API key and none is set: pass "
                f"api_key=... to the client or set the {self.cfg.api_key_env} environment variable"
            )

    def image_urls(self, images: Sequence[ImageU8]) -> list[str]:
        if isinstance(images, np.ndarray) or not isinstance(images, Sequence):
            raise InvalidInputError(
                "images: expected a sequence of (H, W, 3) uint8 RGB arrays (wrap one image in a list)",
                argument="images",
            )
        urls = []
        for i, img in enumerate(images):
            rgb = check_rgb(f"images[{i}]", img)
            small = resize_long_side(rgb, self.cfg.max_image_side, upscale=self.cfg.upscale)
            mime, data = encode_image(small, image_format=self.cfg.image_format)
            urls.append(data_url(mime, data))
        return urls

    def body(
        self, prompt: str, urls: list[str], schema: Mapping[str, Any] | None, structured: bool
    ) -> dict[str, Any]:
        c = self.cfg
        text = prompt if schema is None or structured else prompt + proto.schema_instruction(schema)
        return proto.build_body(
            model=c.model,
            prompt=text,
            image_urls=urls,
            detail=c.detail,
            temperature=c.temperature,
            max_tokens=c.max_tokens,
            max_tokens_field=c.max_tokens_field,
            seed=c.seed,
            schema=schema if structured else None,
        )

    def status_error(self, status: int, text: str, headers: Mapping[str, str]) -> VLMError:
        return proto.status_error(
            status,
            text,
            base_url=self.cfg.base_url,
            has_key=self.api_key is not None,
            api_key_env=self.cfg.api_key_env,
            request_id=headers.get("x-request-id"),
        )

    def delay(self, attempt: int, headers: Mapping[str, str] | None, jitter: float) -> float:
        c = self.cfg
        return proto.retry_delay(
            attempt,
            headers,
            initial_s=c.backoff_initial_s,
            max_s=c.backoff_max_s,
            max_retry_after_s=c.max_retry_after_s,
            jitter=jitter,
        )

    def finish(
        self, text: str, schema: Mapping[str, Any] | None, structured: bool, status: int
    ) -> str:
        if schema is not None and structured:
            proto.check_structured(text, schema, status_code=status)
        return text

    def fall_back(self, status: int, text: str) -> bool:
        """Whether to retry without ``response_format`` (and remember that the server lacks it)."""
        if not proto.looks_like_schema_rejection(status, text):
            return False
        with self.lock:
            if self.structured_ok:
                logger.warning(
                    "%s rejected response_format json_schema (HTTP %d); falling back to plain text",
                    self.cfg.base_url,
                    status,
                )
            self.structured_ok = False
        return True


class _DeadlineError(Exception):
    """The per-attempt total timeout passed while reading the body."""


def _check_prompt(prompt: Any) -> str:
    if not isinstance(prompt, str) or not prompt.strip():
        raise InvalidInputError("prompt: expected a non-empty str", argument="prompt")
    return prompt


def _check_schema(schema: Any) -> Mapping[str, Any] | None:
    if schema is not None and not isinstance(schema, Mapping):
        raise InvalidInputError(
            f"schema: expected a JSON Schema mapping or None, got {type(schema).__name__}",
            argument="schema",
        )
    return schema


_Outcome: TypeAlias = tuple[int, str, Mapping[str, str]]


class OpenAICompatibleClient:
    """A synchronous client for any OpenAI Chat Completions server.

    Args:
        base_url: API root, e.g. ``https://api.openai.com/v1``, ``http://localhost:11434/v1``.
        model: Model name as the server knows it.
        api_key: Secret key (str or ``SecretStr``); default: the ``api_key_env`` variable.
            Local servers usually need none.
        api_key_env: Environment variable read when ``api_key`` is None.
        timeout_s: Seconds one attempt may take in total (connect, send, wait, read).
        connect_timeout_s: Seconds to establish the connection.
        max_retries: Retries after the first attempt (transient statuses, connection errors, timeouts).
        backoff_initial_s: First backoff delay; doubles per retry.
        backoff_max_s: Backoff cap.
        max_retry_after_s: Largest server ``Retry-After`` that is honoured.
        max_image_side: Images are resized so their longer side has this many pixels.
        upscale: Also enlarge smaller images to ``max_image_side``.
        image_format: ``"png"`` (lossless) or ``"jpeg"``.
        detail: OpenAI ``image_url.detail`` (``"low"``, ``"high"``, ``"auto"``) or None to omit it.
        temperature: Sampling temperature, None to omit.
        max_tokens: Answer token limit, None to omit.
        max_tokens_field: ``"max_tokens"`` or ``"max_completion_tokens"`` (newer OpenAI models).
        seed: Optional sampling seed sent to the server.
        structured_output: Send ``response_format`` when a schema is given.
        auth: ``"bearer"`` (``Authorization: Bearer``) or ``"api-key"`` (Azure's header).
        max_concurrency: Requests in flight in :meth:`complete_many`.
        http_client: An ``httpx.Client`` to use (tests, proxies, custom TLS); not closed by :meth:`close`.
        sleep: Function used to wait between retries (tests inject a fast one).
        rng: Generator for the backoff jitter.

    Raises:
        InvalidInputError: For a malformed ``base_url`` or bad settings.

    Example:
        >>> client = OpenAICompatibleClient(base_url="http://localhost:11434/v1", model="llava",
        ...                                 api_key="not-needed")
        >>> client
        OpenAICompatibleClient(base_url='http://localhost:11434/v1', model='llava', api_key=**********)
    """

    def __init__(
        self,
        *,
        base_url: str = DEFAULT_BASE_URL,
        model: str = "gpt-4o",
        api_key: str | SecretStr | None = None,
        api_key_env: str = "OPENAI_API_KEY",
        timeout_s: float = 60.0,
        connect_timeout_s: float = 5.0,
        max_retries: int = 2,
        backoff_initial_s: float = 0.5,
        backoff_max_s: float = 8.0,
        max_retry_after_s: float = 60.0,
        max_image_side: int = 512,
        upscale: bool = True,
        image_format: ImageFormat = "png",
        detail: Detail | None = "low",
        temperature: float | None = 0.0,
        max_tokens: int | None = 300,
        max_tokens_field: Literal["max_tokens", "max_completion_tokens"] = "max_tokens",
        seed: int | None = None,
        structured_output: bool = True,
        auth: Literal["bearer", "api-key"] = "bearer",
        max_concurrency: int = 4,
        http_client: httpx.Client | None = None,
        sleep: Callable[[float], None] = time.sleep,
        rng: np.random.Generator | None = None,
    ) -> None:
        cfg = _config_from_kwargs(locals())
        self._s = _Settings(cfg, api_key)
        self._owns_http = http_client is None
        self._http = http_client if http_client is not None else httpx.Client()
        self._sleep = sleep
        self._rng = rng if rng is not None else np.random.default_rng()

    @classmethod
    def from_config(
        cls,
        config: VLMClientConfig,
        *,
        api_key: str | SecretStr | None = None,
        http_client: httpx.Client | None = None,
        sleep: Callable[[float], None] = time.sleep,
        rng: np.random.Generator | None = None,
    ) -> OpenAICompatibleClient:
        """Build a client from a :class:`VLMClientConfig` (the key passed separately or from env)."""
        return cls(
            **config.model_dump(), api_key=api_key, http_client=http_client, sleep=sleep, rng=rng
        )

    @property
    def config(self) -> VLMClientConfig:
        """The settings (without the key)."""
        return self._s.cfg

    @property
    def model(self) -> str:
        """The model name (also part of cache keys)."""
        return self._s.cfg.model

    def __repr__(self) -> str:
        return self._s.repr(type(self).__name__)

    def close(self) -> None:
        """Close the owned HTTP connection pool (an injected ``http_client`` is left open)."""
        if self._owns_http:
            self._http.close()

    def __enter__(self) -> OpenAICompatibleClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def complete(
        self, prompt: str, images: Sequence[ImageU8], *, schema: Mapping[str, Any] | None = None
    ) -> str:
        """Send one request and return the answer's text.

        Args:
            prompt: The question.
            images: (H, W, 3) uint8 RGB images, sent in order after the text.
            schema: Optional JSON Schema; asks for structured output and validates the answer.

        Returns:
            ``choices[0].message.content``.

        Raises:
            InvalidInputError: For a bad prompt, image or schema.
            VLMTimeoutError: When every attempt timed out.
            VLMError: For HTTP errors (after retries for transient ones) and connection failures.
            VLMResponseError: For an unusable answer (see the module docstring).
        """
        _check_prompt(prompt)
        schema = _check_schema(schema)
        urls = self._s.image_urls(images)
        self._s.require_key()
        structured = schema is not None and self._s.structured_ok
        status, text, headers = self._send(self._s.body(prompt, urls, schema, structured))
        if status >= 400 and structured and self._s.fall_back(status, text):
            structured = False
            status, text, headers = self._send(self._s.body(prompt, urls, schema, False))
        if status >= 400:
            raise self._s.status_error(status, text, headers)
        content, _ = proto.extract_content(text, status_code=status)
        return self._s.finish(content, schema, structured, status)

    def complete_many(
        self,
        requests: Sequence[VLMRequest | tuple[str, Sequence[ImageU8]]],
        *,
        schema: Mapping[str, Any] | None = None,
        return_exceptions: bool = False,
    ) -> list[Any]:
        """:func:`complete_many` with this client's ``max_concurrency``."""
        return complete_many(
            self,
            requests,
            schema=schema,
            max_concurrency=self._s.cfg.max_concurrency,
            return_exceptions=return_exceptions,
        )

    def _attempt(self, body: dict[str, Any]) -> _Outcome:
        cfg = self._s.cfg
        start = time.monotonic()
        with self._http.stream(
            "POST", self._s.url, json=body, headers=self._s.headers(), timeout=self._s.timeout()
        ) as response:
            chunks: list[bytes] = []
            size = 0
            for chunk in response.iter_bytes():
                chunks.append(chunk)
                size += len(chunk)
                if time.monotonic() - start > cfg.timeout_s:
                    raise _DeadlineError
                if size > _MAX_BODY_BYTES:
                    raise VLMResponseError(
                        f"the response body exceeds {_MAX_BODY_BYTES} bytes",
                        status_code=response.status_code,
                    )
            text = b"".join(chunks).decode("utf-8", errors="replace")
            return response.status_code, text, dict(response.headers)

    def _send(self, body: dict[str, Any]) -> _Outcome:
        cfg = self._s.cfg
        last: VLMError | None = None
        for attempt in range(cfg.max_retries + 1):
            headers: Mapping[str, str] | None = None
            try:
                status, text, headers = self._attempt(body)
            except (httpx.TimeoutException, _DeadlineError) as exc:
                last = VLMTimeoutError(
                    f"{cfg.base_url} did not answer within {cfg.timeout_s:g} s "
                    f"(attempt {attempt + 1} of {cfg.max_retries + 1})"
                )
                last.__cause__ = exc
            except httpx.TransportError as exc:
                last = VLMError(f"could not reach {cfg.base_url}: {type(exc).__name__}: {exc}")
                last.__cause__ = exc
            else:
                if status < 400 or not proto.should_retry(status, headers):
                    return status, text, headers
                last = self._s.status_error(status, text, headers)
            if attempt == cfg.max_retries:
                break
            delay = self._s.delay(attempt, headers, float(self._rng.random()))
            logger.info(
                "VLM request failed (%s); retry %d in %.2f s",
                type(last).__name__,
                attempt + 1,
                delay,
            )
            self._sleep(delay)
        assert last is not None  # the loop ran at least once
        raise last


class AsyncOpenAICompatibleClient:
    """The asyncio twin of :class:`OpenAICompatibleClient` (same arguments; ``sleep`` is async).

    Example:
        >>> client = AsyncOpenAICompatibleClient(base_url="http://localhost:8000/v1", model="m")
        >>> client.model
        'm'
    """

    def __init__(
        self,
        *,
        base_url: str = DEFAULT_BASE_URL,
        model: str = "gpt-4o",
        api_key: str | SecretStr | None = None,
        api_key_env: str = "OPENAI_API_KEY",
        timeout_s: float = 60.0,
        connect_timeout_s: float = 5.0,
        max_retries: int = 2,
        backoff_initial_s: float = 0.5,
        backoff_max_s: float = 8.0,
        max_retry_after_s: float = 60.0,
        max_image_side: int = 512,
        upscale: bool = True,
        image_format: ImageFormat = "png",
        detail: Detail | None = "low",
        temperature: float | None = 0.0,
        max_tokens: int | None = 300,
        max_tokens_field: Literal["max_tokens", "max_completion_tokens"] = "max_tokens",
        seed: int | None = None,
        structured_output: bool = True,
        auth: Literal["bearer", "api-key"] = "bearer",
        max_concurrency: int = 4,
        http_client: httpx.AsyncClient | None = None,
        sleep: Callable[[float], Awaitable[None]] = asyncio.sleep,
        rng: np.random.Generator | None = None,
    ) -> None:
        cfg = _config_from_kwargs(locals())
        self._s = _Settings(cfg, api_key)
        self._owns_http = http_client is None
        self._http = http_client if http_client is not None else httpx.AsyncClient()
        self._sleep = sleep
        self._rng = rng if rng is not None else np.random.default_rng()

    @classmethod
    def from_config(
        cls,
        config: VLMClientConfig,
        *,
        api_key: str | SecretStr | None = None,
        http_client: httpx.AsyncClient | None = None,
        sleep: Callable[[float], Awaitable[None]] = asyncio.sleep,
        rng: np.random.Generator | None = None,
    ) -> AsyncOpenAICompatibleClient:
        """Build a client from a :class:`VLMClientConfig`."""
        return cls(
            **config.model_dump(), api_key=api_key, http_client=http_client, sleep=sleep, rng=rng
        )

    @property
    def config(self) -> VLMClientConfig:
        """The settings (without the key)."""
        return self._s.cfg

    @property
    def model(self) -> str:
        """The model name."""
        return self._s.cfg.model

    def __repr__(self) -> str:
        return self._s.repr(type(self).__name__)

    async def aclose(self) -> None:
        """Close the owned connection pool."""
        if self._owns_http:
            await self._http.aclose()

    async def __aenter__(self) -> AsyncOpenAICompatibleClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    async def complete(
        self, prompt: str, images: Sequence[ImageU8], *, schema: Mapping[str, Any] | None = None
    ) -> str:
        """Async :meth:`OpenAICompatibleClient.complete` (same arguments, result and errors)."""
        _check_prompt(prompt)
        schema = _check_schema(schema)
        urls = self._s.image_urls(images)
        self._s.require_key()
        structured = schema is not None and self._s.structured_ok
        status, text, headers = await self._send(self._s.body(prompt, urls, schema, structured))
        if status >= 400 and structured and self._s.fall_back(status, text):
            structured = False
            status, text, headers = await self._send(self._s.body(prompt, urls, schema, False))
        if status >= 400:
            raise self._s.status_error(status, text, headers)
        content, _ = proto.extract_content(text, status_code=status)
        return self._s.finish(content, schema, structured, status)

    async def complete_many(
        self,
        requests: Sequence[VLMRequest | tuple[str, Sequence[ImageU8]]],
        *,
        schema: Mapping[str, Any] | None = None,
        return_exceptions: bool = False,
    ) -> list[Any]:
        """:func:`acomplete_many` with this client's ``max_concurrency``."""
        return await acomplete_many(
            self,
            requests,
            schema=schema,
            max_concurrency=self._s.cfg.max_concurrency,
            return_exceptions=return_exceptions,
        )

    async def _attempt(self, body: dict[str, Any]) -> _Outcome:
        cfg = self._s.cfg

        async def run() -> _Outcome:
            async with self._http.stream(
                "POST", self._s.url, json=body, headers=self._s.headers(), timeout=self._s.timeout()
            ) as response:
                chunks: list[bytes] = []
                size = 0
                async for chunk in response.aiter_bytes():
                    chunks.append(chunk)
                    size += len(chunk)
                    if size > _MAX_BODY_BYTES:
                        raise VLMResponseError(
                            f"the response body exceeds {_MAX_BODY_BYTES} bytes",
                            status_code=response.status_code,
                        )
                text = b"".join(chunks).decode("utf-8", errors="replace")
                return response.status_code, text, dict(response.headers)

        try:
            return await asyncio.wait_for(run(), timeout=cfg.timeout_s)
        except asyncio.TimeoutError as exc:
            raise _DeadlineError from exc

    async def _send(self, body: dict[str, Any]) -> _Outcome:
        cfg = self._s.cfg
        last: VLMError | None = None
        for attempt in range(cfg.max_retries + 1):
            headers: Mapping[str, str] | None = None
            try:
                status, text, headers = await self._attempt(body)
            except (httpx.TimeoutException, _DeadlineError) as exc:
                last = VLMTimeoutError(
                    f"{cfg.base_url} did not answer within {cfg.timeout_s:g} s "
                    f"(attempt {attempt + 1} of {cfg.max_retries + 1})"
                )
                last.__cause__ = exc
            except httpx.TransportError as exc:
                last = VLMError(f"could not reach {cfg.base_url}: {type(exc).__name__}: {exc}")
                last.__cause__ = exc
            else:
                if status < 400 or not proto.should_retry(status, headers):
                    return status, text, headers
                last = self._s.status_error(status, text, headers)
            if attempt == cfg.max_retries:
                break
            delay = self._s.delay(attempt, headers, float(self._rng.random()))
            logger.info(
                "VLM request failed (%s); retry %d in %.2f s",
                type(last).__name__,
                attempt + 1,
                delay,
            )
            await self._sleep(delay)
        assert last is not None
        raise last


def _config_from_kwargs(kwargs: dict[str, Any]) -> VLMClientConfig:
    from pydantic import ValidationError

    fields = {k: kwargs[k] for k in VLMClientConfig.model_fields}
    try:
        return VLMClientConfig(**fields)
    except ValidationError as exc:
        err = exc.errors()[0]
        name = str(err["loc"][0]) if err["loc"] else "config"
        raise InvalidInputError(f"{name}: {err['msg']}", argument=name) from exc


def _as_request(i: int, r: Any) -> VLMRequest:
    if isinstance(r, VLMRequest):
        return r
    if isinstance(r, tuple) and len(r) == 2:
        return VLMRequest(r[0], r[1])
    raise InvalidInputError(
        f"requests[{i}]: expected a VLMRequest or a (prompt, images) tuple", argument="requests"
    )


def complete_many(
    client: VLMClient,
    requests: Sequence[VLMRequest | tuple[str, Sequence[ImageU8]]],
    *,
    schema: Mapping[str, Any] | None = None,
    max_concurrency: int = 4,
    return_exceptions: bool = False,
) -> list[Any]:
    """Run many requests on any :class:`VLMClient` with at most ``max_concurrency`` in flight.

    Args:
        client: A thread-safe client (``OpenAICompatibleClient`` is).
        requests: ``VLMRequest(prompt, images)`` or ``(prompt, images)`` tuples.
        schema: Optional JSON Schema applied to every request.
        max_concurrency: Upper bound on concurrent requests (threads).
        return_exceptions: Put a failed request's exception in its slot instead of raising.

    Returns:
        The answers (or exceptions), in the order of ``requests``.

    Raises:
        SpotlightError: The first failure in request order, when ``return_exceptions`` is False.
    """
    reqs = [_as_request(i, r) for i, r in enumerate(requests)]
    n = int(check_positive("max_concurrency", max_concurrency))
    if not reqs:
        return []

    def one(r: VLMRequest) -> Any:
        try:
            return client.complete(r.prompt, r.images, schema=schema)
        except Exception as exc:  # collected and re-raised below  # noqa: BLE001
            return exc

    with ThreadPoolExecutor(max_workers=min(n, len(reqs)), thread_name_prefix="vlm") as pool:
        results = list(pool.map(one, reqs))
    if not return_exceptions:
        for res in results:
            if isinstance(res, Exception):
                raise res
    return results


async def acomplete_many(
    client: AsyncVLMClient,
    requests: Sequence[VLMRequest | tuple[str, Sequence[ImageU8]]],
    *,
    schema: Mapping[str, Any] | None = None,
    max_concurrency: int = 4,
    return_exceptions: bool = False,
) -> list[Any]:
    """Async :func:`complete_many`: an ``asyncio.Semaphore`` bounds the requests in flight."""
    reqs = [_as_request(i, r) for i, r in enumerate(requests)]
    sem = asyncio.Semaphore(int(check_positive("max_concurrency", max_concurrency)))

    async def one(r: VLMRequest) -> Any:
        async with sem:
            try:
                return await client.complete(r.prompt, r.images, schema=schema)
            except Exception as exc:  # noqa: BLE001
                return exc

    results = await asyncio.gather(*(one(r) for r in reqs))
    if not return_exceptions:
        for res in results:
            if isinstance(res, Exception):
                raise res
    return list(results)
