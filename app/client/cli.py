"""``handsfree client …``: the Python client from the command line.

    handsfree client state [--watch HZ] [--count N]   the snapshot (JSON), or a line per one
    handsfree client estop                            latch the e-stop (no control needed;
                                                      the e-stop port first)
    handsfree client reset | enable | disable         take control, command, release it
    handsfree client record TASK --seconds S          take control, record S s, save
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from app.client.handsfree import DEFAULT_URL, HandsFree
from app.client.results import State


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="handsfree client",
                                     description="Talk to a running 'handsfree serve'.")
    parser.add_argument("--url", default=DEFAULT_URL,
                        help=f"the app's API (the page's port + 1); default {DEFAULT_URL}")
    parser.add_argument("--key", default=None,
                        help="the launch key printed at start (needed with --host)")
    parser.add_argument("--estop-url", default=None,
                        help="the e-stop port, tried first by 'estop' (default: --url's "
                             "port + 1)")
    sub = parser.add_subparsers(dest="action", required=True)
    state = sub.add_parser("state", help="print the newest snapshot as JSON")
    state.add_argument("--watch", type=float, default=None, metavar="HZ",
                       help="print a line per new snapshot at up to HZ per second")
    state.add_argument("--count", type=int, default=None, help="stop after N lines")
    sub.add_parser("estop", help="latch the e-stop (anyone may)")
    for name, text in (("reset", "release the e-stop"), ("enable", "turn the deadman on"),
                       ("disable", "turn the deadman off")):
        sub.add_parser(name, help=f"take control, {text}, release control")
    record = sub.add_parser("record", help="take control and record one episode")
    record.add_argument("task", help="what the episode demonstrates")
    record.add_argument("--seconds", type=float, required=True, help="its length [s]")
    return parser


def _line(state: State) -> str:
    e2e = "-" if state.end_to_end_ms is None else f"{state.end_to_end_ms:.1f} ms"
    robot = state.robot
    mode = "E-STOP" if robot.estop else ("HOLD: " + robot.reason if robot.holding
                                         else "LIVE" if robot.enabled else "DISABLED")
    return f"#{state.seq} {state.gesture:<6} {mode}  end-to-end {e2e}  {state.fps:.1f} fps"


def cli(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    if args.action == "record" and not args.seconds > 0:
        print("handsfree client: --seconds must be > 0", file=sys.stderr)
        return 2
    client = HandsFree(args.url, key=args.key, take_control=False, estop_url=args.estop_url)
    if args.action == "state":
        if args.watch is None:
            print(json.dumps(dict(client.state().raw), indent=2))
            return 0
        for state in client.states(rate_hz=args.watch, count=args.count):
            print(_line(state), flush=True)
        return 0
    if args.action == "estop":
        settings = client.estop()
        print(f"e-stop latched: {settings.estop}")
        return 0
    with client:
        client.take_control()
        if args.action == "record":
            with client.record(args.task) as started:
                print(f"recording episode {started.episode_index}: {args.task!r}", flush=True)
                time.sleep(args.seconds)
            status = client.record_status()
            print(f"saved; {status.saved} episode(s) saved this session, "
                  f"{status.dropped} frame(s) dropped")
            return 0
        settings = client.command(**{"reset": {"reset": True}, "enable": {"enable": True},
                                     "disable": {"enable": False}}[args.action])
        print(f"enabled: {settings.enabled}, e-stop latched: {settings.estop}")
    return 0
