"""Guards against regrowth: module and function sizes, node files, import cycles.

The limits are the architecture's: a module under ``src`` at most 600 lines, a node file
(``node.py``) at most 450, a function at most 80 (decorators and docstring included), and no
import cycle between a package's modules. ``RATCHET`` lists what was over a limit when the
guard landed, each at the size it had then: an entry may shrink, never grow, and must be
removed once under the limit, so that the list can only get shorter.
"""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SRC = REPO / "src"
MODULE_MAX_LINES = 600
NODE_MAX_LINES = 450
FUNCTION_MAX_LINES = 80
#: Over a limit when the guard landed: path (relative to src) or "path:function" -> lines.
RATCHET: dict[str, int] = {}


def _sources() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py") if "build" not in p.parts)


def _lines(path: Path) -> int:
    return len(path.read_text().splitlines())


def _oversize() -> dict[str, tuple[int, int]]:
    """Everything over its limit: key -> (lines, limit)."""
    found: dict[str, tuple[int, int]] = {}
    for path in _sources():
        rel = path.relative_to(SRC).as_posix()
        limit = NODE_MAX_LINES if path.name == "node.py" else MODULE_MAX_LINES
        if (n := _lines(path)) > limit:
            found[rel] = (n, limit)
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                start = min([node.lineno, *(d.lineno for d in node.decorator_list)])
                length = (node.end_lineno or node.lineno) - start + 1
                if length > FUNCTION_MAX_LINES:
                    found[f"{rel}:{node.name}"] = (length, FUNCTION_MAX_LINES)
    return found


def test_no_module_node_file_or_function_is_over_its_limit():
    found = _oversize()
    new = {k: v for k, v in found.items() if k not in RATCHET}
    assert not new, f"over the limit (lines, limit): {new}"
    grown = {
        k: (found[k][0], RATCHET[k]) for k in RATCHET if k in found and found[k][0] > RATCHET[k]
    }
    assert not grown, f"ratchet entries that grew (lines now, then): {grown}"
    done = sorted(k for k in RATCHET if k not in found)
    assert not done, f"under the limit now: remove from RATCHET: {done}"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(path.parents[len(path.relative_to(SRC).parts) - 2]).parts)
    parts[-1] = parts[-1].removesuffix(".py")
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, module: str) -> set[str]:
    """First-party modules ``path`` imports at any depth, except under TYPE_CHECKING."""
    tree = ast.parse(path.read_text())
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skipped |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    found: set[str] = set()
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            found.add(base)
            found |= {f"{base}.{a.name}" for a in node.names}
    return found


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in _sources() if "vel_gripper_" in p.as_posix()}
    return {
        name: {m for m in _imports(path, name) if m in modules and m != name}
        for name, path in modules.items()
    }


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle_between_modules():
    graph = _graph()
    assert "vel_gripper_common.executors" in graph  # the scan sees the packages
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []
