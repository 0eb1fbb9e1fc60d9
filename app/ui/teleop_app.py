"""The teleoperation app: viser page, HTTP API, pipeline and robot, started and stopped
together.

Page layout (viser GUI): each viewer's safety bar (``app.ui.page.safety_bar``) on top, then a
tab group with **Teleop** (HUD, controls, the Record folder; ``app.ui.page.operator_page``;
the camera view is a panel docked left of the 3-D view) and **Calibration** (the wizard
of ``app.ui.wizard.calibration_wizard``, mounted in that tab, under each viewer's view-only veil of
``app.ui.wizard.view_only``). The scene holds the robot, W with the live camera image on it, the
target, the reached point, the mapped hand and the camera.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import viser

from app.config import FRONTEND_DIR, AppConfig
from app.errors import ConfigError
from app.geometry.camera_in_robot import camera_pose_R, workspace_corners_R
from app.geometry.profile import CalibrationProfile
from app.robot.display import load_display_robot
from app.seam.commands import EStop, HttpClient, PageViewer, SaveCalibration
from app.security.page_text import md_text, plain
from app.security.policy import WebPolicy
from app.security.viser_gate import NEEDS_CONTROL, ViserGate
from app.security.viser_guard import start_viser
from app.sources import FrameRecorder, FrameSource, PushSource
from app.teleop.session import TeleopSession
from app.ui.http.estop_port import EStopPort
from app.ui.http.server import ApiBind, ApiServer
from app.ui.page.boot_script import boot_html
from app.ui.page.operator_page import OperatorPage, PageContext
from app.ui.page.panel import PageSnapshot
from app.ui.page.scene import SceneGeometry, SceneView
from app.ui.wizard.demo_board import DemoBoard
from app.worker import Worker

if TYPE_CHECKING:
    from app.record.recorder import Recorder
    from app.robot.tool_links import ToolLink
    from app.ui.page.physics_panel import PhysicsPanel, PhysicsSceneView
    from app.ui.page.record_panel import RecordPanel
    from app.ui.wizard.calibration_wizard import CalibrationWizard

_log = logging.getLogger(__name__)


@dataclass
class AppTabs:
    """The page's tabs; the calibration wizard mounts itself in ``calibration``."""

    teleop: viser.GuiTabHandle
    calibration: viser.GuiTabHandle


def scene_geometry(profile: CalibrationProfile, size_m: tuple[float, float]) -> SceneGeometry:
    """W's corners and the camera, mapped into R through ``profile``."""
    position_R, R_robot_camera = camera_pose_R(profile)
    wxyz = viser.transforms.SO3.from_matrix(R_robot_camera).wxyz
    K = profile.camera.K
    width, height = profile.camera.image_size
    fov = 2.0 * np.arctan(height / (2.0 * K[1, 1]))
    return SceneGeometry(workspace_corners_R(profile, size_m), position_R, np.asarray(wxyz),
                         float(fov), width / height)


