"""``handsfree bench e2e``: the whole loop, as a user would run it.

Runs the app (viser page, API, pipeline, PlaCo control loop) in this process and measures:

- frame arrival → IK target: from the frame's arrival time to the snapshot that carries
  its target (capture wait, perception, gestures, mapping, safety check and IK hand-off);
- frame arrival → robot command: to the first command the 100 Hz control loop sent to the
  robot bridge after that target;
- UI updates per second pushed with ``--viewers`` websocket viewers connected, and the
  messages per second each viewer received;
- resident memory growth between the end of the warm-up and the end of the run.

Three inputs, one after the other in the same process: the demo operator (scripted hands,
the tracker is skipped: the full mapping → IK → robot path with targets); the project's
test hand photos pushed at ``--fps`` through the ``browser`` source and the real HandTracker (they
show no INDEX, so this measures perception and the hold path, without targets); and the
same photos with the gesture classification replaced by :class:`PointingCommander`, so the
whole chain from the real tracker to robot commands is timed. The two photo runs share one
HandTracker (reset between them), so the models load once.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import threading
import time
from pathlib import Path

import cv2
import numpy as np

from app.bench.stats import load_line, markdown_table, quiet_verdict, summarize_ms
from app.config import REPO_ROOT, AppConfig, PipelineConfig, ServerConfig, SourceConfig
from app.errors import ModelError
from app.gestures.commander import Commander
from app.gestures.config import CommanderConfig
from app.seam.snapshot import StateSnapshot
from app.sim.demo_source import DemoSource
from app.sources import PushSource
from app.teleop.stages import LazyTracker
from app.types import INDEX_TIP, Gesture

MODEL_LOAD_TIMEOUT_S = 120.0
"""How long a run waits for its first processed frame (the tracker loads on it) [s]."""


def _rss_mb() -> float:
    """Resident set size of this process in [MB] (Linux /proc; 0 elsewhere)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
    except (OSError, IndexError, ValueError):
        return 0.0
    import resource

    return pages * resource.getpagesize() / 1e6


class _Viewers:
    """``n`` websocket clients speaking viser's protocol; counts what each receives."""

    def __init__(self, url: str, n: int) -> None:
        self.url, self.n = url, n
        self.counts = [0] * n
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)

    async def _one(self, i: int) -> None:
        import viser
        import websockets
        from websockets.typing import Subprotocol

        async with websockets.connect(self.url,
                                      subprotocols=[Subprotocol(f"viser-v{viser.__version__}")],
                                      max_size=None) as ws:
            while not self._stop.is_set():
                try:
                    await asyncio.wait_for(ws.recv(), timeout=0.5)
                    self.counts[i] += 1
                except asyncio.TimeoutError:
                    continue

    async def _main(self) -> None:
        await asyncio.gather(*(self._one(i) for i in range(self.n)), return_exceptions=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)


def _photo_jpegs(folder: Path) -> list[bytes]:
    """The readable .jpg photos of ``folder`` letterboxed to 640x480 and encoded as JPEG."""
    out = []
    for path in sorted(folder.glob("*.jpg")):
        image = cv2.imread(str(path))
        if image is None:
            continue
        h, w = image.shape[:2]
        s = min(640 / w, 480 / h)
        canvas = np.zeros((480, 640, 3), np.uint8)
        small = cv2.resize(image, (int(w * s), int(h * s)))
        y, x = (480 - small.shape[0]) // 2, (640 - small.shape[1]) // 2
        canvas[y:y + small.shape[0], x:x + small.shape[1]] = small
        out.append(cv2.imencode(".jpg", canvas)[1].tobytes())
    return out


class PointingCommander(Commander):
    """Bench only: the real commander in continuous mode, told that the tracked hand opens
    (to arm) and then points, so photos that show no INDEX still drive mapping → IK → robot
    behind the real tracker. Its fingertip is the tracker's keypoint 8."""

    def __init__(self, K: np.ndarray, open_frames: int = 5) -> None:
        super().__init__(CommanderConfig(mode="continuous"), K=K)
        self._open_frames = open_frames
        self._seen = 0

    def update(self, hands, timestamp_s: float):
        if not hands:
            return self.step(Gesture.NONE, None, timestamp_s)
        self._seen += 1
        raw = Gesture.OPEN if self._seen <= self._open_frames else Gesture.INDEX
        return self.step(raw, hands[0].keypoints_px[INDEX_TIP], timestamp_s,
                         hand_index=0, track_id=hands[0].track_id)


