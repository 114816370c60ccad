"""The house rules the code is held to, checked on the AST of ``src/spotlight``.

- Only the ``pipeline`` package composes: no other function calls two of the four operators.
- Classes stay small (≤ 250 lines) and signatures short (≤ 10 parameters, pydantic configs
  apart).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "spotlight"
OPERATORS = {"detect", "refine_bbox", "estimate_pose", "predict_affordance"}
MAX_CLASS_LINES = 250
MAX_PARAMETERS = 10


def _modules() -> list[tuple[str, ast.Module]]:
    return [
        (str(p.relative_to(SRC)), ast.parse(p.read_text(), filename=str(p)))
        for p in sorted(SRC.rglob("*.py"))
    ]


def _called_name(call: ast.Call) -> str | None:
    f = call.func
    if isinstance(f, ast.Name):
        return f.id
    if isinstance(f, ast.Attribute):
        return f.attr
    return None


def _functions(tree: ast.AST) -> list[ast.FunctionDef | ast.AsyncFunctionDef]:
    return [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


def _own_calls(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> set[str]:
    """Names called in ``fn``'s body, not in functions nested inside it."""
    names: set[str] = set()
    stack: list[ast.AST] = list(fn.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            continue
        if isinstance(node, ast.Call) and (name := _called_name(node)) is not None:
            names.add(name)
        stack.extend(ast.iter_child_nodes(node))
    return names


def _is_pydantic_model(cls: ast.ClassDef) -> bool:
    return any(isinstance(b, ast.Name) and b.id == "BaseModel" for b in cls.bases)


def test_only_the_pipeline_composes_the_operators() -> None:
    offenders = []
    for rel, tree in _modules():
        if rel.startswith("pipeline/"):
            continue
        for fn in _functions(tree):
            used = _own_calls(fn) & OPERATORS
            if len(used) >= 2:
                offenders.append(f"{rel}:{fn.lineno} {fn.name} calls {sorted(used)}")
    assert not offenders, "compose in Pipeline, not here:\n" + "\n".join(offenders)


def test_classes_are_small() -> None:
    big = [
        f"{rel}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)"
        for rel, tree in _modules()
        for node in ast.walk(tree)
        if isinstance(node, ast.ClassDef)
        and node.end_lineno is not None
        and node.end_lineno - node.lineno + 1 > MAX_CLASS_LINES
    ]
    assert not big, f"classes over {MAX_CLASS_LINES} lines:\n" + "\n".join(big)


def test_signatures_are_short() -> None:
    long = []
    for rel, tree in _modules():
        configs = {
            id(fn)
            for cls in ast.walk(tree)
            if isinstance(cls, ast.ClassDef) and _is_pydantic_model(cls)
            for fn in _functions(cls)
        }
        for fn in _functions(tree):
            a = fn.args
            params = [*a.posonlyargs, *a.args, *a.kwonlyargs]
            n = len([p for p in params if p.arg not in ("self", "cls")])
            if n > MAX_PARAMETERS and id(fn) not in configs:
                long.append(f"{rel}:{fn.lineno} {fn.name} ({n} parameters)")
    assert not long, f"functions over {MAX_PARAMETERS} parameters:\n" + "\n".join(long)


def test_the_composition_rule_catches_a_violation(monkeypatch: pytest.MonkeyPatch) -> None:
    """The AST walk is not vacuous: a module outside the pipeline composing two operators fails."""
    bad = ast.parse("def f(d, image, box):\n    d.detect(image)\n    refine_bbox(image, box)\n")
    monkeypatch.setitem(globals(), "_modules", lambda: [("explore/x.py", bad)])
    with pytest.raises(AssertionError, match=r"explore/x\.py:1 f"):
        test_only_the_pipeline_composes_the_operators()
