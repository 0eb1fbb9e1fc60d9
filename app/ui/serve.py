"""``handsfree serve`` (and plain ``handsfree``): the web app and the teleoperation loop."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path

from app.config import (
    DEFAULT_PROFILE,
    SCENE_QUALITIES,
    TRACKER_BACKENDS,
    AppConfig,
    PipelineConfig,
    ServerConfig,
    SourceConfig,
)
from app.errors import ConfigError
from app.sources import VALID_FORMS, parse_source_spec
from app.worker import join_the_rest

STOP_WAIT_S = 20.0
"""Longest wait [s], after the app has stopped, for its threads whose stop timed out (a
busy machine) before the process leaves without them."""
EVERY_FRAME_KINDS = ("file", "folder", "replay")
"""The source kinds ``--every-frame`` applies to (recordings, not live sources)."""


def build_parser() -> argparse.ArgumentParser:
    """The command-line options of ``handsfree serve``."""
    p = argparse.ArgumentParser(prog="handsfree serve",
                                description="Serve the Hands-Free web app and run the loop.")
    p.add_argument("--host", default="127.0.0.1",
                   help="bind address (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8080, help="port of the viser page (8080)")
    p.add_argument("--api-port", type=int, default=None,
                   help="port of the HTTP API and browser-camera page (default: port + 1)")
    p.add_argument("--estop-port", type=int, default=None,
                   help="port of the flood-proof e-stop, POST /api/estop, served by a process "
                        "of its own (default: API port + 1)")
    p.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="serve requests whose Host is NAME too (repeatable); loopback names "
                        "and the bind address are always served")
    p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                   help="let pages from ORIGIN (http://host:port) use the websockets and "
                        "commands too (repeatable); the page's own origin always may")
    p.add_argument("--scene-quality", default="auto", choices=SCENE_QUALITIES,
                   help="3-D view: auto (default: light for each viewer whose browser draws "
                        "in software or whose page runs under 20 frames/s, else full), full "
                        "(shadows, environment light, the robot's meshes as they are) or light "
                        "(none of those, the meshes with fewer triangles)")
    p.add_argument("--source", default="auto", help="frame source: " + ", ".join(VALID_FORMS))
    p.add_argument("--profile", type=Path, default=DEFAULT_PROFILE,
                   help="calibration profile (default calibration/default.yaml, the demo rig)")
    p.add_argument("--robot", default="sawyer", help="robot description under robots/")
    p.add_argument("--bridge", default=None, choices=("mujoco", "sim", "ros"),
                   help="mujoco (default: physics, objects on W, pick-and-place), sim (the "
                        "kinematic arm, for slow machines) or ros (rosbridge websocket)")
    p.add_argument("--rosbridge-url", default="ws://127.0.0.1:9090")
    p.add_argument("--model", default="full", choices=("full", "lite"),
                   help="hand landmark model")
    p.add_argument("--backend", default="auto", choices=TRACKER_BACKENDS,
                   help="hand models' runtime (auto: torch on CUDA if present, else openvino)")
    p.add_argument("--fps", type=float, default=30.0, help="rate of file/folder/demo sources")
    p.add_argument("--every-frame", action="store_true",
                   help="file/folder/replay sources: hand the pipeline every frame as fast as "
                        "it takes them (no pacing, none skipped), e.g. to re-run perception "
                        "over a recording")
    p.add_argument("--record", type=Path, default=None, metavar="DIR",
                   help="record the processed frames and states into DIR (play back with "
                        "--source replay:DIR)")
    p.add_argument("--dataset", type=Path, default=None, metavar="DIR",
                   help="record episodes (page: Record / Stop & save) into a LeRobotDataset "
                        "v3 in DIR (appends to one already there)")
    p.add_argument("--dataset-repo-id", default=None, metavar="NAME",
                   help="the dataset's name on a hub (e.g. me/pick_cube), kept in info.json")
    p.add_argument("--mcap", type=Path, default=None, metavar="FILE",
                   help="record the session into FILE.mcap (Foxglove; replay:FILE.mcap)")
    p.add_argument("--split-on-fist", action="store_true",
                   help="a FIST ends and saves the episode being recorded")
    p.add_argument("--max-episode-s", type=float, default=None, metavar="S",
                   help="save an episode after S seconds and begin the next")
    return p


def config_from_args(args: argparse.Namespace) -> AppConfig:
    """The :class:`AppConfig` of parsed options (raises ConfigError for bad values)."""
    spec = parse_source_spec(args.source)
    if args.every_frame and spec.kind not in EVERY_FRAME_KINDS:
        raise ConfigError(f"--every-frame needs a file:, folder: or replay: source, got "
                          f"{args.source!r} (a live source is never paused for the pipeline)")
    return AppConfig(
        server=ServerConfig(host=args.host, port=args.port, api_port=args.api_port,
                            estop_port=args.estop_port,
                            allow_hosts=tuple(args.allow_host),
                            allow_origins=tuple(args.allow_origin),
                            scene_quality=args.scene_quality),
        source=SourceConfig(spec=args.source, fps=args.fps, every_frame=args.every_frame),
        pipeline=PipelineConfig(model=args.model, backend=args.backend),
        profile=args.profile, robot=args.robot, bridge=args.bridge or default_bridge(args.robot),
        rosbridge_url=args.rosbridge_url, record=args.record, dataset=args.dataset,
        dataset_repo_id=args.dataset_repo_id, mcap=args.mcap,
        record_split_on_fist=args.split_on_fist, record_max_episode_s=args.max_episode_s)


def default_bridge(robot: str) -> str:
    """``mujoco`` when the robot's MJCF is cached, else ``sim`` with a note saying why."""
    from app.errors import RobotError
    from app.robot.description import cached_mjcf

    try:
        cached_mjcf(robot)
    except (RobotError, ConfigError) as exc:
        print(f"note: no physics scene, the kinematic sim instead: {exc}", file=sys.stderr)
        return "sim"
    return "mujoco"