def run_one(label: str, duration_s: float, fps: float, viewers: int, warmup_s: float,
            photos: list[bytes] | None, pointing: bool = False, tracker=None,
            bridge: str = "sim") -> dict:
    """Run the app on one input and return its figures.

    photos: JPEGs pushed in turn (1 s each) through a push source and the HandTracker, or
    None for the demo operator. pointing: replace the gesture classification by
    :class:`PointingCommander` (photos only). tracker: the hand tracker to use (reset
    first; so that runs share loaded models), else the app's own. bridge: the robot
    (``sim``, or ``mujoco``: then the figures add the physics' real-time factor ``rtf``; the
    demo stays the four-point operator, not the physics' pick-and-place one, so both bridges
    see the same input).
    """
    from app.ui import TeleopApp

    source: PushSource | DemoSource | None = None
    if photos is not None:
        source = PushSource(SourceConfig())
    elif bridge != "sim":
        source = DemoSource(SourceConfig(spec="demo", fps=fps))  # the same demo for each bridge
    if tracker is not None:
        tracker.reset()
    app = TeleopApp(AppConfig(server=ServerConfig(port=0, api_port=0),
                              source=SourceConfig(spec="demo", fps=fps), bridge=bridge),
                    source=source, tracker=tracker)
    if pointing:
        app.gestures.commander = PointingCommander(K=app.mapper.profile.camera.K)
    app.bridge.keep_history(int(200 * (duration_s + warmup_s + 5)))
    arrivals: list[tuple[float, float, bool]] = []  # (arrival, published, has target)
    recording = threading.Event()
    first_frame = threading.Event()    # the models load on the first real frame

    def listen(snap: StateSnapshot) -> None:
        if snap.frame is not None and not snap.errors:
            first_frame.set()
        if recording.is_set() and snap.frame is not None and not snap.errors:
            live = snap.target_R is not None and not snap.gesture.hold
            arrivals.append((snap.frame.timestamp_s, time.monotonic(), live))

    app.pipeline.add_listener(listen)
    app.start()
    app.teleop.set_enabled(True)      # the bench is the operator: deadman held throughout
    stop_feed = threading.Event()
    feeder = None
    if photos is not None and isinstance(source, PushSource):
        push = source

        def feed() -> None:
            period, i, next_t = 1.0 / fps, 0, time.monotonic()
            while not stop_feed.is_set():
                push.push_jpeg(photos[(i // int(fps)) % len(photos)])
                i += 1
                next_t += period
                stop_feed.wait(max(0.0, next_t - time.monotonic()))
        feeder = threading.Thread(target=feed, daemon=True)
        feeder.start()
    if app.server is None:
        raise RuntimeError("the app started without its viser server")
    clients = _Viewers(f"ws://127.0.0.1:{app.server.get_port()}", viewers)
    clients.start()
    if not first_frame.wait(timeout=MODEL_LOAD_TIMEOUT_S):
        clients.stop()
        stop_feed.set()
        app.stop()
        raise ModelError(f"{label}: no frame was processed within {MODEL_LOAD_TIMEOUT_S:.0f} s "
                         "(models not loading?); run `handsfree models fetch` and retry")
    time.sleep(warmup_s)
    rss0, ui0, counts0 = _rss_mb(), app.ui_updates, list(clients.counts)
    frames0 = app.pipeline.source.stats.frames
    physics = app.session.physics
    sim0 = physics.simulated_s if physics is not None else 0.0
    t0 = time.monotonic()
    recording.set()
    time.sleep(duration_s)
    recording.clear()
    elapsed = time.monotonic() - t0
    rtf = (physics.simulated_s - sim0) / elapsed if physics is not None else float("nan")
    ui_hz = (app.ui_updates - ui0) / elapsed
    per_viewer = [(c - c0) / elapsed for c, c0 in zip(clients.counts, counts0)]
    frames_in = (app.pipeline.source.stats.frames - frames0) / elapsed
    rss1 = _rss_mb()
    clients.stop()
    stop_feed.set()
    if feeder is not None:
        feeder.join(timeout=2.0)
    sends = np.array(app.bridge.send_times())
    app.stop()

    to_target = [pub - arr for arr, pub, _ in arrivals]
    to_command = []
    for arr, pub, live in arrivals:
        if live and sends.size:
            k = np.searchsorted(sends, pub)
            if k < sends.size:
                to_command.append(sends[k] - arr)
    return {"label": label, "target": summarize_ms(to_target), "command": summarize_ms(to_command),
            "ui_hz": ui_hz, "viewer_hz": min(per_viewer) if per_viewer else float("nan"),
            "frames_hz": frames_in, "processed_hz": len(arrivals) / elapsed,
            "rss_growth_mb": rss1 - rss0, "duration_s": elapsed, "rtf": rtf}


def cli(argv: list[str]) -> int:
    """``handsfree bench e2e [--duration S] [--fps HZ] [--viewers N] [--photos DIR]
    [--no-demo] [--no-recording]``."""
    p = argparse.ArgumentParser(prog="handsfree bench e2e", description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=30.0, help="seconds per input (30)")
    p.add_argument("--fps", type=float, default=30.0, help="input frame rate (30 Hz)")
    p.add_argument("--viewers", type=int, default=5, help="connected viewers (5)")
    p.add_argument("--warmup", type=float, default=3.0, help="seconds before measuring (3)")
    p.add_argument("--photos", default=str(REPO_ROOT / "tests" / "data" / "hands"),
                   help="folder of hand photos for the tracker run ('' to skip it)")
    p.add_argument("--no-recording", action="store_true",
                   help="skip the recording row (latency with an episode recorded vs not)")
    p.add_argument("--no-demo", action="store_true",
                   help="skip the demo operator row (with --photos '': the recording row only)")
    args = p.parse_args(argv)
    photos = _photo_jpegs(Path(args.photos)) if args.photos else None
    if photos is not None and not photos:
        print(f"handsfree bench e2e: no .jpg photos in {args.photos}; pass --photos DIR "
              "or --photos '' to skip the tracker run")
        return 2
    load_before = os.getloadavg()
    rows = [] if args.no_demo else [run_one("demo operator (scripted hands)", args.duration,
                                            args.fps, args.viewers, args.warmup, None)]
    if photos:
        tracker = LazyTracker(PipelineConfig())  # both photo rows: the models load once
        rows.append(run_one("hand photos → HandTracker", args.duration, args.fps, args.viewers,
                            args.warmup, photos, tracker=tracker))
        rows.append(run_one("hand photos → HandTracker, told to point", args.duration, args.fps,
                            args.viewers, args.warmup, photos, pointing=True, tracker=tracker))
    header = ["input", "frames in / processed [Hz]", "arrival→IK target median / p95 [ms]",
              "arrival→robot command median / p95 [ms]", f"UI updates [Hz] ({args.viewers} viewers)",
              "min msgs/s per viewer", f"RSS growth [MB] over {args.duration:.0f} s"]
    table = []
    for r in rows:
        t, c = r["target"], r["command"]
        cmd = "n/a (no targets)" if c["n"] == 0 else f"{c['median_ms']:.1f} / {c['p95_ms']:.1f}"
        table.append([r["label"], f"{r['frames_hz']:.1f} / {r['processed_hz']:.1f}",
                      f"{t['median_ms']:.1f} / {t['p95_ms']:.1f}", cmd, f"{r['ui_hz']:.1f}",
                      f"{r['viewer_hz']:.1f}", f"{r['rss_growth_mb']:+.1f}"])
    if table:
        load_after = os.getloadavg()
        print(markdown_table(header, table))
        print(f"\n{load_line('before', load_before)}\n{load_line('after', load_after)}")
        print(f"Run: {quiet_verdict(load_before[0], load_after[0])}.")
    if not args.no_recording:
        from app.bench.e2e_recording import recording_table, run_recording

        if table:
            print()
        print(recording_table(run_recording(args.duration, args.fps, args.warmup), args.fps))
    return 0
