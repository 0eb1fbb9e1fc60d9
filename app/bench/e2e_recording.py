"""The "recording" row of ``handsfree bench e2e``: what recording an episode costs the loop.

One app (demo operator, sim robot, a LeRobot dataset in a temporary folder), one run: the
first half with recording off, the second half recording an episode (video encoding and
parquet in the recorder's thread). Reports frame arrival → robot command (median, p95) in
each half and the frames the recorder dropped.
"""

from __future__ import annotations

import os
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from app.bench.stats import summarize_ms
from app.config import AppConfig, ServerConfig, SourceConfig
from app.errors import ConfigError
from app.seam.snapshot import StateSnapshot


def run_recording(duration_s: float, fps: float, warmup_s: float) -> dict:
    """Figures of one run of ``duration_s`` [s] (half off, half on) at ``fps`` [Hz]."""
    from app.ui import TeleopApp

    with tempfile.TemporaryDirectory(prefix="handsfree-bench-") as tmp:
        root = Path(tmp) / "dataset"
        app = TeleopApp(AppConfig(server=ServerConfig(port=0, api_port=0),
                                  source=SourceConfig(spec="demo", fps=fps), dataset=root))
        app.bridge.keep_history(int(200 * (duration_s + warmup_s + 5)))
        phase = {"name": ""}
        arrivals: dict[str, list[tuple[float, float]]] = {"off": [], "on": []}
        lock = threading.Lock()

        def listen(snap: StateSnapshot) -> None:
            name = phase["name"]
            if name and snap.frame is not None and not snap.errors and \
                    snap.target_R is not None and not snap.gesture.hold:
                with lock:
                    arrivals[name].append((snap.frame.timestamp_s, time.monotonic()))

        app.pipeline.add_listener(listen)
        app.start()
        recorder = app.episode_recorder
        if recorder is None or recorder.dataset is None:
            app.stop()
            raise ConfigError("the recording bench needs the app started with a dataset")
        app.teleop.set_enabled(True)      # the bench is the operator: deadman held throughout
        try:
            time.sleep(warmup_s)
            phase["name"] = "off"
            time.sleep(duration_s / 2)
            recorder.start("bench: follow the demo operator")
            phase["name"] = "on"
            time.sleep(duration_s / 2)
            phase["name"] = ""
            status = recorder.stop()
            recorder.drain(60.0)
            sends = np.array(app.bridge.send_times())
        finally:
            app.stop()
        saved = recorder.dataset.total_frames
    out = {"load_1min": os.getloadavg()[0], "dropped": status.dropped, "saved_frames": saved}
    for name, items in arrivals.items():
        lat = []
        for arrival, published in items:
            k = np.searchsorted(sends, published)
            if k < sends.size:
                lat.append(sends[k] - arrival)
        out[name] = summarize_ms(lat)
    return out


def recording_table(r: dict, fps: float) -> str:
    """The row as a markdown table (with the load average: a figure measured at a load
    above 1.5 is not the figure)."""
    off, on = r["off"], r["on"]
    added = on["median_ms"] - off["median_ms"]
    note = "" if r["load_1min"] <= 1.5 else " (load > 1.5: not the figure)"
    return "\n".join([
        "| recording | arrival→robot command, off: median / p95 [ms] | on: median / p95 [ms]"
        " | added to the median [ms] | frames recorded / dropped | load (1 min) |",
        "|---|---|---|---|---|---|",
        f"| demo operator at {fps:g} fps, LeRobot episode | {off['median_ms']:.1f} / "
        f"{off['p95_ms']:.1f} | {on['median_ms']:.1f} / {on['p95_ms']:.1f} | {added:+.1f} | "
        f"{r['saved_frames']} / {r['dropped']} | {r['load_1min']:.2f}{note} |"])
