"""Settings of the app, as frozen dataclasses with units in every field's doc.

:class:`AppConfig` composes the settings of the server, the frame source and the pipeline;
the robot, gestures and geometry packages keep their own config dataclasses beside their
code and are composed here by reference (the profile path, the robot name).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from app.checks import Bound, check_ranges
from app.errors import ConfigError, choices_message

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PROFILE = REPO_ROOT / "calibration" / "default.yaml"
FRONTEND_DIR = REPO_ROOT / "frontend_assets"


SCENE_QUALITIES = ("auto", "full", "light")
"""How the page's 3-D view is drawn (:class:`ServerConfig`'s ``scene_quality``)."""


@dataclass(frozen=True)
class ServerConfig:
    """Where the web app listens.

    host: bind address; 127.0.0.1 unless the user asks for another with ``--host``.
    port: TCP port of the viser page (the 3-D scene, camera panel and controls).
    api_port: TCP port of the HTTP API, the browser-capture page and its frame websocket;
        ``None`` means the port viser got + 1 (viser moves up when its port is taken);
        0 lets the OS choose.
    estop_port: TCP port of the e-stop port (``POST /api/estop``, served by a process of its
        own so that a connection flood cannot delay it); ``None`` means the API's port + 1
        (0 when the API's is 0); 0 lets the OS choose.
    ui_rate_hz: most UI refreshes per second in [Hz] (the UI never blocks the pipeline).
    control_lease_s: an HTTP controller that sends nothing for this long in [s] loses
        control and the robot holds.
    allow_hosts: ``Host`` names served besides the loopback names and the bind address
        (``--allow-host``; see :mod:`app.security.hosts`).
    allow_origins: page origins (``scheme://host[:port]``) allowed to open the websockets
        and send commands besides the page's own (``--allow-origin``).
    scene_quality: how the page's 3-D view is drawn (``--scene-quality``, one of
        ``SCENE_QUALITIES``): ``full``, viser's shadows and environment lighting and
        Rethink's meshes as they are; ``light``, flat lights without either and the meshes
        with fewer triangles, for a browser that draws in software (no GPU, a VM, a remote
        desktop); ``auto``, light or full for each viewer from the renderer and the frame
        rate its page reports (``app.ui.page.scene_quality``).
    """

    host: str = "127.0.0.1"
    port: int = 8080
    api_port: int | None = None
    estop_port: int | None = None
    ui_rate_hz: float = 30.0
    control_lease_s: float = 5.0
    allow_hosts: tuple[str, ...] = ()
    allow_origins: tuple[str, ...] = ()
    scene_quality: str = "auto"

    def __post_init__(self) -> None:
        if self.scene_quality not in SCENE_QUALITIES:
            raise ConfigError(choices_message("--scene-quality", self.scene_quality,
                                              SCENE_QUALITIES))
        check_ranges(self, {
            "port": Bound(0, 65535, integer=True),
            "api_port": Bound(0, 65535, integer=True, optional=True),
            "estop_port": Bound(0, 65535, integer=True, optional=True),
            "ui_rate_hz": Bound(0.0, 30.0, low_open=True, unit="Hz"),
            "control_lease_s": Bound(0.0, low_open=True, unit="s"),
        })
        for origin in self.allow_origins:
            scheme, _, rest = origin.partition("://")
            if scheme not in ("http", "https") or not rest or "/" in rest.rstrip("/"):
                raise ConfigError(f"--allow-origin {origin!r} must look like "
                                  "http://host:port or https://host")
        for name in self.allow_hosts:
            if not name or any(c in name for c in "/ @"):
                raise ConfigError(f"--allow-host {name!r} must be a host name or address")


@dataclass(frozen=True)
class SourceConfig:
    """The frame source.

    spec: ``auto``, ``camera:N``, ``url:URL``, ``file:VIDEO``, ``folder:DIR``, ``browser`` or
        ``demo`` (see :func:`app.sources.parse_source_spec`).
    fps: frame rate in [Hz] of sources that set their own pace (file, folder, demo).
    width, height: image size in [px] requested from cameras and made by the demo.
    max_width, max_height: frames pushed by clients (browser, ``POST /api/frame``) larger
        than this in [px], or smaller than 32 px, are dropped and counted.
    reopen_min_s, reopen_max_s: back-off in [s] between attempts to reopen a camera that
        disappeared (doubling from min to max).
    loop: file and folder sources start again at the end.
    every_frame: file, folder and replay sources hand over each frame only when the
        pipeline asks for the next one: no pacing, no frame skipped, as fast as the
        pipeline takes them (to re-run perception over a recording); live sources ignore it.
    """

    spec: str = "auto"
    fps: float = 30.0
    width: int = 640
    height: int = 480
    max_width: int = 3840
    max_height: int = 2160
    reopen_min_s: float = 0.25
    reopen_max_s: float = 4.0
    loop: bool = True
    every_frame: bool = False

    def __post_init__(self) -> None:
        check_ranges(self, {
            "fps": Bound(0.0, 240.0, low_open=True, unit="Hz"),
            "width": Bound(32, unit="px"),
            "height": Bound(32, unit="px"),
            "reopen_min_s": Bound(0.0, low_open=True, unit="s"),
        })
        if not self.reopen_min_s <= self.reopen_max_s:
            raise ConfigError("reopen back-off needs 0 < reopen_min_s <= reopen_max_s, got "
                              f"{self.reopen_min_s} and {self.reopen_max_s}")


BRIDGES = ("sim", "ros", "mujoco")
"""The robot bridges: the kinematic arm in the app, a real one over rosbridge, or the
physics scene (``app.physics``: MuJoCo, objects on W)."""

TRACKER_MODELS = ("full", "lite")
"""The hand landmark model sizes (MediaPipe's full and lite)."""

TRACKER_BACKENDS = ("auto", "openvino", "torch", "litert")
"""The HandTracker's runtimes (``app.perception.runtime.BACKENDS``, which a test keeps equal;
config sits below perception, so it names them itself)."""


@dataclass(frozen=True)
class PipelineConfig:
    """The pipeline worker.

    restart_backoff_s: pause in [s] before the worker restarts after a stage failed.
    frame_wait_s: longest wait in [s] for a new frame before the worker reports the
        source as stalled (the robot holds meanwhile).
    stale_frame_s: frames older than this in [s] when the worker takes them are skipped
        (counted), so a slow stage never works on a backlog.
    model: the HandTracker model, ``full`` or ``lite``.
    device: torch device for the HandTracker (``auto``, ``cpu``, ``cuda``).
    backend: the HandTracker's runtime (``auto``: torch on CUDA when there is a GPU,
        else ``openvino``; or ``openvino``, ``torch``, ``litert``).
    max_hands: most hands tracked at once.
    """

    restart_backoff_s: float = 0.5
    frame_wait_s: float = 1.0
    stale_frame_s: float = 0.5
    model: str = "full"
    device: str = "auto"
    backend: str = "auto"
    max_hands: int = 1

    def __post_init__(self) -> None:
        if self.model not in TRACKER_MODELS:
            raise ConfigError(choices_message("model", self.model, TRACKER_MODELS))
        if self.backend not in TRACKER_BACKENDS:
            raise ConfigError(choices_message("backend", self.backend, TRACKER_BACKENDS))
        check_ranges(self, {
            "restart_backoff_s": Bound(0.0, unit="s"),
            "frame_wait_s": Bound(0.0, low_open=True, unit="s"),
            "stale_frame_s": Bound(0.0, low_open=True, unit="s"),
        })


@dataclass(frozen=True)
class AppConfig:
    """Everything ``handsfree serve`` needs.

    profile: path of the calibration profile (YAML) the mapping starts with.
    robot: name of a robot description under ``robots/`` (``sawyer``).
    bridge: ``sim`` (robot state in the app), ``ros`` (rosbridge; the sim mirrors it) or
        ``mujoco`` (the physics scene with objects on W; ``handsfree serve``'s default).
    rosbridge_url: websocket URL of rosbridge when ``bridge == "ros"``.
    record: folder to record the processed frames and states into (``replay:DIR`` plays
        it back), or None.
    dataset: LeRobotDataset v3 folder the page's episodes go into (``app.record``), or None;
        dataset_repo_id: its name on a hub. mcap: MCAP file the session goes into, or None.
    record_split_on_fist / record_max_episode_s: an episode ends on FIST / after this
        long [s] (None: no limit).
    """

    server: ServerConfig = field(default_factory=ServerConfig)
    source: SourceConfig = field(default_factory=SourceConfig)
    pipeline: PipelineConfig = field(default_factory=PipelineConfig)
    profile: Path = DEFAULT_PROFILE
    robot: str = "sawyer"
    bridge: str = "sim"
    rosbridge_url: str = "ws://127.0.0.1:9090"
    record: Path | None = None
    dataset: Path | None = None
    dataset_repo_id: str | None = None
    mcap: Path | None = None
    record_split_on_fist: bool = False
    record_max_episode_s: float | None = None

    def __post_init__(self) -> None:
        if self.bridge not in BRIDGES:
            raise ConfigError(choices_message("bridge", self.bridge, BRIDGES))
