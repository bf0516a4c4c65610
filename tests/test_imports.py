"""Imports between the packages go one way: no cycle among the modules of dec, hodge, meshing.

Every module is parsed with ``ast`` (nothing is imported). All ``import`` / ``from ... import``
statements that name one of the three packages are collected, at module level and inside
functions, classes, ``try`` and ``if`` blocks alike, except those under ``if TYPE_CHECKING:``
(annotations only, never executed). ``from pkg import name`` is an edge to the submodule
``pkg.name`` when that file exists, else to ``pkg`` (its ``__init__``). The implicit import of
a parent package when a submodule is imported is not an edge (otherwise every package that
re-exports its modules would be a cycle).

Layering asserted on top of acyclicity: ``dec`` imports neither ``hodge`` nor ``meshing``, and
``meshing`` does not import ``hodge``.
"""

from __future__ import annotations

import ast
import itertools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("dec", "hodge", "meshing")


def _module_files() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _module_files()


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(tree: ast.AST):
    """Import statements of a module, skipping the bodies of ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
            continue
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        stack.extend(ast.iter_child_nodes(node))


def _resolve(module: str, node: ast.ImportFrom) -> str | None:
    """Absolute name of the ``from`` part (relative imports resolved against ``module``)."""
    if node.level == 0:
        return node.module
    is_pkg = MODULES[module].name == "__init__.py"
    base = module.split(".")
    base = base if is_pkg else base[:-1]
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _ours(name: str | None) -> bool:
    return name is not None and name.split(".")[0] in PACKAGES


def _target(name: str) -> str:
    """The module a dotted name refers to (its longest prefix that is one of ours)."""
    parts = name.split(".")
    while parts and ".".join(parts) not in MODULES:
        parts.pop()
    return ".".join(parts) if parts else name


def _edges(module: str) -> dict[str, int]:
    """Imported modules of ours -> first line number."""
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"), str(MODULES[module]))
    out: dict[str, int] = {}
    for node in _import_nodes(tree):
        targets = []
        if isinstance(node, ast.Import):
            targets = [_target(a.name) for a in node.names if _ours(a.name)]
        else:
            src = _resolve(module, node)
            if _ours(src):
                for a in node.names:
                    sub = f"{src}.{a.name}"
                    targets.append(sub if sub in MODULES else _target(src))
        for t in targets:
            if t != module:
                out[t] = min(out.get(t, node.lineno), node.lineno)
    return out


GRAPH = {m: _edges(m) for m in MODULES}


def _find_cycle(graph: dict[str, dict[str, int]]) -> list[str] | None:
    """One cycle as a list of modules (first == last), or None. Iterative DFS, 3 colours."""
    colour = dict.fromkeys(graph, 0)
    for start in sorted(graph):
        if colour[start]:
            continue
        path = [start]
        iters = [iter(sorted(graph[start]))]
        colour[start] = 1
        while iters:
            nxt = next(iters[-1], None)
            if nxt is None:
                colour[path.pop()] = 2
                iters.pop()
                continue
            if nxt not in graph:
                continue
            if colour[nxt] == 1:
                return path[path.index(nxt):] + [nxt]
            if colour[nxt] == 0:
                colour[nxt] = 1
                path.append(nxt)
                iters.append(iter(sorted(graph[nxt])))
    return None


def _describe(cycle: list[str]) -> str:
    return " -> ".join(f"{a} (line {GRAPH[a][b]})" for a, b in itertools.pairwise(cycle)) \
        + f" -> {cycle[-1]}"


def test_every_module_parsed():
    for pkg in PACKAGES:
        assert pkg in MODULES, pkg
    for must in ("dec.complex", "dec.cohomology", "dec.metric", "dec.laplacian",
                 "dec.cochain", "dec.solvers"):
        assert must in MODULES, must


def test_the_cycle_finder_finds_cycles():
    # the checker itself: a known cycle, a known acyclic graph, TYPE_CHECKING is skipped
    assert _find_cycle({"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b": 1, "c": 1}, "b": {"c": 1}, "c": {}}) is None
    tree = ast.parse("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import dec.x\n"
                     "else:\n    import dec.y\ndef f():\n    import dec.z\n")
    names = sorted(a.name for n in _import_nodes(tree) if isinstance(n, ast.Import)
                   for a in n.names)
    assert names == ["dec.y", "dec.z"]


def test_dec_operators_do_not_import_the_complex():
    # the chosen direction: complex.py imports metric, laplacian, cohomology, never back
    for m in ("dec.metric", "dec.laplacian", "dec.cohomology", "dec.cochain", "dec.solvers"):
        assert "dec.complex" not in GRAPH[m], f"{m} imports dec.complex at run time"
    assert {"dec.metric", "dec.laplacian", "dec.cohomology"} <= set(GRAPH["dec.complex"])


def test_no_import_cycle_inside_dec():
    sub = {m: {t: n for t, n in e.items() if t.startswith("dec")}
           for m, e in GRAPH.items() if m.split(".")[0] == "dec"}
    cycle = _find_cycle(sub)
    assert cycle is None, "import cycle: " + _describe(cycle)


def test_no_import_cycle():
    cycle = _find_cycle(GRAPH)
    if cycle is not None:
        print("import cycle:", _describe(cycle))
    assert cycle is None, "import cycle: " + _describe(cycle)


@pytest.mark.parametrize(("lower", "upper"), [("dec", "hodge"), ("dec", "meshing"),
                                              ("meshing", "hodge")])
def test_layering(lower, upper):
    bad = [f"{m} imports {t} (line {n})" for m, e in GRAPH.items()
           if m.split(".")[0] == lower for t, n in e.items() if t.split(".")[0] == upper]
    assert not bad, "; ".join(bad)
