"""``handsfree bench perception|ik|e2e|flood|sim|page``: speed measurements, as medians and percentiles.

Each benchmark lives in its own module with ``cli(argv) -> int`` and prints a Markdown
table that can be pasted into docs/performance.md as measured.
"""

from __future__ import annotations

import importlib

from app.errors import choices_message

BENCHMARKS = {
    "perception": "app.bench.perception",
    "ik": "app.bench.ik",
    "e2e": "app.bench.e2e",
    "flood": "app.bench.flood",
    "sim": "app.bench.sim",
    "page": "app.bench.page",
}


def cli(argv: list[str]) -> int:
    """Dispatch ``handsfree bench NAME [ARGS...]``."""
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: handsfree bench {" + ",".join(BENCHMARKS) + "} [ARGS...]")
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in BENCHMARKS:
        print(choices_message("benchmark", name, BENCHMARKS))
        return 2
    return int(importlib.import_module(BENCHMARKS[name]).cli(rest) or 0)
