"""VLM transport: the :class:`VLMClient` Protocol and an OpenAI-compatible client on httpx.

The clients only move text: they send a prompt and RGB images and return the answer's content.
Parsing lives in :mod:`spotlight.affordance`. Any server speaking OpenAI Chat Completions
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

import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Literal

import httpx
import numpy as np
from pydantic import SecretStr

from spotlight._checks import check_positive
from spotlight._typing import ImageU8
from spotlight.affordance import _http as proto
from spotlight.affordance._async import AsyncOpenAICompatibleClient, acomplete_many
from spotlight.affordance._core import (
    DEFAULT_BASE_URL,
    AsyncVLMClient,
    Detail,
    VLMClient,
    VLMClientConfig,
    VLMRequest,
    _as_request,
    _Body,
    _check_prompt,
    _check_schema,
    _ClientBase,
    _config_from_kwargs,
    _DeadlineError,
    _Outcome,
    _Settings,
    logger,
)
from spotlight.affordance._images import ImageFormat
from spotlight.errors import VLMError, VLMTimeoutError

__all__ = [
    "DEFAULT_BASE_URL",
    "AsyncOpenAICompatibleClient",
    "AsyncVLMClient",
    "OpenAICompatibleClient",
    "VLMClient",
    "VLMClientConfig",
    "VLMRequest",
    "acomplete_many",
    "complete_many",
]


class OpenAICompatibleClient(_ClientBase):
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

    Examples:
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
            body_in = _Body(response.status_code)
            for chunk in response.iter_bytes():
                if time.monotonic() - start > cfg.timeout_s:
                    raise _DeadlineError
                body_in.add(chunk)
            return response.status_code, body_in.text(), dict(response.headers)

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
