"""One place for progress bars: tqdm to stderr on a TTY, periodic INFO logs otherwise."""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

__all__ = ["progress_iter"]

T = TypeVar("T")
logger = logging.getLogger(__name__)


def progress_iter(
    items: Iterable[T],
    *,
    desc: str,
    total: int | None = None,
    progress: bool = True,
    log_every_s: float = 10.0,
) -> Iterator[T]:
    """Yield ``items`` while showing progress.

    Args:
        items: What to iterate over.
        desc: Short label of the loop.
        total: Number of items, when ``items`` has no ``len``.
        progress: ``False`` turns all output off.
        log_every_s: Interval of the INFO log lines when stderr is not a TTY.
    """
    if total is None:
        try:
            total = len(items)  # type: ignore[arg-type]
        except TypeError:
            total = None
    if not progress:
        yield from items
        return
    if sys.stderr.isatty():
        try:
            from tqdm import tqdm
        except ImportError:  # pragma: no cover - tqdm is a dependency
            pass
        else:
            yield from tqdm(items, desc=desc, total=total, file=sys.stderr, leave=False)
            return
    last = time.monotonic()
    for i, item in enumerate(items, 1):
        yield item
        now = time.monotonic()
        if now - last >= log_every_s:
            last = now
            logger.info("%s: %d/%s", desc, i, total if total is not None else "?")
