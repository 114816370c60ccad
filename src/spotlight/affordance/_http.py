"""Pure pieces of the OpenAI Chat Completions protocol: body, content, retries, secret scrubbing."""

from __future__ import annotations

import email.utils
import json
import logging
import math
import re
import time
from collections.abc import Mapping
from typing import Any
from urllib.parse import quote, quote_plus, urlsplit, urlunsplit

from spotlight.errors import VLMError, VLMResponseError

__all__: list[str] = []

#: What secrets are replaced with in every text the client builds.
REDACTED = "**********"
#: Keys shorter than this are placeholders (``"k"``, ``"ollama"``), not secrets: scrubbing them
#: would mangle messages; they are still never logged and redacted in ``repr``.
_MIN_SCRUB_LEN = 8
_TOKEN_PATTERNS = (
    # "Bearer <token>" (a header echoed in a body or an exception text)
    re.compile(r"(?i)\b(bearer\s+)[A-Za-z0-9\-._~+/=]{4,}"),
    # api-key: v, "api_key": "v", x-api-key=v, Authorization: v
    re.compile(
        r"""(?i)\b((?:x-)?api[-_]?key|authorization|access[-_]?token)(["']?\s*[:=]\s*["']?)"""
        r"""(?!\*{10})[^\s"',;&}]{4,}"""
    ),
    # OpenAI-style secret keys wherever they appear
    re.compile(r"\b(sk-)[A-Za-z0-9_\-]{16,}"),
)

RETRY_STATUSES = frozenset({408, 409, 429})
BODY_EXCERPT = 500
_SCHEMA_NAME = re.compile(r"[^a-zA-Z0-9_-]")


def excerpt(text: str, n: int = BODY_EXCERPT) -> str:
    """The first ``n`` characters of ``text`` (with an ellipsis when cut)."""
    return text if len(text) <= n else text[:n] + "…"


def display_url(url: str) -> str:
    """``url`` without user info, query and fragment (for messages and ``repr``)."""
    try:
        parts = urlsplit(url)
        host = parts.hostname or ""
        port = parts.port
    except ValueError:
        return "<unparsable URL>"
    if ":" in host:
        host = f"[{host}]"
    netloc = host if port is None else f"{host}:{port}"
    return urlunsplit((parts.scheme, netloc, parts.path, "", ""))


def secret_forms(*secrets: str | None) -> tuple[str, ...]:
    """The texts to redact: each secret (8+ characters) raw, JSON-escaped and URL-quoted."""
    forms: set[str] = set()
    for secret in secrets:
        if secret is None or len(secret) < _MIN_SCRUB_LEN:
            continue
        forms.update((secret, json.dumps(secret)[1:-1], quote(secret, safe=""), quote_plus(secret)))
    return tuple(sorted(forms, key=len, reverse=True))


def scrub_tokens(text: str) -> str:
    """Redact bearer/basic credentials, ``api-key: value`` pairs and ``sk-…`` keys in ``text``."""
    bearer, pair, sk = _TOKEN_PATTERNS
    text = bearer.sub(lambda m: m.group(1) + REDACTED, text)
    text = pair.sub(lambda m: m.group(1) + m.group(2) + REDACTED, text)
    return sk.sub(lambda m: m.group(1) + REDACTED, text)


#: The transport's loggers: httpcore's DEBUG records print request and response headers verbatim.
TRANSPORT_LOGGERS = (
    "httpx",
    "httpcore.connection",
    "httpcore.http11",
    "httpcore.http2",
    "httpcore.proxy",
    "httpcore.socks",
)


class _TransportLogScrubber(logging.Filter):
    """Redacts registered secrets and token-like values from the transport's log records."""

    def __init__(self) -> None:
        super().__init__()
        self.secrets: set[str] = set()

    def filter(self, record: logging.LogRecord) -> bool:
        text = record.getMessage()
        clean = text
        for secret in sorted(self.secrets, key=len, reverse=True):
            clean = clean.replace(secret, REDACTED)
        clean = scrub_tokens(clean)
        if clean != text:
            record.msg, record.args = clean, None
        return True


