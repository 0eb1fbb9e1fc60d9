"""The project's own import graph, read from the source (nothing is imported or run).

Every ``import`` / ``from … import`` naming the package counts, wherever it stands: at module
level, inside a function (a lazy import still ties the two modules together) or under
``if TYPE_CHECKING:`` (a type named across layers is a dependency across layers).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Import:
    """One import statement: ``importer`` imports ``imported`` (dotted module names) at
    ``line`` of the importer's file."""

    importer: str
    imported: str
    line: int


@dataclass(frozen=True)
class SourceModule:
    """A module of the package: dotted ``name``, its ``path`` and whether it is a
    package's ``__init__``."""

    name: str
    path: Path
    is_package: bool


def modules(root: Path, package: str) -> dict[str, SourceModule]:
    """Every ``.py`` file under ``root`` (the folder of ``package``) by dotted name."""
    found: dict[str, SourceModule] = {}
    for path in sorted(root.rglob("*.py")):
        parts = (package,) + path.relative_to(root).with_suffix("").parts
        is_package = parts[-1] == "__init__"
        name = ".".join(parts[:-1] if is_package else parts)
        found[name] = SourceModule(name, path, is_package)
    return found


def _absolute(module: SourceModule, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.name.split(".")
    if not module.is_package:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(module: SourceModule, known: dict[str, SourceModule],
               package: str) -> Iterator[Import]:
    """The imports of ``module`` that name ``package``; ``from pkg import sub`` of a
    submodule ``sub`` counts as an import of ``pkg.sub``."""
    tree = ast.parse(module.path.read_text(encoding="utf-8"), filename=str(module.path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == package or alias.name.startswith(package + "."):
                    yield Import(module.name, alias.name, node.lineno)
        elif isinstance(node, ast.ImportFrom):
            target = _absolute(module, node)
            if target != package and not target.startswith(package + "."):
                continue
            subs = [f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in known]
            if subs:
                yield from (Import(module.name, sub, node.lineno) for sub in subs)
            if len(subs) < len(node.names):
                yield Import(module.name, target, node.lineno)


def import_graph(root: Path, package: str) -> tuple[dict[str, SourceModule], list[Import]]:
    """The package's modules and every import between them."""
    known = modules(root, package)
    edges = [imp for module in known.values() for imp in imports_of(module, known, package)
             if imp.imported in known and imp.imported != imp.importer]
    return known, edges


def circles(edges: list[Import]) -> list[list[str]]:
    """The import circles: each strongly connected set of two or more modules, sorted
    (Tarjan's algorithm, iterative)."""
    graph: dict[str, set[str]] = {}
    for imp in edges:
        graph.setdefault(imp.importer, set()).add(imp.imported)
        graph.setdefault(imp.imported, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                members = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    members.append(member)
                    if member == node:
                        break
                if len(members) > 1:
                    found.append(sorted(members))
    return sorted(found)
