"""An on-disk answer cache and record/replay wrapper for any :class:`~spotlight.affordance.VLMClient`.

Each answer is one JSON file named by the SHA-256 of ``(model, prompt, schema, image bytes)``,
written atomically (temporary file in the same folder, then :func:`os.replace`), so concurrent
writers (threads or processes) never leave a partial file and readers see either nothing or a
whole record. A re-run costs no requests; a recorded folder replays a session offline
(``mode="replay"`` fails loudly on a request that was never recorded).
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
        data = part.encode("utf-8")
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
        self._dir.mkdir(parents=True, exist_ok=True)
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
        """The stored answer for this request, or None."""
        path = self._path(cache_key(self.model, prompt, images, schema))
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            logger.warning("ignoring unreadable cache record %s: %s", path, exc)
            return None
        answer = record.get("answer") if isinstance(record, dict) else None
        return answer if isinstance(answer, str) else None

    def store(
        self,
        prompt: str,
        images: Sequence[ImageU8],
        answer: str,
        *,
        schema: Mapping[str, Any] | None = None,
    ) -> Path:
        """Write one answer atomically; returns its file."""
        key = cache_key(self.model, prompt, images, schema)
        path = self._path(key)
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
                json.dump(record, fh, ensure_ascii=False, default=str)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    def complete(
        self, prompt: str, images: Sequence[ImageU8], *, schema: Mapping[str, Any] | None = None
    ) -> str:
        """Answer from the cache, or ask the wrapped client (depending on ``mode``).

        Raises:
            VLMError: In ``"replay"`` mode, for a request that was never recorded; otherwise
                whatever the wrapped client raises (failures are not cached).
        """
        if self._mode != "record":
            hit = self.lookup(prompt, images, schema=schema)
            if hit is not None:
                with self._lock:
                    self.hits += 1
                return hit
            if self._mode == "replay" or self._client is None:
                raise VLMError(
                    f"replay: no recorded answer for this request in {self._dir} "
                    f"(model {self.model!r}, prompt {prompt[:60]!r}…); record it first with mode='read_write'"
                )
        answer = self._client.complete(prompt, images, schema=schema)  # type: ignore[union-attr]
        with self._lock:
            self.misses += 1
        self.store(prompt, images, answer, schema=schema)
        return answer