_LOG_SCRUBBER = _TransportLogScrubber()


def scrub_transport_logs(secrets: tuple[str, ...]) -> None:
    """Keep ``secrets`` (and bearer/api-key tokens) out of httpx's and httpcore's log records."""
    _LOG_SCRUBBER.secrets.update(secrets)
    for name in TRANSPORT_LOGGERS:
        log = logging.getLogger(name)
        if _LOG_SCRUBBER not in log.filters:
            log.addFilter(_LOG_SCRUBBER)


def schema_name(schema: Mapping[str, Any]) -> str:
    """A ``response_format`` name (``[a-zA-Z0-9_-]{1,64}``) from the schema's title."""
    title = schema.get("title")
    name = _SCHEMA_NAME.sub("_", title)[:64] if isinstance(title, str) and title else "answer"
    return name or "answer"


def schema_instruction(schema: Mapping[str, Any]) -> str:
    """Prompt text asking for JSON that matches ``schema`` (used when a server rejects it)."""
    return (
        "\n\nAnswer with a single JSON object (no prose, no code fences) matching this JSON "
        f"Schema:\n{json.dumps(dict(schema), separators=(',', ':'))}"
    )


def build_body(
    *,
    model: str,
    prompt: str,
    image_urls: list[str],
    detail: str | None,
    temperature: float | None,
    max_tokens: int | None,
    max_tokens_field: str,
    seed: int | None,
    schema: Mapping[str, Any] | None,
) -> dict[str, Any]:
    """The JSON body of one ``POST /chat/completions`` request (one user message)."""
    content: list[dict[str, Any]] = [{"type": "text", "text": prompt}]
    for url in image_urls:
        image_url: dict[str, Any] = {"url": url}
        if detail is not None:
            image_url["detail"] = detail
        content.append({"type": "image_url", "image_url": image_url})
    body: dict[str, Any] = {"model": model, "messages": [{"role": "user", "content": content}]}
    if temperature is not None:
        body["temperature"] = temperature
    if max_tokens is not None:
        body[max_tokens_field] = max_tokens
    if seed is not None:
        body["seed"] = seed
    if schema is not None:
        body["response_format"] = {
            "type": "json_schema",
            "json_schema": {"name": schema_name(schema), "strict": True, "schema": dict(schema)},
        }
    return body


def error_message(body_text: str) -> str:
    """The ``error.message`` of an OpenAI-style error body, else a body excerpt."""
    try:
        payload = json.loads(body_text)
    except (ValueError, RecursionError):
        return excerpt(body_text.strip(), 200)
    if isinstance(payload, dict):
        err = payload.get("error")
        if isinstance(err, dict) and isinstance(err.get("message"), str):
            return excerpt(err["message"], 300)
        if isinstance(err, str):
            return excerpt(err, 300)
        if isinstance(payload.get("detail"), str):
            return excerpt(payload["detail"], 300)
    return excerpt(body_text.strip(), 200)


