"""The asyncio client and :func:`acomplete_many` (re-exported by :mod:`spotlight.affordance`)."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable, Mapping, Sequence
from typing import Any

import httpx
import numpy as np
from pydantic import SecretStr

from spotlight._checks import check_positive
from spotlight._typing import ImageU8
from spotlight.affordance import _http as proto
from spotlight.affordance._core import (
    _DEFAULT_CONFIG,
    DEFAULT_BASE_URL,
    AsyncVLMClient,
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
    logger,
)
from spotlight.errors import VLMError

__all__ = ["AsyncOpenAICompatibleClient", "acomplete_many"]


class AsyncOpenAICompatibleClient(_ClientBase):
    """The asyncio twin of :class:`OpenAICompatibleClient` (same arguments and ``config``; ``sleep`` is async, ``http_client`` an ``httpx.AsyncClient``).

    Examples:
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
        config: VLMClientConfig = _DEFAULT_CONFIG,
        http_client: httpx.AsyncClient | None = None,
        sleep: Callable[[float], Awaitable[None]] = asyncio.sleep,
        rng: np.random.Generator | None = None,
    ) -> None:
        self._s = _Settings(base_url, model, config, api_key)
        self._owns_http = http_client is None
        self._http = http_client if http_client is not None else httpx.AsyncClient()
        self._sleep = sleep
        self._rng = rng if rng is not None else np.random.default_rng()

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
        return self._s.finish(self._s.content(status, text), schema, structured, status)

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
        """One attempt, cancelled when ``timeout_s`` has passed (connect, headers and body)."""
        s = self._s
        deadline = time.monotonic() + s.cfg.timeout_s

        async def run() -> _Outcome:
            request = self._http.build_request(
                "POST",
                s.url,
                json=body,
                headers=s.headers(),
                timeout=s.timeout(deadline - time.monotonic()),
            )
            # never follow redirects, whatever the caller's client is set to: the key stays put
            response = await self._http.send(request, stream=True, follow_redirects=False)
            try:
                headers = dict(response.headers)
                status = response.status_code
                if 300 <= status < 400:
                    return status, "", headers
                s.check_declared_size(status, headers)
                body_in = _Body(
                    status, s.cfg.max_response_bytes, headers.get("content-encoding", "")
                )
                async for chunk in response.aiter_raw():
                    body_in.add(chunk)
                return status, s.scrub(body_in.text()), headers
            finally:
                await response.aclose()

        try:
            return await asyncio.wait_for(run(), timeout=s.cfg.timeout_s)
        except asyncio.TimeoutError as exc:
            raise _DeadlineError from exc

    async def _send(self, body: dict[str, Any]) -> _Outcome:
        cfg = self._s.cfg
        last: VLMError | None = None
        for attempt in range(cfg.max_retries + 1):
            headers: Mapping[str, str] | None = None
            try:
                status, text, headers = await self._attempt(body)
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
            await self._sleep(delay)
        assert last is not None
        raise last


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
