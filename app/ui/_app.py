"""The teleoperation app: viser page, HTTP API, pipeline and robot, started and stopped
together.

Page layout (viser GUI): a tab group with **Teleop** (camera panel, HUD, controls) and
**Calibration** (the wizard of ``app.ui.wizard``, mounted in that tab). The scene holds the
robot, W, the target, the reached point, the mapped hand and the camera.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import viser

from app.config import FRONTEND_DIR, AppConfig
from app.errors import ConfigError
from app.geometry.profile import CalibrationProfile
from app.pipeline import Pipeline, _driving_hand
from app.robot import RobotController, RobotModel
from app.robot.bridges.sim import SimBridge
from app.sources import DemoSource, FrameRecorder, FrameSource, PushSource, open_source
from app.ui._api import ApiServer
from app.ui._control import ControlArbiter
from app.ui._controls import ControlsPanel
from app.ui._demo_board import DemoBoardPanel
from app.ui._panels import CameraPanel
from app.ui._scene import SceneGeometry, SceneView
from app.ui._wiring import (
    LazyTracker,
    RobotAdapter,
    Teleop,
    TimedBridge,
    make_commander,
    robot_config_for,
)

_log = logging.getLogger(__name__)


@dataclass
class AppTabs:
    """The page's tabs; the calibration wizard mounts itself in ``calibration``."""

    teleop: viser.GuiTabHandle
    calibration: viser.GuiTabHandle


def scene_geometry(profile: CalibrationProfile, size_m: tuple[float, float]) -> SceneGeometry:
    """W's corners and the camera, mapped into R through ``profile``."""
    mapper = profile.mapper()
    w, h = size_m
    corners = mapper.workspace_to_robot(np.array([[0, 0], [w, 0], [w, h], [0, h]], float))
    # The camera's centre and optical axis, lifted from H into W (scaled by K_s) and then R.
    T_plane_camera = profile.plane.T_plane_camera
    centre_h = profile.plane.camera_center_h
    k = profile.workspace.scale
    xy_w = profile.workspace.plane_to_workspace(centre_h[:2].reshape(1, 2))[0]
    position = mapper.workspace_to_robot(np.array([[xy_w[0], xy_w[1], centre_h[2] * k]]))[0]
    T_rw = np.asarray(profile.robot.T_robot_workspace, float)
    R_wh = np.eye(3)
    R_wh[:2, :2] = profile.workspace.matrix[:2, :2] / k
    R_rc = T_rw[:3, :3] @ R_wh @ T_plane_camera[:3, :3]
    u, _, vt = np.linalg.svd(R_rc)
    R_rc = u @ vt
    wxyz = viser.transforms.SO3.from_matrix(R_rc).wxyz
    K = profile.camera.K
    width, height = profile.camera.image_size
    fov = 2.0 * np.arctan(height / (2.0 * K[1, 1]))
    return SceneGeometry(corners, position, np.asarray(wxyz), float(fov), width / height)


