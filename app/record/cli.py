"""``handsfree dataset info DIR`` and ``handsfree dataset check DIR``."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.record.inspect import check, staging_note, summarize


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="handsfree dataset",
                                description="Look into a LeRobotDataset v3.0 folder.")
    sub = p.add_subparsers(dest="what", required=True)
    sub.add_parser("info", help="episodes, frames, duration, fps, tasks, features") \
        .add_argument("dir", type=Path)
    sub.add_parser("check", help="is what a reader needs there and consistent") \
        .add_argument("dir", type=Path)
    return p


def cli(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    note = staging_note(args.dir)
    if args.what == "info":
        print(summarize(args.dir).text())
        if note:
            print(f"note: {note}")
        return 0
    problems = check(args.dir)
    if note:
        print(f"note: {note}")
    for problem in problems:
        print(f"problem: {problem}")
    print(f"{args.dir}: " + ("consistent" if not problems else f"{len(problems)} problem(s)"))
    return 1 if problems else 0
