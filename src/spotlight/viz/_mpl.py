"""Lazy matplotlib import shared by the figure modules."""

from __future__ import annotations

from types import ModuleType

from spotlight._deps import require

__all__ = ["pyplot"]


def pyplot() -> ModuleType:
    """Return ``matplotlib.pyplot`` with the non-interactive Agg backend unless one is set."""
    mpl = require("matplotlib", extra="viz")
    if mpl.get_backend().lower() not in {"agg", "module://matplotlib_inline.backend_inline"}:
        mpl.use("Agg")
    return require("matplotlib.pyplot", extra="viz")
