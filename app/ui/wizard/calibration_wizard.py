"""The calibration wizard: four steps in the app's page, one at a time, each redoable.

1 Camera (intrinsics from captured board views), 2 Plane H (the board on the table),
3 Robot W → R (the tool brought to each marker of W), 4 Save (tune H → W, name, write,
switch). The wizard is a self-contained component: the app passes in how to get the newest
frame, the robot's tool, the active profile and what to do on save, and mounts it in its
GUI; tests do the same with their own frame callable.

Use::

    with tab:                          # any viser GUI container
        wizard = CalibrationWizard(
            server,
            WizardLinks(source.latest, ControllerTool(controller),
                        get_profile=lambda: mapper.profile,
                        on_save=save_profile,   # (profile, path, client_id): write, switch
                        profile_dir=Path("calibration")),
            WizardWorkspace(default_markers_w(workspace.size_m),
                            T_robot_workspace_shown=workspace.T_robot_workspace))
    ...
    wizard.close()
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import cv2
import numpy as np
import viser

from app.geometry.board import Board
from app.geometry.camera import CameraCalibrationConfig
from app.geometry.master import WorkspaceMaster
from app.sources import ScriptedFrame
from app.ui.wizard.camera import CameraStep
from app.ui.wizard.demo import DemoBoardSwitches
from app.ui.wizard.jog import JogControls
from app.ui.wizard.plane import PlaneStep
from app.ui.wizard.robot import RobotStep
from app.ui.wizard.save import SaveStep
from app.ui.wizard.state import WizardDraft, WizardLinks, WizardWorkspace, frame_image
from app.worker import Worker

STEP_TITLES = (CameraStep.title, PlaneStep.title, RobotStep.title, SaveStep.title)


@dataclass(frozen=True)
class WizardConfig:
    """Settings of the wizard.

    rate_hz: live-view refreshes per second in [Hz] (each one may run a board detection).
    max_view_width_px: the live image is downscaled to this width in [px] for the page.
    folder_label: label of the wizard's GUI folder.
    profile_name: default name of the profile to save.
    camera: thresholds of the camera calibration (``min_views`` …).
    board: the board selected at start (None: the default).
    master: the printed workspace master step 2 can use instead of the board (None: the
        paper's 13 markers).
    """

    rate_hz: float = 4.0
    max_view_width_px: int = 640
    folder_label: str = "Calibration wizard"
    profile_name: str = "my_setup"
    camera: CameraCalibrationConfig = CameraCalibrationConfig()
    board: Board | None = None
    master: WorkspaceMaster | None = None


@dataclass
class WizardGui:
    """GUI handles of the wizard frame around the steps."""

    folder: viser.GuiFolderHandle
    steps: viser.GuiButtonGroupHandle
    live: viser.GuiImageHandle


def _hand_from_frame(item) -> np.ndarray | None:
    """Keypoints (21, 2) [px] of the first hand a frame carries (the demo's), else None."""
    hands = item.hands if isinstance(item, ScriptedFrame) else ()
    if hands:
        return np.asarray(hands[0].keypoints_px, dtype=np.float64)
    return None


class CalibrationWizard:
    """The wizard, mounted in ``server``'s GUI (inside the caller's current GUI container).

    links: how it reaches the app (the frames, the tool, the active profile, what to do on
        save: :class:`~app.ui.wizard.state.WizardLinks`).
    workspace: W's markers, where they are drawn and W's size
        (:class:`~app.ui.wizard.state.WizardWorkspace`).
    config: its settings (the live view's rate, the board, …).
    """

    def __init__(self, server: viser.ViserServer, links: WizardLinks,
                 workspace: WizardWorkspace, config: WizardConfig | None = None) -> None:
        self.config = config = config or WizardConfig()
        self._server = server
        self._get_frame = links.get_frame
        self._get_profile = links.get_profile
        self._get_hand_px = links.get_hand_px
        self._on_step = links.on_step
        self._someone_calibrates = links.someone_calibrates
        self.draft = WizardDraft()
        # Every scene node of the wizard hangs below this frame (identity: R), so that
        # close() takes them all away.
        self._scene_frame = server.scene.add_frame(workspace.scene_root, show_axes=False)
        gui = server.gui
        folder = gui.add_folder(config.folder_label)
        tool, shown = links.tool, workspace.T_robot_workspace_shown
        with folder:
            steps = gui.add_button_group("Step", STEP_TITLES)
            live = gui.add_image(np.zeros((48, 64, 3), np.uint8), label="Live view",
                                 format="jpeg", jpeg_quality=80)
            self.camera = CameraStep(server, self.draft, links.get_frame, config=config.camera,
                                     board=config.board)
            self.plane = PlaneStep(server, self.draft, links.get_frame, self._camera_for_plane,
                                   master=config.master, reference_plane=self._last_plane)
            self.robot = RobotStep(server, self.draft, tool, workspace.markers_w,
                                   T_robot_workspace_shown=shown,
                                   scene_root=workspace.scene_root)
            self.jog = None
            if tool is not None and tool.can_move and shown is not None:
                self.jog = JogControls(server, self.robot, shown)
            self.save = SaveStep(server, self.draft, links, workspace,
                                 default_name=config.profile_name)
            demo_board = links.demo_board
            self.demo = None if demo_board is None else DemoBoardSwitches(
                server, demo_board, self.camera, self.plane, lambda: self.draft.board)
        self.gui = WizardGui(folder, steps, live)
        self._steps: tuple[CameraStep | PlaneStep | RobotStep | SaveStep, ...] = (
            self.camera, self.plane, self.robot, self.save)
        self.step = 0
        self._lock = threading.Lock()
        self._live = Worker("calibration-wizard", self.refresh, period_s=1.0 / config.rate_hz,
                            on_error=self._live_failed)
        steps.on_click(lambda event: self.show_step(STEP_TITLES.index(event.target.value)))
        self.show_step(0)
        self._live.start()

    def _last_plane(self):
        """The last table plane: this session's, else the active profile's, else None."""
        if self.draft.plane is not None:
            return self.draft.plane
        active = self._get_profile()
        return None if active is None else active.plane

    def _camera_for_plane(self):
        if self.draft.camera is not None:
            return self.draft.camera, "step 1"
        active = self._get_profile()
        if active is not None:
            return active.camera, "the active profile"
        return None, ""

    def show_step(self, index: int) -> None:
        """Open step ``index`` (0 Camera … 3 Save); the others fold away."""
        self.step = int(index)
        for i, step in enumerate(self._steps):
            step.gui.folder.visible = i == self.step
        self.robot.set_visible(self.step == 2)
        self.gui.live.visible = self.step in (0, 1, 3)
        self._steps[self.step].on_enter()
        if self.demo is not None:
            self.demo.enter(self.step)
        if self._on_step is not None:
            self._on_step(self.step)
        self.refresh()

    def refresh(self) -> None:
        """One live-view update: the newest frame with the open step's drawing (steps 1
        and 2 search it for the board only while someone calibrates: see
        :class:`~app.ui.wizard.state.WizardLinks`)."""
        if not self._server.get_clients() or self.step == 2:
            return                                  # nobody looks; the robot step has none
        with self._lock:
            item = self._get_frame()
            image = frame_image(item)
            if image is None:
                return
            image = image.copy()
            searched = self._someone_calibrates is None or self._someone_calibrates()
            if self.step == 0 and searched:
                image = self.camera.live_view(image)
            elif self.step == 1 and searched:
                image = self.plane.live_view(image)
            elif self.step == 3:
                hand = self._get_hand_px() if self._get_hand_px else _hand_from_frame(item)
                self.save.draw_hand(hand)
            width = self.config.max_view_width_px
            if image.shape[1] > width:
                scale = width / image.shape[1]
                image = cv2.resize(image, (width, int(round(image.shape[0] * scale))),
                                   interpolation=cv2.INTER_AREA)
            self.gui.live.image = image[:, :, ::-1]

    def _live_failed(self, exc: Exception) -> None:
        """A live-view glitch: the open step says so, and the view goes on."""
        self._steps[self.step].message.error(f"live view failed: {exc}")

    def close(self) -> None:
        """Stop the live view and remove the wizard's GUI and scene nodes."""
        self._live.stop(timeout_s=2.0)
        self.gui.folder.remove()
        self._scene_frame.remove()
