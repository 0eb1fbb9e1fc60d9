"""The ``handsfree`` command: a thin dispatcher over sub-command modules.

Each sub-command lives beside the code it drives and exposes ``cli(argv) -> int``; it is
imported only when chosen, so ``handsfree --help`` stays fast.
"""

from __future__ import annotations

import importlib
import sys

from app.errors import HandsFreeError, choices_message

COMMANDS: dict[str, tuple[str, str]] = {
    "serve": ("app.ui.serve", "start the web app (default when no command is given)"),
    "models": ("app.perception.weights", "fetch, locate or verify the MediaPipe model files"),
    "robots": ("app.robot.description", "fetch or verify a robot's meshes (the real Sawyer)"),
    "bench": ("app.bench", "benchmarks: perception, ik, e2e, flood, sim, page"),
    "calibrate": ("app.geometry.cli", "calibration: camera, plane, robot, import-hands-free"),
    "board": ("app.geometry.boards", "write printable calibration boards and the workspace master"),
    "dataset": ("app.record.cli", "look into a recorded LeRobot dataset: info, check"),
    "evaluate": ("app.geometry.evaluate", "the paper's error tables from recorded correspondences"),
    "client": ("app.client.cli", "talk to a running app: state, estop, enable, record"),
}


def _usage() -> str:
    width = max(len(name) for name in COMMANDS)
    lines = ["usage: handsfree [COMMAND] [ARGS...]", "", "commands:"]
    lines += [f"  {name:<{width}}  {text}" for name, (_, text) in COMMANDS.items()]
    lines += ["", "Run 'handsfree COMMAND --help' for the options of one command."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``handsfree`` console script."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0
    if not args or args[0].startswith("-"):
        command = "serve"
    else:
        command = args.pop(0)
    if command not in COMMANDS:
        print(f"handsfree: {choices_message('command', command, COMMANDS)}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[command][0])
    try:
        return int(module.cli(args) or 0)
    except HandsFreeError as exc:
        print(f"handsfree {command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
