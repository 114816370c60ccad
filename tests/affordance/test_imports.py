"""Import direction and weight: affordance uses only the foundation and light third-party code."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import spotlight.affordance as aff

SRC = Path(aff.__file__).resolve().parent
ALLOWED = {
    "spotlight.types",
    "spotlight.geometry",
    "spotlight.errors",
    "spotlight._checks",
    "spotlight._config",
    "spotlight._typing",
}


def test_imports_only_the_foundation() -> None:
    seen: set[str] = set()
    for path in SRC.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.ImportFrom)
                and node.module
                and node.module.startswith("spotlight")
            ):
                seen.add(node.module)
            elif isinstance(node, ast.Import):
                seen.update(a.name for a in node.names if a.name.startswith("spotlight"))
    outside = {m for m in seen if not m.startswith("spotlight.affordance")} - ALLOWED
    assert not outside, outside
    assert "spotlight.types" in seen


def test_import_is_light() -> None:
    code = "import sys, spotlight.affordance; print(sorted(m for m in ('torch', 'open3d', 'cv2', 'spotlight.sim') if m in sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.strip() == "[]"


def test_all_complete() -> None:
    """(The order of ``__all__`` is checked for every module by tests/test_package.py.)"""
    for name in aff.__all__:
        assert hasattr(aff, name), name