def exposure_message(host: str, key_query: str) -> str:
    """Who can reach the servers, in words, for the start-up message."""
    from app.security.hosts import WILDCARD_BINDS, is_loopback

    if not key_query:
        return f"reachable from this machine only ({host}); no key needed"
    if is_loopback(host):
        return (f"reachable from this machine only ({host}), by whoever has the key in the "
                "URLs above")
    where = "every network interface" if host in WILDCARD_BINDS else host
    return (f"WARNING: reachable from other machines ({where}): anyone who can reach it and "
            "has the key in the URLs above can view, take control and move the robot; the "
            "key is printed only here")


def cli(argv: list[str]) -> int:
    """Run until Ctrl-C (or SIGTERM); returns 0 after a clean stop."""
    args = build_parser().parse_args(argv)
    config = config_from_args(args)
    from app.ui.teleop_app import TeleopApp

    app = TeleopApp(config)
    app.start()
    demo = " (demo source: a simulated operator)" if app.pipeline.source.is_demo else ""
    key = app.key_query
    print(f"Hands-Free is running{demo}:\n  page        {app.url}/{key}\n"
          f"  camera/API  {app.api_url}   (browser camera page at {app.api_url}/{key})\n"
          f"  e-stop      POST {app.estop_url}/api/estop   (its own process)\n"
          f"  {exposure_message(config.server.host, key)}\n"
          "Press Ctrl-C to stop.", flush=True)
    done = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        while not done.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        print("stopping…", flush=True)
        app.stop()
    left = join_the_rest(STOP_WAIT_S)
    if left:
        # leaving now, not at the interpreter's shutdown, which would abort on them
        print(f"stopped; leaving {', '.join(left)} still running after {STOP_WAIT_S:.0f} s",
              file=sys.stderr, flush=True)
        sys.stdout.flush()
        os._exit(0)
    return 0
