"""VLM transport: the :class:`VLMClient` Protocol and an OpenAI-compatible client on httpx.

The clients only move text: they send a prompt and RGB images and return the answer's content.
Parsing lives in :mod:`spotlight.affordance`. Any server speaking OpenAI Chat Completions
works (OpenAI, Azure-style base URLs, vLLM, Ollama ``/v1``, LM Studio, llama.cpp ``llama-server``);
see ``docs/vlm-servers.md``.

Behaviour of :class:`OpenAICompatibleClient` (and its async twin):

Settings live in one :class:`VLMClientConfig` passed as ``config=``.

* images are checked ((H, W, 3) uint8 RGB), resized so the long side is ``max_image_side``
  (aspect kept) and sent as base64 data URLs whose MIME type matches the encoded bytes;
* with ``schema`` it asks for ``response_format: json_schema`` (strict) and checks the answer
  against the schema; if the server rejects ``response_format`` it falls back, once per client,
  to plain text with the schema spelled out in the prompt (the answer is then returned unchecked
  for the parsers to read);
* one deadline per attempt: ``timeout_s`` bounds the whole attempt (connect, sending, response
  headers and body), however slowly the server trickles bytes; ``connect_timeout_s`` bounds the
  connection within it. A request that keeps failing therefore ends within
  ``timeout_s × (max_retries + 1)`` plus the backoff slept (the sync client runs each attempt
  in a short-lived worker thread and shuts its sockets down at the deadline; the async one
  cancels it);
* redirects are never followed, whatever an injected ``http_client`` is set to: a 3xx answer
  is a :class:`~spotlight.errors.VLMError` naming where it pointed, so the key (``Authorization``
  or ``api-key``) never reaches another address and a redirect loop cannot happen;
* sizes: a body over ``max_response_bytes`` (declared in ``Content-Length`` or streamed, after
  gzip/deflate inflation, which the client does itself within the cap; other encodings are
  refused) and an answer over ``max_answer_chars`` raise
  :class:`~spotlight.errors.VLMResponseError` before anything is parsed;
* retries (``max_retries``, default 2) on 408/409/429/5xx, connection errors and timeouts, with
  exponential backoff and jitter (``0.5·2ⁿ`` s capped at 8 s) or the server's ``Retry-After`` /
  ``retry-after-ms`` when it lies in (0, 60] s;
* errors: :class:`~spotlight.errors.VLMTimeoutError`, :class:`~spotlight.errors.VLMError`
  (status and body excerpt; for 401/403 a hint on how to set the key) and
  :class:`~spotlight.errors.VLMResponseError` (malformed body, no choices, refusal,
  ``finish_reason == "length"``, empty content, schema-invalid JSON);
* the API key comes from ``api_key`` or the ``OPENAI_API_KEY`` environment variable, is held as
  a :class:`pydantic.SecretStr`, never logged, and redacted in ``repr``; every text the client
  builds from what a server sent (error messages, ``body``/``raw``, the answer itself, log lines)
  has the key (raw, JSON- or URL-escaped; keys of 8+ characters), ``Bearer`` tokens,
  ``api-key: …`` pairs and ``sk-…`` keys replaced by ``**********``, and URLs are shown without
  user info or query. (httpcore's own DEBUG trace prints response headers verbatim.)
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import httpx
import numpy as np
from pydantic import SecretStr

from spotlight._checks import check_positive
from spotlight._typing import ImageU8
from spotlight.affordance import _http as proto
from spotlight.affordance._async import AsyncOpenAICompatibleClient, acomplete_many
from spotlight.affordance._core import (
    _DEFAULT_CONFIG,
    DEFAULT_BASE_URL,
    AsyncVLMClient,
    VLMClient,
    VLMClientConfig,
    VLMRequest,
    _as_request,
    _Body,
    _check_prompt,
    _check_schema,
    _ClientBase,
    _DeadlineError,
    _Outcome,
    _Settings,
    _Watch,
    logger,
)
from spotlight.errors import VLMError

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
        api_key: Secret key (str or ``SecretStr``); default: the ``config.api_key_env`` variable.
            Local servers usually need none.
        config: Timeouts, retries and backoff, image encoding, sampling, auth header style,
            concurrency (:class:`VLMClientConfig`).
        http_client: An ``httpx.Client`` to use (tests, proxies, custom TLS); not closed by :meth:`close`.
        sleep: Function used to wait between retries (tests inject a fast one).
        rng: Generator for the backoff jitter.

    Raises:
        InvalidInputError: For a malformed ``base_url``, an empty ``model``, a bad ``api_key``
            or a ``config`` that is not a :class:`VLMClientConfig`.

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
        config: VLMClientConfig = _DEFAULT_CONFIG,
        http_client: httpx.Client | None = None,
        sleep: Callable[[float], None] = time.sleep,
        rng: np.random.Generator | None = None,
    ) -> None:
        self._s = _Settings(base_url, model, config, api_key)
        self._owns_http = http_client is None
        self._http = http_client if http_client is not None else httpx.Client()
        self._sleep = sleep
        self._rng = rng if rng is not None else np.random.default_rng()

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
        return self._s.finish(self._s.content(status, text), schema, structured, status)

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
        """One attempt, bounded by ``timeout_s`` in total (connect, headers and body).

        The exchange runs in a worker thread; the caller waits for it until the deadline and then
        shuts the attempt's sockets down (see :class:`_Watch`), whatever the server trickles.
        """
        deadline = time.monotonic() + self._s.cfg.timeout_s
        watch = _Watch()
        done = threading.Event()
        box: list[_Outcome | BaseException] = []

        def work() -> None:
            try:
                box.append(self._exchange(body, deadline, watch))
            except BaseException as exc:  # handed to the waiting caller  # noqa: BLE001
                box.append(exc)
            finally:
                done.set()

        threading.Thread(target=work, name="vlm-attempt", daemon=True).start()
        try:
            finished = done.wait(max(0.0, deadline - time.monotonic()))
        finally:
            if not done.is_set():
                watch.expire()
        if not finished:
            raise _DeadlineError
        outcome = box[0]
        if isinstance(outcome, BaseException):
            raise outcome
        return outcome

    def _exchange(self, body: dict[str, Any], deadline: float, watch: _Watch) -> _Outcome:
        s = self._s
        request = self._http.build_request(
            "POST",
            s.url,
            json=body,
            headers=s.headers(),
            timeout=s.timeout(deadline - time.monotonic()),
            extensions={"trace": watch.trace},
        )
        # never follow redirects, whatever the caller's client is set to: the key stays put
        response = self._http.send(request, stream=True, follow_redirects=False)
        try:
            stream = response.extensions.get("network_stream")
            if stream is not None and response.http_version != "HTTP/2":  # h2 may be shared
                watch.add(stream)
            headers = dict(response.headers)
            status = response.status_code
            if 300 <= status < 400:
                return status, "", headers
            s.check_declared_size(status, headers)
            body_in = _Body(status, s.cfg.max_response_bytes, headers.get("content-encoding", ""))
            for chunk in response.iter_raw():
                if watch.expired or time.monotonic() > deadline:
                    raise _DeadlineError
                body_in.add(chunk)
            return status, s.scrub(body_in.text()), headers
        finally:
            response.close()

    def _send(self, body: dict[str, Any]) -> _Outcome:
        cfg = self._s.cfg
        last: VLMError | None = None
        for attempt in range(cfg.max_retries + 1):
            headers: Mapping[str, str] | None = None
            try:
                status, text, headers = self._attempt(body)
            except (httpx.TimeoutException, httpx.TransportError, _DeadlineError) as exc:
                last = self._s.transport_error(exc, attempt)
            except (httpx.HTTPError, httpx.StreamError, httpx.InvalidURL) as exc:
                raise self._s.transport_error(exc, attempt) from exc
            else:
                if 300 <= status < 400:
                    raise self._s.redirect_error(status, headers)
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