def extract_content(body_text: str, *, status_code: int) -> tuple[str, str | None]:
    """``(content, finish_reason)`` of ``choices[0]`` of a Chat Completions response.

    Raises:
        VLMResponseError: Malformed JSON, no choices, a refusal, ``finish_reason`` ``length`` or
            ``content_filter``, or empty content.
    """
    try:
        payload = json.loads(body_text)
    except (ValueError, RecursionError) as exc:
        raise VLMResponseError(
            f"the server answered HTTP {status_code} with a body that is not JSON: "
            f"{excerpt(body_text, 200)!r}",
            raw=body_text,
            status_code=status_code,
        ) from exc
    if not isinstance(payload, dict):
        raise VLMResponseError(
            "the response is not a JSON object", raw=body_text, status_code=status_code
        )
    choices = payload.get("choices")
    if not isinstance(choices, list) or not choices or not isinstance(choices[0], dict):
        raise VLMResponseError(
            "the response has no choices", raw=body_text, status_code=status_code
        )
    choice = choices[0]
    message = choice.get("message")
    if not isinstance(message, dict):
        raise VLMResponseError("choices[0] has no message", raw=body_text, status_code=status_code)
    refusal = message.get("refusal")
    if isinstance(refusal, str) and refusal.strip():
        raise VLMResponseError(
            f"the model refused: {excerpt(refusal, 200)!r}", raw=refusal, status_code=status_code
        )
    finish = choice.get("finish_reason")
    content = message.get("content")
    if isinstance(content, list):  # some servers return content parts
        content = "".join(
            p.get("text", "")
            for p in content
            if isinstance(p, dict) and isinstance(p.get("text"), str)
        )
    text = content if isinstance(content, str) else ""
    if finish == "length":
        raise VLMResponseError(
            "the answer was cut off (finish_reason 'length'); raise max_tokens",
            raw=text,
            status_code=status_code,
        )
    if finish == "content_filter":
        raise VLMResponseError(
            "the answer was withheld by the server's content filter",
            raw=text,
            status_code=status_code,
        )
    if not text.strip():
        raise VLMResponseError(
            "the model returned empty content", raw=body_text, status_code=status_code
        )
    return text, finish if isinstance(finish, str) else None


def should_retry(status_code: int, headers: Mapping[str, str]) -> bool:
    """OpenAI SDK rule: ``x-should-retry`` wins; else 408, 409, 429 and ≥ 500."""
    flag = headers.get("x-should-retry", "").strip().lower()
    if flag == "true":
        return True
    if flag == "false":
        return False
    return status_code in RETRY_STATUSES or status_code >= 500


def retry_after_s(headers: Mapping[str, str] | None) -> float | None:
    """Seconds from ``retry-after-ms`` or ``retry-after`` (seconds or an HTTP date); None if absent/bad."""
    if not headers:
        return None
    ms = headers.get("retry-after-ms")
    if ms is not None:
        try:
            value = float(ms) / 1000.0
        except ValueError:
            value = math.nan
        if math.isfinite(value):
            return value
    ra = headers.get("retry-after")
    if ra is None:
        return None
    try:
        value = float(ra)
    except ValueError:
        try:
            when = email.utils.parsedate_to_datetime(ra)
        except (TypeError, ValueError, IndexError):
            return None
        if when is None:  # pragma: no cover - older Pythons
            return None
        return when.timestamp() - time.time()
    return value if math.isfinite(value) else None


def retry_delay(
    attempt: int,
    headers: Mapping[str, str] | None,
    *,
    initial_s: float,
    max_s: float,
    max_retry_after_s: float,
    jitter: float,
) -> float:
    """Seconds to wait before retry number ``attempt + 1`` (``attempt`` counts from 0).

    A server's ``Retry-After`` is honoured when ``0 < value <= max_retry_after_s``; otherwise
    ``min(initial_s · 2^attempt, max_s) · (1 − 0.25·jitter)`` with ``jitter`` in [0, 1).
    """
    ra = retry_after_s(headers)
    if ra is not None and 0 < ra <= max_retry_after_s:
        return ra
    return min(initial_s * (2.0**attempt), max_s) * (1.0 - 0.25 * jitter)


