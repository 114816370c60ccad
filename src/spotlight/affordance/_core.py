"""Shared pieces of the VLM clients: Protocols, settings, request building, argument checks."""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import threading
import zlib
from collections.abc import Mapping, Sequence
from typing import Any, Literal, NamedTuple, Protocol, TypeAlias, runtime_checkable
from urllib.parse import urlsplit

import httpx
import numpy as np
from pydantic import Field, SecretStr

from spotlight._checks import check_config
from spotlight._config import FrozenConfig
from spotlight._typing import ImageU8
from spotlight.affordance import _http as proto
from spotlight.affordance._images import (
    ImageFormat,
    check_rgb,
    data_url,
    encode_image,
    resize_long_side,
)
from spotlight.affordance._parse import MAX_ANSWER_CHARS
from spotlight.errors import InvalidInputError, VLMError, VLMResponseError, VLMTimeoutError

__all__: list[str] = []

logger = logging.getLogger(__name__)

DEFAULT_BASE_URL = "https://api.openai.com/v1"
_KEY_REQUIRED_HOSTS = ("api.openai.com", ".openai.azure.com", "api.groq.com", "openrouter.ai")
#: Default of ``VLMClientConfig.max_response_bytes``: the largest response body read.
MAX_RESPONSE_BYTES = 4 * 1024 * 1024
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


class VLMClientConfig(FrozenConfig):
    """Settings of :class:`OpenAICompatibleClient` and its async twin (pydantic, frozen).

    Everything but the endpoint (``base_url``, ``model``), the secret key and injected objects;
    pass it as ``config=``. An impossible value is a validation error naming its field. The key is
    never part of the config: pass ``api_key=`` or set the ``api_key_env`` variable.

    Examples:
        >>> VLMClientConfig(timeout_s=30.0, max_retries=1).max_image_side
        512
    """

    api_key_env: str = Field(
        "OPENAI_API_KEY",
        min_length=1,
        description="Environment variable read when api_key is None.",
    )
    timeout_s: float = Field(
        60.0, gt=0, description="Seconds one attempt may take in total (connect, send, wait, read)."
    )
    connect_timeout_s: float = Field(5.0, gt=0, description="Seconds to establish the connection.")
    max_retries: int = Field(
        2,
        ge=0,
        le=10,
        description="Retries after the first attempt (408/409/429/5xx, connection errors, timeouts).",
    )
    backoff_initial_s: float = Field(
        0.5, ge=0, description="First backoff delay; doubles per retry."
    )
    backoff_max_s: float = Field(8.0, ge=0, description="Backoff cap, seconds.")
    max_retry_after_s: float = Field(
        60.0, ge=0, description="Largest server Retry-After / retry-after-ms honoured, seconds."
    )
    max_image_side: int = Field(
        512, ge=16, le=4096, description="Images are resized so their longer side has this many px."
    )
    upscale: bool = Field(True, description="Also enlarge smaller images to max_image_side.")
    image_format: ImageFormat = Field("png", description="'png' (lossless) or 'jpeg'.")
    detail: Detail | None = Field(
        "low", description="OpenAI image_url.detail ('low', 'high', 'auto'); None omits it."
    )
    temperature: float | None = Field(0.0, ge=0, description="Sampling temperature; None omits it.")
    max_tokens: int | None = Field(300, ge=1, description="Answer token limit; None omits it.")
    max_tokens_field: Literal["max_tokens", "max_completion_tokens"] = Field(
        "max_tokens", description="Body field of the token limit (newer OpenAI models: the latter)."
    )
    seed: int | None = Field(None, description="Sampling seed sent to the server; None omits it.")
    structured_output: bool = Field(
        True, description="Send response_format json_schema when a schema is given."
    )
    auth: Literal["bearer", "api-key"] = Field(
        "bearer", description="'bearer' (Authorization: Bearer) or 'api-key' (Azure's header)."
    )
    max_concurrency: int = Field(4, ge=1, le=64, description="Requests in flight in complete_many.")
    max_response_bytes: int = Field(
        MAX_RESPONSE_BYTES,
        ge=1024,
        le=256 * 1024 * 1024,
        description="Largest response body read (bytes, after content decoding); larger bodies "
        "are refused with VLMResponseError before they are decoded.",
    )
    max_answer_chars: int = Field(
        MAX_ANSWER_CHARS,
        ge=1,
        le=16 * 1024 * 1024,
        description="Longest answer (choices[0].message.content, characters) returned to the "
        "parsers; a longer one is refused with VLMResponseError. The default is the parsers' own "
        "limit (MAX_ANSWER_CHARS, 65,536).",
    )


