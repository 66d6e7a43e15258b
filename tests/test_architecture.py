"""The package's import graph has no cycles.

The graph is built from the source alone (`ast`, nothing is imported): an edge a -> b for every `import b` /
`from b import x` that runs when module a is imported, i.e. outside function bodies and outside
`if TYPE_CHECKING:` blocks (the module-level graph); the second graph also counts the imports inside
functions (a deferred import that closes a loop hides a cycle from the module-level graph, it does not remove
it). `from p import y` where p.y is a submodule is an edge to p.y (else to p); relative imports are resolved
against a's package. A package's `__init__` is the module named after the package; the implicit import of
parent packages is not an edge (a package importing its own submodules is not a cycle).
"""

from __future__ import annotations

import ast
from pathlib import Path

import brdffit

ROOT = Path(brdffit.__file__).resolve().parent
PACKAGE = "brdffit"

def _module_names() -> dict[str, Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join((PACKAGE, *parts))] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _import_nodes(body, deferred: bool = False):
    """Import statements executed at import time: recurse into if/try/with/class blocks, and into function
    bodies only when `deferred`."""
    for node in body:
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            if deferred:
                yield from (n for n in ast.walk(node) if isinstance(n, ast.Import | ast.ImportFrom))
        elif isinstance(node, ast.If):
            if not _is_type_checking(node.test):
                yield from _import_nodes(node.body, deferred)
            yield from _import_nodes(node.orelse, deferred)
        else:
            for field in ("body", "orelse", "finalbody", "handlers"):
                yield from _import_nodes(getattr(node, field, None) or [], deferred)


def import_graph(deferred: bool = False) -> dict[str, set[str]]:
    """module -> the package modules it imports at module level (and inside functions too, if `deferred`)."""
    modules = _module_names()
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        is_pkg = path.name == "__init__.py"
        package = name if is_pkg else name.rpartition(".")[0]
        edges: set[str] = set()
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in _import_nodes(tree.body, deferred):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                if node.level:
                    base = package.split(".")
                    base = base[: len(base) - (node.level - 1)]
                    src = ".".join(base + ([node.module] if node.module else []))
                else:
                    src = node.module
                targets = [f"{src}.{a.name}" if f"{src}.{a.name}" in modules else src for a in node.names]
            edges.update(t for t in targets if t in modules and t != name)
        graph[name] = edges
    return graph


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Components with more than one module (Tarjan 1972), each sorted, in sorted order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def a_cycle(graph: dict[str, set[str]], comp: list[str]) -> list[str]:
    """One concrete cycle inside a strongly connected component: [m0, m1, ..., m0]."""
    members = set(comp)
    start = comp[0]
    parent = {start: None}
    queue = [start]
    while queue:  # breadth-first from start; the first edge back to start closes a shortest cycle
        v = queue.pop(0)
        for w in sorted(graph[v] & members):
            if w == start:
                path = [v]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])
                return [*reversed(path), start]
            if w not in parent:
                parent[w] = v
                queue.append(w)
    raise AssertionError(f"{comp} is not strongly connected")


def _describe(graph, comps) -> str:
    return "\n".join(" -> ".join(a_cycle(graph, c)) + f"   (component: {', '.join(c)})" for c in comps)


def test_cycle_finder_on_a_small_graph():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"f"}, "f": {"e"}, "g": {"a"}}
    assert strongly_connected(g) == [["a", "b", "c"], ["e", "f"]]
    assert a_cycle(g, ["a", "b", "c"]) == ["a", "b", "c", "a"]
    assert strongly_connected({"a": {"b"}, "b": set()}) == []


def test_graph_sees_known_edges():
    """The parser finds edges of every form used in the package (so an empty cycle list means something)."""
    g = import_graph()
    assert "brdffit.errors" in g["brdffit.data.merl"]  # from brdffit.errors import DataError
    assert "brdffit.fit.varpro" in g["brdffit.fit.engine"]  # from brdffit.fit.varpro import ...
    assert "brdffit.render.scene" in g["brdffit.render"]  # a package __init__ importing its submodule
    assert "brdffit.measure" in g["brdffit.fit.varpro"]
    assert "brdffit.models" not in g["brdffit.data.synthetic"]  # imported inside a function only
    assert "brdffit.models" in import_graph(deferred=True)["brdffit.data.synthetic"]


def test_no_import_cycles():
    """Module-level imports form no cycle (no exceptions)."""
    g = import_graph()
    comps = strongly_connected(g)
    assert not comps, "import cycles in brdffit:\n" + _describe(g, comps)


def test_no_deferred_import_cycles():
    """With imports inside functions counted too, there is no cycle either."""
    g = import_graph(deferred=True)
    comps = strongly_connected(g)
    assert not comps, "import cycles in brdffit (counting imports inside functions):\n" + _describe(g, comps)


def test_public_class_names_are_unique():
    """One name per concept: no two modules define a public class of the same name."""
    where: dict[str, list[str]] = {}
    for name, path in _module_names().items():
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                where.setdefault(node.name, []).append(name)
    dups = {k: v for k, v in where.items() if len(v) > 1}
    assert not dups, f"classes defined in more than one module: {dups}"


def test_no_module_over_500_lines():
    """One small module per concept: a module that grows past ~500 lines holds more than one."""
    long = {name: n for name, path in _module_names().items() if (n := len(path.read_text().splitlines())) > 500}
    assert not long, f"modules over 500 lines: {long}"


def test_import_changes_no_global_state():
    """`import brdffit` (and its main packages) leaves JAX in float32 and matplotlib's backend alone, and makes
    no JAX array at import (one made then would keep float32 after `enable_x64()`: JAX warns, here an error)."""
    import subprocess
    import sys

    code = (
        "import matplotlib; matplotlib.use('svg'); import jax\n"
        "import brdffit, brdffit.models, brdffit.fit, brdffit.report, brdffit.plots, brdffit.render, brdffit.export\n"
        "print(jax.config.jax_enable_x64, matplotlib.get_backend())"
    )
    argv = [sys.executable, "-W", "error:Explicitly requested dtype:UserWarning", "-c", code]
    res = subprocess.run(argv, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    out = res.stdout.split()
    assert out == ["False", "svg"], out
