"""Lazy imports of heavy or optional dependencies with a message naming the extra."""

from __future__ import annotations

import importlib
from types import ModuleType

from spotlight.errors import MissingDependencyError

__all__ = ["require"]


def require(module: str, *, extra: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingDependencyError` saying how to install it.

    Args:
        module: Dotted module name, e.g. ``"open3d"``.
        extra: The spotlight extra that brings it (``"core"`` for a core dependency).
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        hint = "pip install spotlight" if extra == "core" else f"pip install 'spotlight[{extra}]'"
        raise MissingDependencyError(
            f"{module!r} is needed here: {hint}", module=module, extra=extra
        ) from exc
