"""No import circle anywhere in the project: the import graph of the project's modules
(every ``import``, at module level or inside a function) has no cycle."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("app", "sim", "worlds", "teacher", "reservoir")


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """module -> the project modules it imports (``from a.b import c`` counts a.b.c when that is a module)."""
    modules = _modules()
    graph = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text("utf-8"))):
            if isinstance(node, ast.Import):
                deps.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                for alias in node.names:
                    full = f"{base}.{alias.name}"
                    deps.add(full if full in modules else base)
        graph[name] = {d for d in deps if d in modules and d != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, out, counter = {}, {}, [], set(), [], [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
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
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_checker_finds_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circle_in_the_project():
    graph = import_graph()
    assert "app.lab.dashboard" in graph and "app.lab.panels.editor" in graph["app.lab.dashboard"]
    assert cycles(graph) == []


def test_only_the_dashboard_and_its_panels_import_viser():
    importers = sorted(name for name, path in _modules().items()
                       if any(isinstance(n, (ast.Import, ast.ImportFrom))
                              and any(a.name.split(".")[0] == "viser" for a in n.names)
                              | ((getattr(n, "module", None) or "").split(".")[0] == "viser")
                              for n in ast.walk(ast.parse(path.read_text("utf-8")))))
    assert importers and all(n == "app.lab.dashboard" or n.startswith("app.lab.panels.") for n in importers), importers


def test_no_lab_module_is_long():
    long = {p.name: n for p in (ROOT / "app" / "lab").rglob("*.py")
            if (n := len(p.read_text("utf-8").splitlines())) > 430}
    assert long == {}
