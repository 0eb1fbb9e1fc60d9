"""``handsfree bench flood``: the e-stop under a connection flood and under half-open
connections, the memory under big viewer messages; with the app's limits and with the
defaults it had before, in one run.

One app (demo source) runs in this process. The attackers run in a child process (so
their buffers and their Python threads are not counted as the server's): *flood* opens
``--idle`` connections to each port (page, API, e-stop port) that send nothing, then opens
and resets connections to the three ports in turn as fast as its threads can for
``--seconds``; *half-open* holds ``--half-open`` connections on each port that sent the
start of a request and never its end (one closed by the server is opened again); *big*
connects ``--viewers`` viewers (no control) that send ``--mb`` MB viser messages until
``--seconds`` are up. Meanwhile a probe in this process presses e-stops every 0.1 s, each
on a fresh connection until its answer: the HTTP e-stop as before the e-stop port
(``POST /api/command {"estop": true}`` on the API port), the e-stop port's (``POST
/api/estop``, its own process), and a viewer's E-STOP (its own websocket, opened before
the attack, until the latch is engaged), the latch reset in between. Memory is this
process's RSS [MB]: before, the peak during, and ``--settle`` s (3) after the attackers
left; *app CPU* the cores this process used meanwhile (CPU time / wall time, the probe's
included). ``--limits defaults`` runs with the settings before :mod:`app.security.limits` (50 MB
messages, 16 buffered, listen backlog 100 on the viewer port and 128 on the API's,
asyncio's 100 accepts per turn). Loopback only; every loop ends by itself.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import http.client
import json
import os
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator

import numpy as np

from app.bench.stats import load_line, markdown_table, quiet_verdict
from app.security import limits

DEFAULTS = {"MAX_VIEWER_MESSAGE_BYTES": 50 * 1024 * 1024, "VIEWER_QUEUE_MESSAGES": 16,
            "LISTEN_BACKLOG": 100, "API_BACKLOG": 128, "ACCEPT_BATCH": 100}
"""viser's message limit, websockets' receive buffer and tornado's listen backlog: what
the app ran with before its own limits."""


@contextlib.contextmanager
def _limits(name: str) -> Iterator[None]:
    saved = {k: getattr(limits, k) for k in DEFAULTS}
    if name == "defaults":
        for k, v in DEFAULTS.items():
            setattr(limits, k, v)
    try:
        yield
    finally:
        for k, v in saved.items():
            setattr(limits, k, v)


def _rss_mb() -> float:
    """Resident set size of this process [MB] (Linux /proc; 0 elsewhere)."""
    try:
        pages = int(open("/proc/self/statm").read().split()[1])
    except (OSError, IndexError, ValueError):
        return 0.0
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


class _Viewer:
    """A page on viser's websocket: its E-STOP press, and a reader that takes in what the
    server sends (as a browser does)."""

    def __init__(self, app) -> None:
        import msgspec
        import viser
        from websockets.sync.client import connect
        from websockets.typing import Origin, Subprotocol

        port = app.server.get_port()
        before = set(app.server.get_clients())
        self._encode = msgspec.msgpack.encode
        self.ws = connect(f"ws://127.0.0.1:{port}",
                          origin=Origin(f"http://127.0.0.1:{port}"),
                          subprotocols=[Subprotocol(f"viser-v{viser.__version__}")],
                          max_size=None, open_timeout=10)
        self.ws.send(self._encode({
            "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0],
            "position": [0.0, 0.0, 2.0], "fov": 1.0, "near": 0.01, "far": 100.0,
            "image_height": 480, "image_width": 640, "look_at": [0.0, 0.0, 0.0],
            "up_direction": [0.0, 0.0, 1.0]}))
        threading.Thread(target=self._read, daemon=True).start()
        deadline = time.monotonic() + 20.0
        parts = None
        while parts is None and time.monotonic() < deadline:
            new = set(app.server.get_clients()) - before
            parts = app.page.viewers.get(max(new)) if new else None
            time.sleep(0.05)
        if parts is None:
            raise RuntimeError("the page built no widgets for the bench's viewer")
        self.estop_uuid = parts.bar.estop_button._impl.uuid

    def _read(self) -> None:
        with contextlib.suppress(Exception):
            while True:
                self.ws.recv()

    def press_estop(self) -> None:
        self.ws.send(self._encode({"type": "GuiUpdateMessage", "uuid": self.estop_uuid,
                                   "updates": {"value": True}}))


class _Probe:
    """E-stops every 0.1 s while running; latencies [s] (None: no answer within 10 s)."""

    def __init__(self, app, viewer: _Viewer) -> None:
        self.app, self.viewer = app, viewer
        self.http_s: list[float | None] = []
        self.port_s: list[float | None] = []
        self.viewer_s: list[float | None] = []
        self.peak_mb = _rss_mb()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> _Probe:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(30.0)

    def _latched(self) -> bool:
        return self.app.teleop.settings()["estop"]

    def _http(self, port: int, path: str) -> float | None:
        t0 = time.perf_counter()
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
            conn.request("POST", path, b'{"estop": true}',
                         {"Content-Type": "application/json"})
            ok = conn.getresponse().status == 200 and self._latched()
            conn.close()
        except OSError:
            return None
        return time.perf_counter() - t0 if ok else None

    def _viewer(self) -> float | None:
        t0 = time.perf_counter()
        self.viewer.press_estop()
        while not self._latched():
            if time.perf_counter() - t0 > 10.0:
                return None
            time.sleep(0.0005)
        return time.perf_counter() - t0

    def _run(self) -> None:
        while not self._stop.is_set():
            self.app.teleop.reset()
            self.http_s.append(self._http(self.app.api.port, "/api/command"))
            self.app.teleop.reset()
            self.port_s.append(self._http(self.app.estop_port.port, "/api/estop"))
            self.app.teleop.reset()
            self.viewer_s.append(self._viewer())
            self.peak_mb = max(self.peak_mb, _rss_mb())
            self._stop.wait(0.1)


def _half_open(ports: list[int], count: int, deadline: float) -> int:
    """Hold ``count`` connections on each port that sent half a request, until
    ``deadline``; returns how many were opened (those the server closed are reopened)."""
    import selectors

    sel = selectors.DefaultSelector()
    opened = 0

    def open_one(port: int) -> None:
        nonlocal opened
        with contextlib.suppress(OSError):
            s = socket.create_connection(("127.0.0.1", port), timeout=5)
            s.sendall(b"POST /api/estop HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # never ends
            s.setblocking(False)
            sel.register(s, selectors.EVENT_READ, port)
            opened += 1

    for port in ports:
        for _ in range(count):
            open_one(port)
    while time.monotonic() < deadline:
        for key, _ in sel.select(0.2):
            sock = key.fileobj
            with contextlib.suppress(OSError):
                if sock.recv(4096):     # type: ignore[union-attr]
                    continue            # an answer (408, 400): the close follows
            sel.unregister(sock)
            sock.close()                # type: ignore[union-attr]
            open_one(key.data)
    return opened


def _attack(mode: str, ports: list[int], seconds: float, idle: int, viewers: int,
            mb: float) -> None:
    """The child process: ``flood``, ``half-open`` or ``big`` against ``ports`` (viewer,
    API, e-stop port)."""
    deadline = time.monotonic() + seconds
    opened = [0]
    if mode == "half-open":
        print(json.dumps({"count": _half_open(ports, idle, deadline)}))
        return
    if mode == "flood":
        held = []
        for port in ports:
            for _ in range(idle):
                with contextlib.suppress(OSError):
                    held.append(socket.create_connection(("127.0.0.1", port), timeout=5))

        def churn(k: int) -> None:
            linger = (1).to_bytes(4, "little") + (0).to_bytes(4, "little")
            while time.monotonic() < deadline:
                s = socket.socket()
                s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, linger)  # RST on close
                s.settimeout(1.0)
                with contextlib.suppress(OSError):
                    s.connect(("127.0.0.1", ports[k % len(ports)]))
                    opened[0] += 1
                s.close()
                k += 1

        threads = [threading.Thread(target=churn, args=(k,)) for k in range(4)]
    else:
        import msgspec
        import viser
        from websockets.sync.client import connect
        from websockets.typing import Origin, Subprotocol

        payload = msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": "x" * 32,
                                          "updates": {"value": "A" * int(mb * 2**20)}})

        def send_big(_k: int) -> None:
            while time.monotonic() < deadline:
                try:
                    with connect(f"ws://127.0.0.1:{ports[0]}",
                                 origin=Origin(f"http://127.0.0.1:{ports[0]}"), max_size=None,
                                 subprotocols=[Subprotocol(f"viser-v{viser.__version__}")],
                                 open_timeout=5, close_timeout=1) as ws:
                        while time.monotonic() < deadline:
                            ws.send(payload)
                            opened[0] += 1
                except Exception:  # noqa: BLE001 - refused or closed: connect again
                    time.sleep(0.05)

        threads = [threading.Thread(target=send_big, args=(k,)) for k in range(viewers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    print(json.dumps({"count": opened[0]}))


def _ms(samples: list[float | None]) -> tuple[str, str, str, int]:
    """median, p99, max [ms] of the answered samples, and how many got no answer."""
    got = np.array([s for s in samples if s is not None]) * 1e3
    lost = sum(s is None for s in samples)
    if got.size == 0:
        return "n/a", "n/a", "n/a", lost
    return (f"{np.median(got):.1f}", f"{np.percentile(got, 99):.1f}", f"{got.max():.1f}",
            lost)


def _run(name: str, args) -> list[list[object]]:
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    rows = []
    with _limits(name):
        app = TeleopApp(AppConfig(server=ServerConfig(port=0, api_port=0),
                                  source=SourceConfig(spec="demo")))
        app.start()
    assert app.server is not None and app.api is not None and app.estop_port is not None
    try:
        viewer = _Viewer(app)
        time.sleep(min(args.settle, 2.0))
        for mode in ("none", "flood", "half-open", "big"):
            gc.collect()
            before_mb = _rss_mb()
            child = None
            if mode != "none":
                child = subprocess.Popen(
                    [sys.executable, "-m", "app.bench.flood", "--attack", mode,
                     "--ports", f"{app.server.get_port()},{app.api.port},"
                                f"{app.estop_port.port}",
                     "--seconds", str(args.seconds),
                     "--idle", str(args.half_open if mode == "half-open" else args.idle),
                     "--viewers", str(args.viewers), "--mb", str(args.mb)],
                    stdout=subprocess.PIPE, text=True)
            cpu0, wall0 = time.process_time(), time.perf_counter()
            with _Probe(app, viewer) as probe:
                if child is None:
                    time.sleep(min(args.seconds, 3.0))
                    count = 0
                else:
                    out, _ = child.communicate(timeout=args.seconds + 60)
                    count = json.loads(out.strip().splitlines()[-1])["count"]
            cpu_share = (time.process_time() - cpu0) / (time.perf_counter() - wall0)
            time.sleep(args.settle)
            gc.collect()
            after_mb = _rss_mb()
            what = {"none": "no attack",
                    "flood": f"flood: {count} connections in {args.seconds:.0f} s, "
                             f"{args.idle} idle per port",
                    "half-open": f"{args.half_open} half-open requests per port "
                                 f"({count} opened)",
                    "big": f"{args.viewers} viewers sending {args.mb:.0f} MB messages "
                           f"({count} sent)"}[mode]
            rows.append([name, what, *_ms(probe.http_s), *_ms(probe.port_s),
                         *_ms(probe.viewer_s)[:3],
                         f"{before_mb:.0f} / {probe.peak_mb:.0f} / {after_mb:.0f}",
                         f"{cpu_share:.2f}",
                         f"{os.getloadavg()[0]:.2f}"])
            app.teleop.reset()
    finally:
        app.stop()
    return rows


def cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="handsfree bench flood", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=8.0, help="each attack [s]")
    parser.add_argument("--idle", type=int, default=300,
                        help="idle connections held open on each port during the flood")
    parser.add_argument("--half-open", type=int, default=300,
                        help="half-open requests held on each port in the half-open attack")
    parser.add_argument("--viewers", type=int, default=8, help="viewers sending big messages")
    parser.add_argument("--mb", type=float, default=45.0, help="size of their messages [MB]")
    parser.add_argument("--settle", type=float, default=3.0,
                        help="seconds left alone after each attack before the RSS after "
                             "(and, at most 2 s, after the viewer connects)")
    parser.add_argument("--limits", choices=("both", "app", "defaults"), default="both")
    parser.add_argument("--attack", choices=("flood", "half-open", "big"),
                        help=argparse.SUPPRESS)
    parser.add_argument("--ports", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.attack is not None:
        _attack(args.attack, [int(p) for p in args.ports.split(",")], args.seconds,
                args.idle, args.viewers, args.mb)
        return 0
    load_before = os.getloadavg()
    print(load_line("before", load_before))
    rows = []
    for name in (("defaults", "app") if args.limits == "both" else (args.limits,)):
        rows += _run(name, args)
    load_after = os.getloadavg()
    print(markdown_table(
        ["limits", "attack", "API-port e-stop (before) median ms", "p99 ms", "max ms",
         "unanswered", "e-stop port (after) median ms", "p99 ms", "max ms", "unanswered",
         "viewer E-STOP median ms", "p99 ms", "max ms", "RSS before / peak / after MB",
         "app CPU [cores]",
         "load (1 min)"], rows))
    print(load_line("after", load_after))
    print(quiet_verdict(load_before[0], load_after[0]))
    return 0


if __name__ == "__main__":
    sys.exit(cli(sys.argv[1:]))
