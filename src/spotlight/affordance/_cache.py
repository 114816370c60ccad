"""An on-disk answer cache and record/replay wrapper for any :class:`~spotlight.affordance.VLMClient`.

Each answer is one JSON file named by the SHA-256 of ``(model, prompt, schema, image bytes)``,
written atomically (temporary file in the same folder, then :func:`os.replace`), so concurrent
writers (threads or processes) never leave a partial file and readers see either nothing or a
whole record. A re-run costs no requests; a recorded folder replays a session offline
(``mode="replay"`` fails loudly on a request that was never recorded).

A record is re-validated when read: it must be a JSON object for this very request (its ``key``),
with a string ``answer``, and when the request carried a structured-output schema the answer must
satisfy it (a JSON object with the schema's required keys, no others when
``additionalProperties`` is false, each value of the declared ``type``/``enum``/range). A record
that fails — unreadable, not UTF-8, nested too deeply, a folder in place of the file, another
request's answer, an answer off the schema — is logged and treated as a miss (replay mode then
raises :class:`~spotlight.errors.VLMError`); it is never served. A cache folder that cannot be
created or written raises :class:`~spotlight.errors.InvalidInputError` naming ``directory``.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal, TypeAlias

from spotlight._typing import ImageU8
from spotlight.affordance._images import check_rgb, image_digest_bytes
from spotlight.affordance._parse import MAX_ANSWER_CHARS, fenced_blocks
from spotlight.affordance._vlm import VLMClient
from spotlight.errors import InvalidInputError, VLMError

__all__ = ["CacheMode", "CachedVLMClient", "cache_key"]

logger = logging.getLogger(__name__)

CacheMode: TypeAlias = Literal["read_write", "replay", "record"]
_MODES = ("read_write", "replay", "record")


def cache_key(
    model: str, prompt: str, images: Sequence[ImageU8], schema: Mapping[str, Any] | None = None
) -> str:
    """Hex SHA-256 of the model name, prompt, schema (canonical JSON) and raw image pixels."""
    h = hashlib.sha256()
    for part in (model, prompt, json.dumps(schema, sort_keys=True, default=str)):
        data = part.encode("utf-8", "surrogatepass")  # same bytes for any valid str
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    for i, img in enumerate(images):
        data = image_digest_bytes(check_rgb(f"images[{i}]", img))
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()


class CachedVLMClient:
    """Wrap a client with an on-disk cache of its answers (record / replay).

    Args:
        client: The client to wrap; may be None in ``"replay"`` mode.
        directory: Cache folder (created if missing).
        mode: ``"read_write"`` (answer from the cache, else ask and store), ``"replay"`` (cache
            only; a miss raises :class:`~spotlight.errors.VLMError`) or ``"record"`` (always ask,
            overwrite the stored answer).
        model: Name in the key; default: ``client.model`` or the client's class name.

    Attributes:
        hits: Answers served from the cache.
        misses: Answers fetched from the wrapped client.

    Examples:
        >>> import tempfile, numpy as np
        >>> class Echo:
        ...     model = "echo"
        ...     def complete(self, prompt, images, *, schema=None):
        ...         return prompt.upper()
        >>> c = CachedVLMClient(Echo(), tempfile.mkdtemp())
        >>> c.complete("hi", [np.zeros((4, 4, 3), np.uint8)]), c.complete("hi", [np.zeros((4, 4, 3), np.uint8)])
        ('HI', 'HI')
        >>> (c.hits, c.misses)
        (1, 1)
    """

    def __init__(
        self,
        client: VLMClient | None,
        directory: str | os.PathLike[str],
        *,
        mode: CacheMode = "read_write",
        model: str | None = None,
    ) -> None:
        if mode not in _MODES:
            raise InvalidInputError(
                f"mode: expected one of {_MODES}, got {mode!r}", argument="mode"
            )
        if client is None and mode != "replay":
            raise InvalidInputError("client: needed unless mode='replay'", argument="client")
        self._client = client
        self._dir = Path(directory)
        try:
            self._dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InvalidInputError(
                f"directory: cannot use {str(self._dir)!r} as the cache folder: {exc}",
                argument="directory",
            ) from exc
        self._mode = mode
        name = model if model is not None else getattr(client, "model", None)
        self.model: str = name if isinstance(name, str) else type(client).__name__
        self.hits = 0
        self.misses = 0
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        return f"CachedVLMClient({self._client!r}, {str(self._dir)!r}, mode={self._mode!r})"

    @property
    def directory(self) -> Path:
        """The cache folder."""
        return self._dir

    def _path(self, key: str) -> Path:
        return self._dir / key[:2] / f"{key}.json"

    def lookup(
        self, prompt: str, images: Sequence[ImageU8], *, schema: Mapping[str, Any] | None = None
    ) -> str | None:
        """The stored answer for this request, or None (also for a record that fails validation)."""
        key = cache_key(self.model, prompt, images, schema)
        path = self._path(key)
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError, RecursionError) as exc:
            logger.warning("ignoring unreadable cache record %s: %s", path, exc)
            return None
        problem = _record_problem(record, key, schema)
        if problem is not None:
            logger.warning("ignoring invalid cache record %s: %s", path, problem)
            return None
        answer: str = record["answer"]
        return answer

    def store(
        self,
        prompt: str,
        images: Sequence[ImageU8],
        answer: str,
        *,
        schema: Mapping[str, Any] | None = None,
    ) -> Path:
        """Write one answer atomically; returns its file.

        Raises:
            InvalidInputError: Naming ``directory`` when the record cannot be written there (a
                file or folder in the way, no permission).
        """
        key = cache_key(self.model, prompt, images, schema)
        path = self._path(key)
        try:
            self._write(path, key, prompt, images, answer, schema)
        except OSError as exc:
            raise InvalidInputError(
                f"directory: cannot write the cache record {str(path)!r}: {exc}",
                argument="directory",
            ) from exc
        return path

    def _write(
        self,
        path: Path,
        key: str,
        prompt: str,
        images: Sequence[ImageU8],
        answer: str,
        schema: Mapping[str, Any] | None,
    ) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        record = {
            "key": key,
            "model": self.model,
            "prompt": prompt,
            "schema": schema,
            "n_images": len(images),
            "image_shapes": [list(map(int, getattr(im, "shape", ()))) for im in images],
            "answer": answer,
            "created_unix_s": time.time(),
        }
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{key[:8]}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                # ASCII escapes: any str (lone surrogates included) round-trips
                json.dump(record, fh, ensure_ascii=True, default=str)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    def complete(
        self, prompt: str, images: Sequence[ImageU8], *, schema: Mapping[str, Any] | None = None
    ) -> str:
        """Answer from the cache, or ask the wrapped client (depending on ``mode``).

        Raises:
            VLMError: In ``"replay"`` mode, for a request that was never recorded (or whose record
                failed validation); otherwise whatever the wrapped client raises (failures are not
                cached).
            InvalidInputError: Naming ``directory`` when the answer cannot be stored.
        """
        if self._mode != "record":
            hit = self.lookup(prompt, images, schema=schema)
            if hit is not None:
                with self._lock:
                    self.hits += 1
                return hit
            if self._mode == "replay" or self._client is None:
                raise VLMError(
                    f"replay: no recorded answer (none that passes validation) for this request in {self._dir} "
                    f"(model {self.model!r}, prompt {prompt[:60]!r}…); record it first with mode='read_write'"
                )
        answer = self._client.complete(prompt, images, schema=schema)  # type: ignore[union-attr]
        with self._lock:
            self.misses += 1
        self.store(prompt, images, answer, schema=schema)
        return answer


_JSON_TYPES: dict[str, tuple[type, ...]] = {
    "string": (str,),
    "integer": (int,),
    "number": (int, float),
    "boolean": (bool,),
    "object": (dict,),
    "array": (list,),
    "null": (type(None),),
}


def _record_problem(record: Any, key: str, schema: Mapping[str, Any] | None) -> str | None:
    """Why a cache record may not be served for request ``key``, or None when it may."""
    if not isinstance(record, dict):
        return f"expected a JSON object, got {type(record).__name__}"
    if record.get("key", key) != key:
        return "it holds the answer to another request (key mismatch)"
    answer = record.get("answer")
    if not isinstance(answer, str):
        return f"answer: expected a string, got {type(answer).__name__}"
    if len(answer) > MAX_ANSWER_CHARS:
        return f"answer: {len(answer)} characters, more than MAX_ANSWER_CHARS = {MAX_ANSWER_CHARS}"
    return None if schema is None else _schema_problem(answer, schema)


def _schema_problem(answer: str, schema: Mapping[str, Any]) -> str | None:
    """Why ``answer`` does not satisfy a flat object schema (the subset structured output uses).

    Checks ``required``, ``additionalProperties: false`` and each property's ``type``, ``enum``,
    ``minimum`` and ``maximum``; other keywords are not checked. An OpenAI-style wrapper
    ``{"name": ..., "schema": {...}}`` is unwrapped; a schema that is not an object schema with
    ``properties`` is not checked.
    """
    inner = schema.get("schema") if isinstance(schema.get("schema"), Mapping) else schema
    props = inner.get("properties") if isinstance(inner, Mapping) else None
    if inner is None or inner.get("type") != "object" or not isinstance(props, Mapping):
        return None
    text = answer.strip()
    if text.startswith("```"):
        text = next(fenced_blocks(text), text).strip()
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError):
        return "answer: not JSON although the request asked for structured output"
    if not isinstance(doc, dict):
        return f"answer: expected a JSON object, got {type(doc).__name__}"
    required = inner.get("required", [])
    missing = [k for k in required if isinstance(k, str) and k not in doc]
    if missing:
        return f"answer: missing {missing} required by the schema"
    if inner.get("additionalProperties") is False:
        extra = sorted(set(doc) - set(props))
        if extra:
            return f"answer: keys {extra} are not in the schema"
    for name, value in doc.items():
        spec = props.get(name)
        if isinstance(spec, Mapping):
            problem = _value_problem(value, spec)
            if problem is not None:
                return f"answer: {name}: {problem}"
    return None


def _value_problem(value: Any, spec: Mapping[str, Any]) -> str | None:
    kind = spec.get("type")
    if isinstance(kind, str) and kind in _JSON_TYPES:
        ok = isinstance(value, _JSON_TYPES[kind]) and not (
            kind in ("integer", "number") and isinstance(value, bool)
        )
        if not ok:
            return f"expected {kind}, got {type(value).__name__}"
    enum = spec.get("enum")
    if isinstance(enum, list) and value not in enum:
        return f"{str(value)[:40]!r} is not one of {enum}"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        low, high = spec.get("minimum"), spec.get("maximum")
        if isinstance(low, (int, float)) and value < low:
            return f"{value} is below the minimum {low}"
        if isinstance(high, (int, float)) and value > high:
            return f"{value} is above the maximum {high}"
    return None