class TeleopApp:
    """Everything ``handsfree serve`` runs: a :class:`TeleopSession` (built from ``config``,
    ``source`` and ``tracker`` as documented there) with its page, API and UI thread."""

    def __init__(self, config: AppConfig, source: FrameSource | None = None,
                 tracker=None) -> None:
        self.config = config
        self.session = session = TeleopSession(config, source, tracker)
        self.robot_model = session.robot_model
        self.bridge = session.bridge
        self.controller = session.controller
        self.mapper = session.mapper
        self.gestures = session.gestures
        self.robot = session.robot
        self.teleop = session.teleop
        self.pipeline = session.pipeline
        self.arbiter = session.arbiter
        self.gate = session.gate
        session.on_control_released(self._control_lost)
        session.on_source_switched(lambda _source: self._attach_demo_board())
        self.server: viser.ViserServer | None = None
        self.policy: WebPolicy | None = None
        self.viser_gate: ViserGate | None = None
        self.api: ApiServer | None = None
        self.estop_port: EStopPort | None = None
        self.tabs: AppTabs | None = None
        self.scene: SceneView | None = None
        self.page: OperatorPage | None = None
        self.robot_note: viser.GuiMarkdownHandle | None = None
        self.wizard: CalibrationWizard | None = None
        self.wizard_tool: ToolLink | None = None
        self.demo_board: DemoBoard | None = None  # the demo source's boards for the wizard
        self._ui = Worker("ui", self._ui_step, period_s=1.0 / config.server.ui_rate_hz,
                          on_error=self._ui_failed)
        self._last_seq = -1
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
    def estop_url(self) -> str:
        """The e-stop port's base URL (``POST /api/estop``)."""
        assert self.estop_port is not None
        return f"http://{_display_host(self.config.server.host)}:{self.estop_port.port}"

    @property
    def key_query(self) -> str:
        """``?key=…`` to open the pages with when the server needs its launch key, else
        ``""``."""
        key = None if self.policy is None else self.policy.key
        return "" if key is None else f"?key={key.secret}"

    @property
    def ui_updates(self) -> int:
        """UI refreshes pushed since start (for the benchmark)."""
        return self._ui_updates

    def start(self) -> None:
        """Start the session (episode recorder, robot loop, pipeline), viser page, API and
        the UI thread."""
        cfg = self.config.server
        self.session.start()
        self.policy = policy = WebPolicy.for_bind(cfg.host, cfg.port, cfg.allow_hosts,
                                                  cfg.allow_origins)
        try:
            self.server = server = start_viser(policy, cfg.host, cfg.port,
                                               page_head=boot_html(cfg.scene_quality),
                                               label="Hands-Free", verbose=False)
        except ConfigError:
            self.session.stop()
            raise
        server.on_client_disconnect(
            lambda client: self.arbiter.release_viewer(
                client.client_id, f"viewer #{client.client_id} disconnected"))
        self.viser_gate = ViserGate(server, self.gate, self._refused)
        self.viser_gate.install()                    # before any page event is handled
        self._build_page()  # each viewer's E-STOP and Take control are let through the gate
        # the API's port follows the viewer's unless given (a busy viewer port is an error)
        api_port = cfg.api_port if cfg.api_port is not None else (
            0 if cfg.port == 0 else server.get_port() + 1)
        self.api = ApiServer(self.session, ApiBind(
            cfg.host, api_port, policy,
            self.url + (f"/{self.key_query}" if self.key_query else ""), FRONTEND_DIR))
        try:
            self.api.start()
            exposed = cfg.host not in ("127.0.0.1", "localhost", "::1")
            assert self.page is not None
            self.page.set_api(self.api_url, self.api.port if exposed else None,
                              self.key_query)
        except OSError as exc:
            self.api = None
            self.stop()
            raise ConfigError(f"cannot serve the HTTP API on {cfg.host}:{api_port} ({exc}); "
                              "choose another with --api-port") from None
        self._start_estop_port()
        self._ui.start()
        if self.config.record is not None:
            self.session.start_recording(Path(self.config.record))

    @property
    def frame_recorder(self) -> FrameRecorder | None:
        """The frame recorder of ``--record`` (every processed frame and its snapshot), or
        None."""
        return self.session.frame_recorder

    @property
    def record_panel(self) -> RecordPanel | None:
        """The page's *Record* folder (with --dataset / --mcap), or None."""
        return None if self.page is None else self.page.record_panel

    @property
    def physics_panel(self) -> PhysicsPanel | None:
        """The page's *Scene* folder (with --bridge mujoco), or None."""
        return None if self.page is None else self.page.physics_panel

    @property
    def physics_view(self) -> PhysicsSceneView | None:
        """The physics scene's objects in the 3-D view (with --bridge mujoco), or None."""
        objects = None if self.page is None else self.page.physics_view
        return None if objects is None else objects.view

    @property
    def episode_recorder(self) -> Recorder | None:
        """The episode recorder of ``--dataset`` / ``--mcap`` (built by :meth:`start`), or
        None."""
        return self.session.episode_recorder

    def _start_estop_port(self) -> None:
        """The flood-proof e-stop on its own port and process (``ui/http/estop_port.py``)."""
        cfg = self.config.server
        assert self.api is not None and self.policy is not None
        port = cfg.estop_port if cfg.estop_port is not None else (
            0 if self.api.port == 0 or cfg.api_port == 0 else self.api.port + 1)
        self.estop_port = EStopPort(
            lambda by: self.session.apply(EStop(by), HttpClient(None)), self.policy,
            cfg.host, port, self.api.port)
        try:
            self.estop_port.start()
        except OSError as exc:
            self.estop_port = None
            self.stop()
            raise ConfigError(f"cannot serve the e-stop port on {cfg.host}:{port} ({exc}); "
                              "choose another with --estop-port") from None

    def stop(self) -> None:
        """Stop everything; the robot holds."""
        if self.estop_port is not None:
            self.estop_port.stop()
        self._ui.stop(timeout_s=3.0)
        if self.wizard is not None:
            self.wizard.close()
        self.session.stop()
        if self.api is not None:
            self.api.stop()
        if self.server is not None:
            self.server.stop()

    def _control_lost(self, reason: str) -> None:
        """Control was released or its client went away (the session made the robot
        hold, :meth:`TeleopSession.control_lost`): every viewer is told (the controls
        follow at the next tick)."""
        why = reason.removeprefix("control released: ")
        for client in (self.server.get_clients().values() if self.server else ()):
            client.add_notification("Control released", f"{why[:1].upper()}{why[1:]}. The "
                                    "robot holds until someone takes control and enables "
                                    "it.", auto_close_seconds=8.0, color="yellow")

    def _refused(self, client_id: int, why: str = NEEDS_CONTROL) -> None:
        """A viewer's widget message was refused: tell it how to get control, or what was
        wrong with the value."""
        client = self.server.get_clients().get(client_id) if self.server else None
        if client is None:
            return
        if why == NEEDS_CONTROL:
            client.add_notification("View only", "Press 'Take control' first; only the "
                                    "controller can change anything.",
                                    auto_close_seconds=4.0, color="red")
        else:
            client.add_notification("Not accepted", plain(why), auto_close_seconds=6.0,
                                    color="red")

    def switch_source(self, spec: str) -> None:
        """Open ``spec`` and feed the pipeline from it (raises when it cannot be opened);
        for tools and tests: an operator's switch is a ``SwitchSource`` through
        ``TeleopSession.apply``."""
        self.session.switch_source(spec)

    def _attach_demo_board(self) -> None:
        """The source switched: the wizard's demo board draws into a new demo source."""
        demo = self.session.demo_source
        if self.demo_board is not None and demo is not None:
            self.demo_board.attach(demo)

    def switch_profile(self, profile: CalibrationProfile) -> None:
        """The hook the calibration wizard calls after saving: new mapping from the next
        frame on, W redrawn, the robot holds; nothing restarts."""
        self.session.switch_profile(profile)

    # -- page ----------------------------------------------------------------------------
    def _build_page(self) -> None:
        server, gate = self.server, self.viser_gate
        assert server is not None and gate is not None
        display = load_display_robot(self.robot_model)
        geometry = scene_geometry(self.mapper.profile, self.robot_model.config.workspace.size_m)
        self.scene = SceneView(server, display, geometry,
                               quality=self.config.server.scene_quality)
        group = server.gui.add_tab_group()
        teleop = group.add_tab("Teleop", viser.Icon.HAND_FINGER)
        calibration = group.add_tab("Calibration", viser.Icon.RULER_MEASURE)
        self.tabs = AppTabs(teleop, calibration)
        sources = tuple(dict.fromkeys((self._source_spec(), "demo", "browser", "camera:0",
                                       "camera:1")))
        with calibration:
            demo = self.session.demo_source
            if demo is not None:
                self.demo_board = DemoBoard(demo)
            self.wizard = self._mount_wizard(server)
        # the wizard is shared by every viewer: each viewer without control sees it veiled
        scene_controls = () if self.wizard is None else self.wizard.robot.scene_controls
        self.page = OperatorPage(PageContext(server, self.session, self.scene, teleop,
                                             calibration, sources, gate.let, scene_controls,
                                             self.config.server.scene_quality))
        with teleop:
            self.robot_note = server.gui.add_markdown(md_text(display.note))
        self.page.open()  # each viewer's E-STOP and Take control are let through the gate

    def _source_spec(self) -> str:
        source = self.pipeline.source
        return "demo" if source.is_demo else "browser" if isinstance(source, PushSource) \
            else source.name

    def _mount_wizard(self, server: viser.ViserServer) -> CalibrationWizard | None:
        try:
            from app.robot.tool_links import ControllerTool, JointStateTool, PausingTool
            from app.ui.wizard.calibration_wizard import CalibrationWizard
            from app.ui.wizard.robot import default_markers_w
            from app.ui.wizard.state import WizardLinks, WizardWorkspace
        except ImportError as exc:
            server.gui.add_markdown(f"The calibration wizard is not available: {md_text(exc)}")
            return None

        def latest_frame():
            return self.pipeline.source.latest()

        if self.config.bridge in ("sim", "mujoco"):
            tool: ToolLink = PausingTool(ControllerTool(self.controller), self._pause_teleop)
        else:
            tool = JointStateTool(self.robot_model, lambda: self.controller.state.measured_q)
        self.wizard_tool = tool
        ws = self.robot_model.config.workspace
        links = WizardLinks(latest_frame, tool, get_profile=lambda: self.mapper.profile,
                            on_save=self._save_profile,
                            profile_dir=Path(self.config.profile).parent,
                            get_hand_px=self.session.hand_px, demo_board=self.demo_board,
                            someone_calibrates=self._a_viewer_holds_control)
        return CalibrationWizard(server, links, WizardWorkspace(
            default_markers_w(ws.size_m),
            T_robot_workspace_shown=np.asarray(self.mapper.profile.robot.T_robot_workspace,
                                               float),
            size_m=ws.size_m))

    def _a_viewer_holds_control(self) -> bool:
        """Whether a viewer of the page holds control (only it may calibrate)."""
        holder = self.arbiter.holder
        return holder is not None and holder.kind == "viser"

    def _save_profile(self, profile: CalibrationProfile, path: Path,
                      client_id: int | None) -> None:
        """The wizard's Save, pressed by viewer ``client_id``: a ``SaveCalibration``
        through ``TeleopSession.apply`` (who may; the file written, then switched to)."""
        self.session.apply(SaveCalibration(profile, path), PageViewer(client_id))

    def _pause_teleop(self) -> None:
        """The wizard moves the arm: teleoperation lets go (deadman off); the controls
        follow at the next tick."""
        self.session.pause_for_wizard()

    def _ui_step(self) -> None:
        """One refresh of the page from the newest snapshot (the UI worker, ≤ ui_rate_hz)."""
        server, page, scene = self.server, self.page, self.scene
        assert server is not None and page is not None and scene is not None
        snap = self.pipeline.snapshot()
        if self._geometry_dirty.is_set():
            self._geometry_dirty.clear()
            scene.set_geometry(scene_geometry(
                self.mapper.profile, self.robot_model.config.workspace.size_m))
            page.set_geometry()
        shown = PageSnapshot(self.session.physical(snap), self.pipeline.source,
                             self._source_spec(), snap.seq != self._last_seq, time.monotonic())
        with server.atomic():
            page.refresh(shown)
        self._last_seq = snap.seq
        self._ui_updates += 1

    def _ui_failed(self, exc: Exception) -> None:
        """The page must keep updating: log each new kind of failure once."""
        message = f"{type(exc).__name__}: {exc}"
        if message != self._last_ui_error:
            _log.error("UI update failed", exc_info=exc)
            self._last_ui_error = message


def _display_host(host: str) -> str:
    return "127.0.0.1" if host in ("0.0.0.0", "") else host