_DEFAULT_CONFIG = VLMClientConfig()


class _Settings:
    """Validated settings plus the request-building logic shared by both clients."""

    def __init__(
        self, base_url: Any, model: Any, config: Any, api_key: str | SecretStr | None
    ) -> None:
        cfg = check_config(config, VLMClientConfig)
        if not isinstance(model, str) or not model.strip():
            raise InvalidInputError(
                f"model: expected a non-empty str, got {model!r}", argument="model"
            )
        if not isinstance(base_url, str):
            raise InvalidInputError(
                f"base_url: expected an http(s) URL str, got {type(base_url).__name__}",
                argument="base_url",
            )
        self.cfg = cfg
        self.base_url = base_url
        self.model = model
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
        if self.api_key is not None and any(
            ord(ch) < 0x21 or ord(ch) == 0x7F for ch in self.api_key.get_secret_value()
        ):
            # h11 would refuse the header later and echo its value in the exception text
            raise InvalidInputError(
                "api_key: contains whitespace or control characters (the value is not shown)",
                argument="api_key",
            )
        parts = urlsplit(base_url)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise InvalidInputError(
                f"base_url: expected an http(s) URL such as {DEFAULT_BASE_URL!r}, got "
                f"{proto.display_url(base_url)!r}",
                argument="base_url",
            )
        self.url = base_url.rstrip("/") + "/chat/completions"
        self.host = parts.hostname or ""
        self.structured_ok = cfg.structured_output
        self.lock = threading.Lock()
        self.secrets = proto.secret_forms(
            self.api_key.get_secret_value() if self.api_key is not None else None, parts.password
        )
        self.display_url = self.scrub(proto.display_url(base_url))
        proto.scrub_transport_logs(self.secrets)

    def scrub(self, text: str) -> str:
        """``text`` with the API key (raw, JSON- or URL-escaped) and any token-like value redacted."""
        for secret in self.secrets:
            text = text.replace(secret, proto.REDACTED)
        return proto.scrub_tokens(text)

    def repr(self, cls: str) -> str:
        key = proto.REDACTED if self.api_key is not None else "None"
        return f"{cls}(base_url={self.display_url!r}, model={self.model!r}, api_key={key})"

    def timeout(self, remaining_s: float | None = None) -> httpx.Timeout:
        """The httpx timeouts for one phase, none longer than ``remaining_s`` (default ``timeout_s``)."""
        c = self.cfg
        total = c.timeout_s if remaining_s is None else max(1e-3, min(remaining_s, c.timeout_s))
        return httpx.Timeout(total, connect=min(c.connect_timeout_s, total))

    def headers(self) -> dict[str, str]:
        h = {
            "Content-Type": "application/json",
            "Accept": "application/json",
            # only what _Body inflates itself, within the size cap
            "Accept-Encoding": "gzip, deflate",
        }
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
                f"{self.display_url} needs an API key and none is set: pass "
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
            model=self.model,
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
        rid = headers.get("x-request-id")
        return proto.status_error(
            status,
            self.scrub(text),
            base_url=self.display_url,
            has_key=self.api_key is not None,
            api_key_env=self.cfg.api_key_env,
            request_id=self.scrub(proto.excerpt(rid, 100)) if rid else None,
        )

    def redirect_error(self, status: int, headers: Mapping[str, str]) -> VLMError:
        """The error for a 3xx answer: redirects are never followed (credentials stay put)."""
        where = headers.get("location", "")
        target = self.scrub(proto.display_url(where)) if where else "no location"
        return VLMError(
            f"{self.display_url} answered HTTP {status} redirecting to {target!r}; the client does "
            "not follow redirects so that the API key never travels to another address: set "
            "base_url to the final address",
            status_code=status,
        )

    def transport_error(self, exc: BaseException, attempt: int) -> VLMError:
        """The error for a request that got no HTTP answer (timed out or never connected)."""
        err: VLMError
        if isinstance(exc, (httpx.TimeoutException, _DeadlineError)):
            err = VLMTimeoutError(
                f"{self.display_url} did not answer within {self.cfg.timeout_s:g} s "
                f"(attempt {attempt + 1} of {self.cfg.max_retries + 1})"
            )
        else:
            detail = self.scrub(proto.excerpt(str(exc), 300))
            err = VLMError(f"could not reach {self.display_url}: {type(exc).__name__}: {detail}")
        err.__cause__ = exc
        return err

    def check_declared_size(self, status: int, headers: Mapping[str, str]) -> None:
        """Refuse a body whose ``Content-Length`` is over the cap before reading any of it."""
        declared = headers.get("content-length", "").strip()
        if declared.isdigit() and int(declared) > self.cfg.max_response_bytes:
            raise VLMResponseError(
                f"the response declares {int(declared)} bytes, more than max_response_bytes="
                f"{self.cfg.max_response_bytes}",
                status_code=status,
            )

    def content(self, status: int, text: str) -> str:
        """``choices[0].message.content``, refused when longer than ``max_answer_chars``."""
        content, _ = proto.extract_content(text, status_code=status)
        limit = self.cfg.max_answer_chars
        if len(content) > limit:
            raise VLMResponseError(
                f"the answer has {len(content)} characters, more than max_answer_chars={limit}",
                raw=proto.excerpt(content),
                status_code=status,
            )
        return content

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
                    self.display_url,
                    status,
                )
            self.structured_ok = False
        return True


