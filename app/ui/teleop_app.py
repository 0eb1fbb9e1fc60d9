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
from app.seam.commands import EStop, HttpClient, PageViewer
from app.security.page_text import md_text, plain
from app.security.policy import WebPolicy
from app.security.viser_gate import NEEDS_CONTROL, ViserGate
from app.security.viser_guard import start_viser
from app.sources import FrameRecorder, FrameSource, PushSource
from app.teleop.session import TeleopSession
from app.ui.http.estop_port import EStopPort
from app.ui.http.server import ApiServer
from app.ui.page.operator_page import OperatorPage
from app.ui.page.scene import SceneGeometry, SceneView
from app.ui.wizard.demo_board import DemoBoard
from app.ui.wizard.view_only import ViewOnlyVeil
from app.worker import Worker

RECORDING_OFF = ("**Recording is off.** To record demonstrations, start the app with "
                 "`handsfree serve --dataset DIR` (a LeRobot dataset; `--mcap FILE.mcap` "
                 "records the whole session); a *Record* folder then shows here.")
"""The Teleop tab's line where the *Record* folder would be, without --dataset / --mcap."""

if TYPE_CHECKING:
    from app.record.recorder import Recorder
    from app.ui.page.record_panel import RecordPanel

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
        self.server: viser.ViserServer | None = None
        self.api: ApiServer | None = None
        self.estop_port: EStopPort | None = None
        self.tabs: AppTabs | None = None
        self.wizard = None
        self.demo_board: DemoBoard | None = None  # the demo source's boards for the wizard
        self.record_panel: RecordPanel | None = None  # with --dataset / --mcap
        self.physics_panel = None  # with --bridge mujoco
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
        key = self.policy.key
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
        self.policy = WebPolicy.for_bind(cfg.host, cfg.port, cfg.allow_hosts, cfg.allow_origins)
        try:
            self.server = start_viser(self.policy, cfg.host, cfg.port, label="Hands-Free",
                                      verbose=False)
        except ConfigError:
            self.session.stop()
            raise
        self.server.on_client_disconnect(
            lambda client: self.arbiter.release_viewer(
                client.client_id, f"viewer #{client.client_id} disconnected"))
        self.viser_gate = ViserGate(self.server, self.gate, self._refused)
        self.viser_gate.install()                    # before any page event is handled
        self._build_page()  # each viewer's E-STOP and Take control are let through the gate
        # the API's port follows the viewer's unless given (a busy viewer port is an error)
        api_port = cfg.api_port if cfg.api_port is not None else (
            0 if cfg.port == 0 else self.server.get_port() + 1)
        self.api = ApiServer(self.pipeline, self.session.rules, self.arbiter, FRONTEND_DIR, cfg.host,
                             api_port, self.url + (f"/{self.key_query}" if self.key_query
                                                   else ""), cfg.control_lease_s, self.policy,
                             recorder=self.session.episode_recorder)
        try:
            self.api.start()
            exposed = cfg.host not in ("127.0.0.1", "localhost", "::1")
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
    def episode_recorder(self) -> Recorder | None:
        """The episode recorder of ``--dataset`` / ``--mcap`` (built by :meth:`start`), or
        None."""
        return self.session.episode_recorder

    def _start_estop_port(self) -> None:
        """The flood-proof e-stop on its own port and process (``ui/http/estop_port.py``)."""
        cfg = self.config.server
        assert self.api is not None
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
        if self.wizard is not None and hasattr(self.wizard, "close"):
            self.wizard.close()
        self.session.stop()
        if self.api is not None:
            self.api.stop()
        if self.server is not None:
            self.server.stop()

    def _control_lost(self, reason: str) -> None:
        """Control was released or its client went away (the session made the robot
        hold, :meth:`TeleopSession.control_lost`): the controls show it."""
        page = getattr(self, "page", None)
        if page is not None:
            page.viewers.sync()
        why = reason.removeprefix("control released: ")
        for client in (self.server.get_clients().values() if self.server else ()):
            client.add_notification("Control released", f"{why[:1].upper()}{why[1:]}. The "
                                    "robot holds until someone takes control and enables "
                                    "it.", auto_close_seconds=8.0, color="yellow")

    def _estop(self, by: str) -> None:
        """A viewer's E-STOP or Space key: anyone may, so the sender need not be known."""
        self.session.apply(EStop(by), PageViewer(None))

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
        """Open ``spec`` and feed the pipeline from it (raises when it cannot be opened)."""
        self.session.switch_source(spec)
        demo = self.session.demo_source
        if self.demo_board is not None and demo is not None:
            self.demo_board.attach(demo)

    def switch_profile(self, profile: CalibrationProfile) -> None:
        """The hook the calibration wizard calls after saving: new mapping from the next
        frame on, W redrawn, the robot holds; nothing restarts."""
        self.session.switch_profile(profile)

    # -- page ----------------------------------------------------------------------------
    def _build_page(self) -> None:
        server = self.server
        assert server is not None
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
        with teleop:
            self.page = OperatorPage(server, self.scene, self.mapper,
                                     self.robot_model.config.workspace.size_m, self.session.rules,
                                     self.arbiter, sources, self.switch_source,
                                     self._estop,
                                     let=self.viser_gate.let)
            if self.session.episode_recorder is not None:
                from app.ui.page.record_panel import RecordPanel

                record_panel = RecordPanel(self.session.episode_recorder, self.gate)
                self.page.viewers.add_part(server.gui.add_folder("Record"),
                                           record_panel.controls)
                self.record_panel = record_panel
            else:
                server.gui.add_markdown(RECORDING_OFF)
            self.physics_panel = self._mount_physics(server)
            self.robot_note = server.gui.add_markdown(md_text(display.note))
        with calibration:
            demo = self.session.demo_source
            if demo is not None:
                self.demo_board = DemoBoard(demo)
            self.wizard = self._mount_wizard(server)
        # the wizard is shared by every viewer: each viewer without control sees it veiled
        scene_controls = () if self.wizard is None else self.wizard.robot.scene_controls
        self.page.viewers.add_part(calibration, lambda client: ViewOnlyVeil(
            client, self.arbiter, scene_controls))

    def _mount_physics(self, server: viser.ViserServer):
        """With ``--bridge mujoco``: the scene's objects in the 3-D view and the Scene folder."""
        if self.session.physics is None:
            return None
        from app.ui.page.physics_panel import PhysicsPanel, PhysicsSceneView

        self.physics_view = PhysicsSceneView(server, self.session.physics.world.scene)
        panel = PhysicsPanel(self.session, self.gate)
        self.page.viewers.add_part(server.gui.add_folder("Scene"), panel.controls)
        return panel

    def _source_spec(self) -> str:
        source = self.pipeline.source
        return "demo" if source.is_demo else "browser" if isinstance(source, PushSource) \
            else source.name

    def _mount_wizard(self, server: viser.ViserServer):
        try:
            from app.robot.tool_links import ControllerTool, JointStateTool, PausingTool, ToolLink
            from app.ui.wizard.calibration_wizard import CalibrationWizard
            from app.ui.wizard.robot import default_markers_w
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
        return CalibrationWizard(server, latest_frame, tool=tool, get_hand_px=self.session.hand_px,
                                 get_profile=lambda: self.mapper.profile,
                                 on_save=self.switch_profile,
                                 profile_dir=Path(self.config.profile).parent,
                                 markers_w=default_markers_w(ws.size_m),
                                 workspace_size_m=ws.size_m,
                                 T_robot_workspace_shown=np.asarray(
                                     self.mapper.profile.robot.T_robot_workspace, float),
                                 demo_board=self.demo_board)

    def _pause_teleop(self) -> None:
        """The wizard moves the arm: teleoperation lets go (deadman off); the controls show it."""
        if self.session.pause_for_wizard():
            self.page.viewers.sync()

    def _ui_step(self) -> None:
        """One refresh of the page from the newest snapshot (the UI worker, ≤ ui_rate_hz)."""
        snap = self.pipeline.snapshot()
        if self._geometry_dirty.is_set():
            self._geometry_dirty.clear()
            self.scene.set_geometry(scene_geometry(
                self.mapper.profile, self.robot_model.config.workspace.size_m))
            self.page.set_geometry()
            self.page.viewers.sync()
        assert self.server is not None
        if self.record_panel is not None:
            self.record_panel.refresh()  # read once; each viewer's Record folder shows it
        if self.physics_panel is not None:
            self.physics_panel.refresh()
            snap = self.session.physical(snap)
        with self.server.atomic():
            if self.physics_panel is not None:
                self.physics_view.update(self.session.physics.state())
            self.scene.update(snap)
            self.page.update(snap, self.pipeline.source, self._source_spec(),
                             snap.seq != self._last_seq)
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