def status_error(
    status_code: int,
    body_text: str,
    *,
    base_url: str,
    has_key: bool,
    api_key_env: str,
    request_id: str | None,
) -> VLMError:
    """A :class:`VLMError` for a non-2xx answer, with a hint for authentication failures."""
    msg = error_message(body_text)
    rid = f" (request id {request_id})" if request_id else ""
    if status_code in (401, 403):
        hint = (
            f"no API key was sent: pass api_key=... or set the {api_key_env} environment variable"
            if not has_key
            else f"the API key was refused; check the key passed as api_key or in {api_key_env}"
        )
        text = f"{base_url} answered HTTP {status_code} (authentication){rid}: {hint}. Server said: {msg}"
    else:
        text = f"{base_url} answered HTTP {status_code}{rid}: {msg}"
    return VLMError(text, status_code=status_code, body=excerpt(body_text))


def looks_like_schema_rejection(status_code: int, body_text: str) -> bool:
    """Whether a 4xx answer probably means "response_format / json_schema is not supported"."""
    if status_code not in (400, 404, 415, 422, 501):
        return False
    low = body_text.lower()
    return any(
        w in low
        for w in (
            "response_format",
            "json_schema",
            "schema",
            "structured",
            "not supported",
            "unsupported",
            "grammar",
        )
    )


def validate_json(value: Any, schema: Mapping[str, Any], path: str = "$") -> str | None:
    """Check ``value`` against a JSON Schema subset; return the first problem or None.

    Covers type, enum, required, properties, additionalProperties, minimum, maximum and items.
    """
    types = schema.get("type")
    if isinstance(types, str):
        types = [types]
    if types is not None and not any(_is_type(value, t) for t in types):
        return f"{path}: expected {'/'.join(types)}, got {type(value).__name__}"
    if "enum" in schema and value not in schema["enum"]:
        return f"{path}: {value!r} is not one of {schema['enum']}"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if "minimum" in schema and value < schema["minimum"]:
            return f"{path}: {value} < minimum {schema['minimum']}"
        if "maximum" in schema and value > schema["maximum"]:
            return f"{path}: {value} > maximum {schema['maximum']}"
    if isinstance(value, dict):
        props = schema.get("properties", {})
        for key in schema.get("required", []):
            if key not in value:
                return f"{path}: missing required key {key!r}"
        if schema.get("additionalProperties") is False:
            extra = sorted(set(value) - set(props))
            if extra:
                return f"{path}: unexpected keys {extra}"
        for key, sub in props.items():
            if key in value and isinstance(sub, Mapping):
                problem = validate_json(value[key], sub, f"{path}.{key}")
                if problem:
                    return problem
    if isinstance(value, list) and isinstance(schema.get("items"), Mapping):
        for i, item in enumerate(value):
            problem = validate_json(item, schema["items"], f"{path}[{i}]")
            if problem:
                return problem
    return None


def _is_type(value: Any, t: str) -> bool:
    if t == "object":
        return isinstance(value, dict)
    if t == "array":
        return isinstance(value, list)
    if t == "string":
        return isinstance(value, str)
    if t == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if t == "number":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if t == "boolean":
        return isinstance(value, bool)
    if t == "null":
        return value is None
    return True


_FENCE_TAG = re.compile(r"[a-zA-Z0-9_-]*")


def _unfence(text: str) -> str:
    """The inside of a whole-text code fence (```` ```json … ``` ````), else ``text``; linear time."""
    if len(text) < 6 or not (text.startswith("```") and text.endswith("```")):
        return text
    tag = _FENCE_TAG.match(text, 3)
    start = tag.end() if tag else 3
    return text[start:-3].strip()


def check_structured(text: str, schema: Mapping[str, Any], *, status_code: int) -> None:
    """Raise :class:`VLMResponseError` unless ``text`` is JSON valid against ``schema``."""
    stripped = _unfence(text.strip())
    try:
        value = json.loads(stripped)
    except (ValueError, RecursionError) as exc:
        raise VLMResponseError(
            "structured output requested but the answer is not JSON",
            raw=text,
            status_code=status_code,
        ) from exc
    problem = validate_json(value, schema)
    if problem:
        raise VLMResponseError(
            f"the answer does not match the requested schema: {problem}",
            raw=text,
            status_code=status_code,
        )