class _ClientBase:
    """What the sync and async clients share besides :class:`_Settings`: their public view."""

    _s: _Settings

    @property
    def config(self) -> VLMClientConfig:
        """The settings (without the key)."""
        return self._s.cfg

    @property
    def base_url(self) -> str:
        """The API root requests go to."""
        return self._s.base_url

    @property
    def model(self) -> str:
        """The model name (also part of cache keys)."""
        return self._s.model

    def __repr__(self) -> str:
        return self._s.repr(type(self).__name__)


class _Body:
    """A streamed response body, decoded by the client itself and refused past ``limit`` bytes.

    It is fed the raw (still content-encoded) chunks: ``gzip`` and ``deflate`` are inflated here
    with zlib's ``max_length``, so a small compressed body never expands past the cap in memory
    (httpx's own decoders inflate a whole network read at once); other encodings are refused.
    """

    def __init__(self, status_code: int, limit: int, encoding: str = "") -> None:
        self.status_code = status_code
        self.limit = limit
        self._chunks: list[bytes] = []
        self._size = 0
        enc = encoding.strip().lower()
        self._z: Any = None
        self._deflate = enc == "deflate"
        if enc in ("gzip", "x-gzip"):
            self._z = zlib.decompressobj(16 + zlib.MAX_WBITS)
        elif self._deflate:
            self._z = zlib.decompressobj()
        elif enc not in ("", "identity"):
            raise VLMResponseError(
                f"the response uses content-encoding {proto.excerpt(enc, 40)!r}; only gzip and "
                "deflate are accepted",
                status_code=status_code,
            )

    def add(self, chunk: bytes) -> None:
        """Append one raw chunk (inflating it when the body is compressed).

        Raises:
            VLMResponseError: When the decoded body exceeds the cap (nothing of it is decoded as
                text) or the compressed data is corrupt.
        """
        if self._z is None:
            self._append(chunk)
            return
        data = chunk
        while data:
            try:
                out = self._z.decompress(data, self.limit - self._size + 1)
            except zlib.error as exc:
                if self._deflate and self._size == 0 and not self._chunks:
                    # "deflate" is often sent raw (no zlib header), as httpx also accepts
                    self._deflate = False
                    self._z = zlib.decompressobj(-zlib.MAX_WBITS)
                    continue
                raise VLMResponseError(
                    f"the response body is not valid compressed data: {exc}",
                    status_code=self.status_code,
                ) from exc
            self._deflate = False
            self._append(out)
            data = self._z.unconsumed_tail
            if not out:
                break

    def _append(self, data: bytes) -> None:
        self._size += len(data)
        if self._size > self.limit:
            self._chunks.clear()
            raise VLMResponseError(
                f"the response body exceeds max_response_bytes={self.limit}",
                status_code=self.status_code,
            )
        if data:
            self._chunks.append(data)

    def text(self) -> str:
        """The body decoded as UTF-8 (undecodable bytes replaced)."""
        if self._z is not None:
            self._append(self._z.flush())
        return b"".join(self._chunks).decode("utf-8", errors="replace")


