"""The shape rules of ``app/``, checked from the source: ``python -m app.devtools.layers``.

- **Layers.** Each top-level package (or module) of ``app`` sits in one layer of
  :data:`LAYERS` and imports only from layers below its own (or from itself): ``ui`` →
  ``teleop`` → ``sim``, ``record`` → ``seam`` → the stage packages ``perception``,
  ``gestures``, ``geometry``, ``robot``, ``sources`` → the base. Packages of one layer do
  not import each other. A layer rule broken on purpose goes in :data:`ALLOWED_UPWARD`
  with its reason.
- **No circles.** No two modules import each other, directly or round a loop.
- **Constructors** take at most :data:`MAX_INIT_PARAMS` parameters besides ``self``
  (pass the session or a small context instead); today's exceptions are
  :data:`ALLOWED_LONG_INITS`, each with its reason, a list meant to shrink.
- **Modules** are at most :data:`MAX_MODULE_LINES` lines.

Prints one line per problem and exits 1 when there is any, 0 when there is none.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from app.devtools.imports import Import, SourceModule, circles, import_graph

LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors",),
    ("types", "transform", "checks", "worker", "wheels", "images", "durable", "security"),
    ("config", "write_queue"),
    ("client",),
    ("perception", "gestures", "geometry", "robot", "sources"),
    ("seam",),
    ("sim", "record"),
    ("physics",),
    ("teleop",),
    ("ui",),
    ("bench", "cli", "devtools"),
)
"""Bottom to top. ``app`` itself (its ``__init__``) is below everything."""

MAX_INIT_PARAMS = 6
MAX_MODULE_LINES = 400

ALLOWED_UPWARD: dict[tuple[str, str], str] = {}
"""(importer, imported) module pairs allowed against the layer rule, with the reason."""

ALLOWED_LONG_INITS: dict[str, str] = {}
"""Classes whose ``__init__`` takes more than :data:`MAX_INIT_PARAMS` parameters today,
with the reason and where it is meant to go. Entries that no longer apply are reported."""


def layer_of(module: str) -> int:
    """The layer index of dotted ``module`` (``app.x.y`` → the layer of ``x``); ``app``
    itself is -1. An unknown top-level name raises :class:`KeyError` naming it."""
    parts = module.split(".")
    if len(parts) == 1:
        return -1
    for index, names in enumerate(LAYERS):
        if parts[1] in names:
            return index
    raise KeyError(f"{parts[0]}.{parts[1]} is in no layer: add it to LAYERS in "
                   f"{__name__} (bottom to top)")


def _top(module: str) -> str:
    return ".".join(module.split(".")[:2])


@dataclass(frozen=True)
class Problem:
    """One broken rule: ``where`` (``path:line``) and what is wrong."""

    where: str
    message: str

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"


def layer_problems(edges: Sequence[Import], found: dict[str, SourceModule],
                   allowed: dict[tuple[str, str], str]) -> list[Problem]:
    """Imports that go up a layer or sideways into another package of the same layer."""
    problems = []
    for imp in edges:
        if _top(imp.importer) == _top(imp.imported) or (imp.importer, imp.imported) in allowed:
            continue
        here, there = layer_of(imp.importer), layer_of(imp.imported)
        if there < here:
            continue
        way = "up a layer" if there > here else "sideways within its layer"
        problems.append(Problem(f"{found[imp.importer].path}:{imp.line}",
                                f"{imp.importer} imports {imp.imported}, {way} "
                                f"({_top(imp.importer)} may use only layers below it)"))
    return problems


def circle_problems(edges: Sequence[Import], found: dict[str, SourceModule]) -> list[Problem]:
    """Each import circle, with the imports that close it."""
    problems = []
    for members in circles(list(edges)):
        inside = set(members)
        links = sorted(f"{i.importer} → {i.imported} (line {i.line})" for i in edges
                       if i.importer in inside and i.imported in inside)
        problems.append(Problem(str(found[members[0]].path),
                                f"import circle between {', '.join(members)}: "
                                + "; ".join(links)))
    return problems


def _init_params(node: ast.FunctionDef) -> int:
    args = node.args
    count = len(args.posonlyargs) + len(args.args) + len(args.kwonlyargs)
    count += (args.vararg is not None) + (args.kwarg is not None)
    return count - 1 if args.args or args.posonlyargs else count


def shape_problems(found: dict[str, SourceModule], allowed_inits: dict[str, str],
                   max_params: int = MAX_INIT_PARAMS,
                   max_lines: int = MAX_MODULE_LINES) -> list[Problem]:
    """Modules over ``max_lines`` lines and ``__init__`` methods over ``max_params``
    parameters (not in ``allowed_inits``); allow-list entries that no longer apply."""
    problems = []
    long_inits = set()
    for module in found.values():
        text = module.path.read_text(encoding="utf-8")
        lines = text.count("\n") + (not text.endswith("\n") and bool(text))
        if lines > max_lines:
            problems.append(Problem(str(module.path), f"{lines} lines, over {max_lines}: "
                                    "split it, one concept per module"))
        for node in ast.walk(ast.parse(text, filename=str(module.path))):
            if not isinstance(node, ast.ClassDef):
                continue
            for item in node.body:
                if isinstance(item, ast.FunctionDef) and item.name == "__init__":
                    count = _init_params(item)
                    name = f"{module.name}.{node.name}"
                    if count > max_params:
                        long_inits.add(name)
                        if name not in allowed_inits:
                            problems.append(Problem(
                                f"{module.path}:{item.lineno}",
                                f"{name}.__init__ takes {count} parameters, over {max_params}: "
                                "pass the session or a small context instead"))
    for name in sorted(set(allowed_inits) - long_inits):
        problems.append(Problem(__name__, f"ALLOWED_LONG_INITS names {name}, which no longer "
                                "takes over the limit (or is gone): remove the entry"))
    return problems


def check(root: Path, package: str = "app",
          allowed_upward: dict[tuple[str, str], str] | None = None,
          allowed_inits: dict[str, str] | None = None) -> list[Problem]:
    """Every broken rule in the package ``package`` at folder ``root``."""
    found, edges = import_graph(root, package)
    return (layer_problems(edges, found, ALLOWED_UPWARD if allowed_upward is None
                           else allowed_upward)
            + circle_problems(edges, found)
            + shape_problems(found, ALLOWED_LONG_INITS if allowed_inits is None
                             else allowed_inits))


def main(argv: Sequence[str] | None = None) -> int:
    """Check ``app/`` (or the folder given) and print the problems."""
    args = list(sys.argv[1:] if argv is None else argv)
    root = Path(args[0]) if args else Path(__file__).resolve().parents[1]
    problems = check(root)
    for problem in problems:
        print(problem)
    print(f"{len(problems)} problem(s) in {root}" if problems else f"{root}: layers, circles, "
          "constructors and module sizes all within the rules")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
