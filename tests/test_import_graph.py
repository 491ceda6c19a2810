"""The import graph of ``lagrangelab`` has no cycle, function-level imports included.

A cycle hidden behind an import inside a function still ties the two modules together:
neither can be read, tested or changed without the other, and the import order decides
whether the program starts. grimp (the graph library of import-linter) records every
``import`` statement wherever it stands, so an import moved into a function to dodge a
cycle at start-up is still an edge here. The layers themselves are import-linter
contracts in ``pyproject.toml`` (``lint-imports``, run by ``make lint`` and below).
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path

import grimp

ROOT = Path(__file__).resolve().parents[1]


def _graph() -> grimp.ImportGraph:
    return grimp.build_graph("lagrangelab", cache_dir=None)


def strongly_connected(edges: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components (iterative), those with more than one node.

    >>> strongly_connected({"a": {"b"}, "b": {"a"}, "c": {"a"}})
    [['a', 'b']]
    """
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    for start in sorted(edges):
        if start in index:
            continue
        work = [(start, iter(sorted(edges[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges.get(w, ())))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return out


def _cycle_through(graph: grimp.ImportGraph, component: list[str]) -> str:
    """One concrete cycle of a component, with the line of each import: the thing to fix."""
    first = component[0]
    back = None
    for w in sorted(graph.find_modules_directly_imported_by(first)):
        if w in component:
            chain = graph.find_shortest_chain(importer=w, imported=first)
            if chain is not None and (back is None or len(chain) < len(back)):
                back = chain
    path = [first, *(back or ())]
    hops = []
    for a, b in itertools.pairwise(path):
        lines = [d["line_number"] for d in graph.get_import_details(importer=a, imported=b)]
        hops.append(f"{a} -> {b} (line {', '.join(map(str, lines))})")
    return "\n    ".join(hops)


def test_the_import_graph_has_no_cycle():
    graph = _graph()
    modules = graph.modules
    edges = {m: set(graph.find_modules_directly_imported_by(m)) & modules for m in modules}
    cycles = strongly_connected(edges)
    assert not cycles, "import cycles in lagrangelab:\n" + "\n".join(
        f"  {len(c)} modules: {', '.join(c)}\n    {_cycle_through(graph, c)}" for c in cycles
    )


def _packages_above(module: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def with_package_inits(edges: dict[str, set[str]]) -> dict[str, set[str]]:
    """The edges Python follows at import time: importing ``a.b.c`` from outside ``a.b``
    first runs ``a/b/__init__.py`` (and ``a/__init__.py``), so the importer depends on them
    too. A package's own modules do not re-run it (it is already being imported).

    >>> edges = {"p.x": {"p.q.y"}, "p.q.y": set(), "p.q": set(), "p": set()}
    >>> sorted(with_package_inits(edges)["p.x"])
    ['p.q', 'p.q.y']
    """
    out: dict[str, set[str]] = {}
    for m, targets in edges.items():
        own = {*_packages_above(m), m}
        out[m] = set(targets)
        for t in targets:
            out[m] |= {a for a in _packages_above(t) if a not in own and a in edges}
    return out


def test_no_cycle_runs_through_a_package_init():
    """``from .api.guards import x`` runs ``api/__init__.py`` first: if that imports every
    route and a route imports the importer, the cycle is real though no module names it."""
    graph = _graph()
    modules = graph.modules
    edges = {m: set(graph.find_modules_directly_imported_by(m)) & modules for m in modules}
    cycles = strongly_connected(with_package_inits(edges))
    assert not cycles, f"import cycles through package __init__ files: {cycles}"


def test_a_cycle_hidden_in_a_function_is_found(tmp_path, monkeypatch):
    """The check above can fail: a throwaway package whose second module imports the
    first inside a function (the way cycles were hidden here) is one component."""
    pkg = tmp_path / "hidden_cycle"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from . import b\n")
    (pkg / "b.py").write_text("def f():\n    from . import a\n    return a\n")
    (pkg / "c.py").write_text("from . import a\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    graph = grimp.build_graph("hidden_cycle", cache_dir=None)
    edges = {m: set(graph.find_modules_directly_imported_by(m)) for m in graph.modules}
    cycles = strongly_connected(edges)
    assert cycles == [["hidden_cycle.a", "hidden_cycle.b"]]
    assert "hidden_cycle.b -> hidden_cycle.a (line 2)" in _cycle_through(graph, cycles[0])


def test_the_import_contracts_hold():
    """``lint-imports`` (the layers and independence contracts of pyproject.toml) passes:
    the same check as ``make lint``, here so that a run of the tests alone sees it too."""
    code = "from importlinter.cli import lint_imports_command as c; c(['--no-cache'])"
    r = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT / "server")},
    )
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
