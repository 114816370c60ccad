"""The module graph of ``src/spotlight``: no import cycle, and imports point down the layers.

The graph is built from the AST of every module, so it sees what a runtime check would miss:
imports inside functions (which close cycles lazily) and imports under ``TYPE_CHECKING``.
Both count. A function-level import runs later but is still a dependency, and DESIGN.md
forbids two modules importing each other "not even inside a function". A type-only import is
a dependency too: a module cannot be type-checked or understood without the one it names.
So a layer may not name an upper layer even in an annotation. The one exemption is the
package root: ``spotlight/__init__.py`` re-exports every subpackage lazily (``__getattr__``
plus a ``TYPE_CHECKING`` block for the type checker), so it is left out of the graph.

Layers, bottom to top (DESIGN.md "Layout"): the foundation (values, frames, errors, checks);
the pure operators; the robot interface; ``pipeline``; ``explore`` and ``eval``; then
``sim``, ``viz``, ``cli`` and ``testing``. A module may import its own top-level package and
any lower layer; an operator imports another operator only where ``OPERATOR_IMPORTS`` says
so. Only ``eval``, ``cli`` and ``testing`` may import ``sim``, ``eval``, ``cli`` or ``viz``, and
``viz`` may import ``sim`` (it draws simulator worlds).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

import spotlight

SRC = Path(spotlight.__file__).resolve().parent

# Top-level names (modules or packages under spotlight/) by layer, bottom first.
LAYERS: tuple[frozenset[str], ...] = (
    frozenset(
        {
            "errors",
            "geometry",
            "types",
            "_checks",
            "_config",
            "_typing",
            "_deps",
            "_progress",
            "_version",
        }
    ),
    frozenset(
        {"detect", "bbox_refine", "pose", "affordance", "lifting", "articulated", "scene_graph"}
    ),
    frozenset({"robot", "_steps"}),
    frozenset({"pipeline"}),
    frozenset({"explore", "eval"}),
    frozenset({"sim", "viz", "cli", "testing"}),
)
# An operator imports the foundation and, of the other operators, only these.
OPERATOR_IMPORTS: dict[str, frozenset[str]] = {
    "articulated": frozenset({"pose"}),
    "lifting": frozenset({"pose"}),
    "scene_graph": frozenset({"lifting"}),
}
TOP_ONLY = frozenset({"sim", "eval", "cli", "viz"})
TOP_ONLY_IMPORTERS = frozenset({"eval", "cli", "testing"})

# Known upward imports that the composition redesign (pipeline.py, explore/, eval/) removes.
# Each entry is (importing module, imported module).
KNOWN_EXCEPTIONS: frozenset[tuple[str, str]] = frozenset()


def _module_name(path: Path) -> str:
    parts = ("spotlight", *path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


MODULES = _modules()


def _package_of(name: str) -> str:
    """The package a module's relative imports resolve against."""
    return name if MODULES[name].name == "__init__.py" else name.rpartition(".")[0]


def _resolve(owner: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = _package_of(owner)
    for _ in range(node.level - 1):
        base = base.rpartition(".")[0]
    return f"{base}.{node.module}" if node.module else base


def _imports(owner: str) -> Iterator[str]:
    """Every ``spotlight`` module that ``owner`` imports, at any depth of its AST."""
    tree = ast.parse(MODULES[owner].read_text(), filename=str(MODULES[owner]))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            module = _resolve(owner, node)
            # `from pkg import sub` imports the module pkg.sub, not a name of pkg/__init__.
            subs = [f"{module}.{alias.name}" for alias in node.names]
            targets = [s for s in subs if s in MODULES]
            if len(targets) < len(subs):
                targets.append(module)
        else:
            continue
        for target in targets:
            if target in MODULES and target != owner:
                yield target


def _graph() -> dict[str, set[str]]:
    return {
        name: set(_imports(name)) for name in MODULES if name != "spotlight"
    }  # the root re-exports lazily


GRAPH = _graph()


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _layer(top: str) -> int:
    for index, layer in enumerate(LAYERS):
        if top in layer:
            return index
    raise AssertionError(f"spotlight.{top} is in no layer; add it to LAYERS in {__file__}")


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle as a path ``[a, b, ..., a]``, or None (iterative DFS, three colours)."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    for start in sorted(graph):
        if start in state:
            continue
        stack: list[tuple[str, Iterator[str]]] = [(start, iter(sorted(graph[start])))]
        path = [start]
        state[start] = 1
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                path.pop()
                state[node] = 2
            elif state.get(child) == 1:
                return [*path[path.index(child) :], child]
            elif child not in state and child in graph:
                state[child] = 1
                path.append(child)
                stack.append((child, iter(sorted(graph[child]))))
    return None


def test_the_graph_sees_relative_and_function_level_imports() -> None:
    # Self-checks of the walker on imports known to exist, so an empty graph cannot pass.
    assert "spotlight.errors" in GRAPH["spotlight.types"]
    assert any(GRAPH[name] for name in GRAPH if name.startswith("spotlight.detect."))
    assert len(GRAPH) > 50


def test_find_cycle_reports_the_path() -> None:
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle() -> None:
    cycle = _find_cycle(GRAPH)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def _edges() -> list[tuple[str, str]]:
    return sorted((a, b) for a, targets in GRAPH.items() for b in targets)


def test_every_top_level_name_has_a_layer() -> None:
    for name in MODULES:
        if name != "spotlight":
            _layer(_top(name))


@pytest.mark.parametrize(("owner", "target"), _edges(), ids=lambda m: m.removeprefix("spotlight."))
def test_imports_point_down_the_layers(owner: str, target: str) -> None:
    if (owner, target) in KNOWN_EXCEPTIONS:
        pytest.skip("known exception, removed by the composition redesign")
    src, dst = _top(owner), _top(target)
    if src == dst:
        return
    if dst in TOP_ONLY:
        allowed = TOP_ONLY_IMPORTERS | ({"viz"} if dst == "sim" else set())
        assert src in allowed, f"{owner} imports {target}; only eval, cli and testing may"
    else:
        assert _layer(dst) <= _layer(src), f"{owner} imports {target}, from a higher layer"
    if _layer(src) == _layer(dst) == _layer("detect"):
        assert dst in OPERATOR_IMPORTS.get(src, frozenset()), (
            f"{owner} imports {target}: operators stay independent (OPERATOR_IMPORTS)"
        )