class TeleopApp:
    """Everything ``handsfree serve`` runs.

    config: the app's settings.
    source: a frame source to use instead of ``config.source.spec`` (tests, benchmarks).
    tracker: a hand tracker to use instead of the lazily built HandTracker.
    """

    def __init__(self, config: AppConfig, source: FrameSource | None = None,
                 tracker=None) -> None:
        self.config = config
        profile = CalibrationProfile.load(config.profile)
        robot_cfg = robot_config_for(config, profile)
        self.robot_model = RobotModel(robot_cfg)
        bridge = SimBridge()
        if config.bridge == "ros":
            from app.robot.bridges.ros import RosBridge

            bridge = RosBridge(robot_cfg.joint_names, rosbridge_config(config.rosbridge_url))
        self.bridge = TimedBridge(bridge)
        self.controller = RobotController.for_robot(robot_cfg, self.bridge)
        self.mapper = profile.mapper()
        self.gestures = make_commander(profile)
        self.robot = RobotAdapter(self.controller, enabled=config.bridge == "sim",
                                  bridge=self.bridge)
        self.teleop = Teleop(self.mapper, self.gestures, self.robot)
        self.arbiter = ControlArbiter(config.server.control_lease_s, self._control_lost)
        src = source if source is not None else open_source(config.source.spec, config.source)
        self.pipeline = Pipeline(src, tracker if tracker is not None else
                                 LazyTracker(config.pipeline), self.gestures, self.mapper,
                                 self.robot, config.pipeline)
        self.server: viser.ViserServer | None = None
        self.api: ApiServer | None = None
        self.tabs: AppTabs | None = None
        self.wizard = None
        self.recorder: FrameRecorder | None = None
        self.episodes = None  # app.record.Recorder with --dataset / --mcap
        self.record_panel = None
        self._ui_thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._ui_updates = 0
        self._last_ui_error = ""
        self._geometry_dirty = threading.Event()
        self.mapper.on_update(lambda _m: self._geometry_dirty.set())

    # -- lifecycle -----------------------------------------------------------------------
    @property
    def url(self) -> str:
        """The viser page's URL."""
        assert self.server is not None
        return f"http://{_display_host(self.config.server.host)}:{self.server.get_port()}"

    @property
    def api_url(self) -> str:
        """The HTTP API's base URL (also serves the capture page at ``/``)."""
        assert self.api is not None
        return f"http://{_display_host(self.config.server.host)}:{self.api.port}"

    @property
    def ui_updates(self) -> int:
        """UI refreshes pushed since start (for the benchmark)."""
        return self._ui_updates

    def start(self) -> None:
        """Start robot loop, pipeline, viser page, API and the UI thread."""
        cfg = self.config.server
        self._start_episodes()  # first: a bad --dataset/--mcap stops here, nothing started
        self.controller.start()
        self.pipeline.start()
        self.server = viser.ViserServer(host=cfg.host, port=cfg.port, label="Hands-Free",
                                        verbose=False)
        self.server.on_client_disconnect(
            lambda client: self.arbiter.release_viewer(
                client.client_id, f"viewer #{client.client_id} disconnected"))
        self._build_page()
        # viser moves to the next free port when its own is taken; the API follows it
        api_port = cfg.api_port if cfg.api_port is not None else (
            0 if cfg.port == 0 else self.server.get_port() + 1)
        self.api = ApiServer(self.pipeline, self.teleop, self.arbiter, FRONTEND_DIR, cfg.host,
                             api_port, self.url, cfg.control_lease_s)
        try:
            self.api.start()
            self.api_note.content = (f"Browser camera page and HTTP API: "
                                     f"[{self.api_url}]({self.api_url}/)")
        except OSError as exc:
            self.api = None
            self.stop()
            raise ConfigError(f"cannot serve the HTTP API on {cfg.host}:{api_port} ({exc}); "
                              "choose another with --api-port") from None
        if self.api is not None:
            self.api.recorder = self.episodes
        self._ui_thread = threading.Thread(target=self._ui_loop, name="ui", daemon=True)
        self._ui_thread.start()
        if self.config.record is not None:
            self._start_recording(Path(self.config.record))

    def _start_recording(self, folder: Path) -> None:
        recorder = FrameRecorder(folder)
        last = [-1]

        def record(snap) -> None:
            if snap.frame is not None and snap.frame.index != last[0] and not snap.errors:
                last[0] = snap.frame.index
                recorder.add(snap.frame, snap.to_json())

        self.recorder = recorder
        self.pipeline.add_listener(record)

    def _start_episodes(self) -> None:
        from app.record.recorder import AutoSplit
        from app.record.setup import make_recorder

        c = self.config
        self.episodes = make_recorder(
            c.dataset, c.dataset_repo_id, c.mcap, c.source.fps,
            lambda: self.controller.state.measured_q,
            AutoSplit(c.record_split_on_fist, c.record_max_episode_s))
        if self.episodes is not None:
            self.pipeline.add_listener(self.episodes.on_snapshot)

    def stop(self) -> None:
        """Stop everything; the robot holds."""
        self._stop.set()
        if self._ui_thread is not None:
            self._ui_thread.join(timeout=3.0)
        if self.wizard is not None and hasattr(self.wizard, "close"):
            self.wizard.close()
        self.pipeline.stop()
        if self.recorder is not None:
            self.recorder.close()
        if self.episodes is not None:
            self.episodes.close()
        self.controller.stop()
        if self.api is not None:
            self.api.stop()
        if self.server is not None:
            self.server.stop()

    def _control_lost(self, reason: str) -> None:
        """Control was released or its client went away: the deadman drops, the robot
        holds until someone takes control and enables it again."""
        self.robot.set_enabled(False)
        self.robot.hold(f"{reason}; take control and tick 'Enable' to move")
        controls = getattr(self, "controls", None)
        if controls is not None:
            controls.sync()

    def switch_source(self, spec: str) -> None:
        """Open ``spec`` and feed the pipeline from it (raises when it cannot be opened)."""
        source = open_source(spec, self.config.source)
        self.pipeline.switch_source(source)
        demo_board = getattr(self, "demo_board", None)
        if demo_board is not None and isinstance(source, DemoSource):
            demo_board.attach(source)

    def switch_profile(self, profile: CalibrationProfile) -> None:
        """The hook the calibration wizard calls after saving: new mapping from the next
        frame on, W redrawn, the robot holds; nothing restarts."""
        self.teleop.switch_profile(profile, self.robot_model.config)

    # -- page ----------------------------------------------------------------------------
    def _build_page(self) -> None:
        server = self.server
        assert server is not None
        urdf = self.robot_model.load_display_urdf()
        self.scene = SceneView(server, urdf, scene_geometry(self.mapper.profile,
                                                            self.robot_model.config.workspace.size_m))
        group = server.gui.add_tab_group()
        teleop = group.add_tab("Teleop", viser.Icon.HAND_FINGER)
        calibration = group.add_tab("Calibration", viser.Icon.RULER_MEASURE)
        self.tabs = AppTabs(teleop, calibration)
        sources = tuple(dict.fromkeys((self._source_spec(), "demo", "browser", "camera:0",
                                       "camera:1")))
        with teleop:
            self.camera_panel = CameraPanel(server)
            with server.gui.add_folder("Controls"):
                self.controls = ControlsPanel(server, self.teleop, self.arbiter, sources,
                                              self.switch_source)
            if self.episodes is not None:
                from app.ui._record_panel import RecordPanel

                with server.gui.add_folder("Record"):
                    self.record_panel = RecordPanel(server, self.episodes, self.arbiter)
            self.api_note = server.gui.add_markdown("")
        with calibration:
            source = self.pipeline.source
            if isinstance(source, DemoSource):
                with server.gui.add_folder("Demo board", expand_by_default=False):
                    self.demo_board = DemoBoardPanel(server, source)
            self.wizard = self._mount_wizard(server)

    def _source_spec(self) -> str:
        source = self.pipeline.source
        return "demo" if source.is_demo else "browser" if isinstance(source, PushSource) \
            else source.name

    def _mount_wizard(self, server: viser.ViserServer):
        try:
            from app.ui.wizard import CalibrationWizard
            from app.ui.wizard_robot import ControllerTool, JointStateTool, default_markers_w
        except ImportError as exc:
            server.gui.add_markdown(f"The calibration wizard is not available: {exc}")
            return None

        def latest_frame():
            return self.pipeline.source.latest()

        def hand_px():
            snap = self.pipeline.snapshot()
            hand = _driving_hand(list(snap.hands), snap.fingertip_px)
            return None if hand is None else hand.keypoints_px

        if self.config.bridge == "sim":
            tool = PausingTool(ControllerTool(self.controller), self._pause_teleop)
        else:
            tool = JointStateTool(self.robot_model, lambda: self.controller.state.measured_q)
        self.wizard_tool = tool
        ws = self.robot_model.config.workspace
        return CalibrationWizard(server, latest_frame, tool=tool, get_hand_px=hand_px,
                                 get_profile=lambda: self.mapper.profile,
                                 on_save=self.switch_profile,
                                 profile_dir=Path(self.config.profile).parent,
                                 markers_w=default_markers_w(ws.size_m),
                                 T_robot_workspace_shown=np.asarray(
                                     self.mapper.profile.robot.T_robot_workspace, float))

    def _pause_teleop(self) -> None:
        """The wizard moves the arm: teleoperation lets go (deadman off) so the hand does
        not pull the tool away from the marker being recorded."""
        if self.robot.enabled:
            self.robot.set_enabled(False)
            self.controls.sync()

    def _ui_loop(self) -> None:
        period = 1.0 / self.config.server.ui_rate_hz
        last_seq = -1
        next_t = time.monotonic()
        while not self._stop.is_set():
            try:
                snap = self.pipeline.snapshot()
                if self._geometry_dirty.is_set():
                    self._geometry_dirty.clear()
                    self.scene.set_geometry(scene_geometry(
                        self.mapper.profile, self.robot_model.config.workspace.size_m))
                    self.controls.sync()
                assert self.server is not None
                with self.server.atomic():
                    self.scene.update(snap)
                    if snap.seq != last_seq:
                        self.camera_panel.update(snap)
                    self.controls.refresh_controller()
                    if self.record_panel is not None:
                        self.record_panel.refresh()
                last_seq = snap.seq
                self._ui_updates += 1
            except Exception as exc:  # noqa: BLE001 - the page must keep updating
                message = f"{type(exc).__name__}: {exc}"
                if message != self._last_ui_error:
                    _log.exception("UI update failed")
                    self._last_ui_error = message
            next_t += period
            delay = next_t - time.monotonic()
            if delay < -period:
                next_t = time.monotonic()
            self._stop.wait(max(0.0, delay))


class PausingTool:
    """A wizard ``ToolLink`` that pauses teleoperation before each move it makes.

    inner: the tool that moves the arm (``ControllerTool``); pause: called first.
    """

    can_move = True

    def __init__(self, inner, pause) -> None:
        self._inner = inner
        self._pause = pause

    def tool_position_R(self) -> np.ndarray:
        return self._inner.tool_position_R()

    def move_tool_to(self, p_R: np.ndarray) -> np.ndarray:
        self._pause()
        return self._inner.move_tool_to(p_R)


def rosbridge_config(url: str):
    """A :class:`RosBridgeConfig` for ``ws://HOST:PORT`` (port 9090 when absent)."""
    from urllib.parse import urlparse

    from app.robot.bridges.ros import RosBridgeConfig

    parsed = urlparse(url)
    if parsed.scheme not in ("ws", "wss") or not parsed.hostname:
        raise ConfigError(f"rosbridge URL {url!r} must look like ws://HOST:PORT")
    return RosBridgeConfig(host=parsed.hostname, port=parsed.port or 9090)


def _display_host(host: str) -> str:
    return "127.0.0.1" if host in ("0.0.0.0", "") else host