class _DeadlineError(Exception):
    """The per-attempt deadline (``timeout_s``) passed."""


class _Watch:
    """The sockets one sync attempt uses, shut down when the attempt's deadline passes.

    httpx applies its read timeout to each socket read, so a server that trickles one byte at a
    time is never cut off by it. The sync client runs each attempt in a worker thread and waits
    for it until the deadline; then :meth:`expire` shuts down the sockets the attempt was seen
    using (through httpcore's ``trace`` extension, which reports each new connection, and the
    response's ``network_stream``), which ends the worker's blocked read at once. A pooled
    connection reused while its response headers trickle is not reported before the headers end;
    its worker then ends at the next read or read timeout, but the caller is not kept waiting.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._streams: list[Any] = []
        self.expired = False

    def trace(self, name: str, info: Mapping[str, Any]) -> None:
        """The httpcore trace hook: remember each new connection's network stream."""
        if name.endswith((".connect_tcp.complete", ".connect_unix_socket.complete")) or (
            name.endswith(".start_tls.complete")
        ):
            stream = info.get("return_value")
            if stream is not None:
                self.add(stream)

    def add(self, stream: Any) -> None:
        """Remember ``stream`` (or shut it down at once when the deadline already passed)."""
        with self._lock:
            if not self.expired:
                self._streams.append(stream)
                return
        _shutdown(stream)

    def expire(self) -> None:
        """Mark the attempt as abandoned and shut down every socket it was seen using."""
        with self._lock:
            self.expired = True
            streams, self._streams = self._streams, []
        for stream in streams:
            _shutdown(stream)


def _shutdown(stream: Any) -> None:
    """Shut a network stream's socket down both ways (wakes a thread blocked reading it).

    An HTTP/2 connection (ALPN ``h2``) is left alone: other requests may share it.
    """
    try:
        sock = stream.get_extra_info("socket")
        tls = stream.get_extra_info("ssl_object")
        if tls is not None and tls.selected_alpn_protocol() == "h2":
            return
    except Exception:  # an unusual stream: nothing to shut down  # noqa: BLE001
        return
    if isinstance(sock, socket.socket):
        # the plain socket's shutdown, also for an SSLSocket (whose own shutdown would unwrap
        # it under the reading thread)
        with contextlib.suppress(OSError):
            socket.socket.shutdown(sock, socket.SHUT_RDWR)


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


def _as_request(i: int, r: Any) -> VLMRequest:
    if isinstance(r, VLMRequest):
        return r
    if isinstance(r, tuple) and len(r) == 2:
        return VLMRequest(r[0], r[1])
    raise InvalidInputError(
        f"requests[{i}]: expected a VLMRequest or a (prompt, images) tuple", argument="requests"
    )
