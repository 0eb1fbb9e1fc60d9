"""The calibration wizard: four steps in the app's page, one at a time, each redoable.

1 Camera (intrinsics from captured board views), 2 Plane H (the board on the table),
3 Robot W → R (the tool brought to each marker of W), 4 Save (tune H → W, name, write,
switch). The wizard is a self-contained component: the app passes in how to get the newest
frame, the robot's tool, the active profile and what to do on save, and mounts it in its
GUI; tests do the same with their own frame callable.

Use::

    with tab:                          # any viser GUI container
        wizard = CalibrationWizard(server, source.latest, tool=ControllerTool(controller),
                                   get_profile=lambda: mapper.profile,
                                   on_save=switch_profile,   # e.g. mapper.profile = p
                                   profile_dir=Path("calibration"),
                                   markers_w=default_markers_w(workspace.size_m),
                                   T_robot_workspace_shown=workspace.T_robot_workspace)
    ...
    wizard.close()
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import viser

from app.geometry.board import Board
from app.geometry.camera import CameraCalibrationConfig
from app.geometry.master import WorkspaceMaster
from app.geometry.profile import CalibrationProfile
from app.robot.tool_links import ToolLink
from app.ui.wizard.camera import CameraStep
from app.ui.wizard.demo import DemoBoardSwitches
from app.ui.wizard.demo_board import DemoBoard
from app.ui.wizard.jog import JogControls
from app.ui.wizard.plane import PlaneStep
from app.ui.wizard.robot import RobotStep
from app.ui.wizard.save import SaveStep
from app.ui.wizard.state import FrameGetter, WizardDraft, frame_image

STEP_TITLES = (CameraStep.title, PlaneStep.title, RobotStep.title, SaveStep.title)


@dataclass(frozen=True)
class WizardConfig:
    """Settings of the wizard.

    rate_hz: live-view refreshes per second in [Hz] (each one may run a board detection).
    max_view_width_px: the live image is downscaled to this width in [px] for the page.
    folder_label: label of the wizard's GUI folder.
    profile_name: default name of the profile to save.
    camera: thresholds of the camera calibration (``min_views`` …).
    """

    rate_hz: float = 4.0
    max_view_width_px: int = 640
    folder_label: str = "Calibration wizard"
    profile_name: str = "my_setup"
    camera: CameraCalibrationConfig = CameraCalibrationConfig()


@dataclass
class WizardGui:
    """GUI handles of the wizard frame around the steps."""

    folder: viser.GuiFolderHandle
    steps: viser.GuiButtonGroupHandle
    live: viser.GuiImageHandle


def _hand_from_frame(item) -> np.ndarray | None:
    """Keypoints (21, 2) [px] of the first hand a frame carries (the demo's), else None."""
    hands = getattr(item, "hands", None)
    if hands:
        return np.asarray(hands[0].keypoints_px, dtype=np.float64)
    return None


class CalibrationWizard:
    """The wizard, mounted in ``server``'s GUI (inside the caller's current GUI container).

    get_frame: returns the newest camera image (BGR array or :class:`app.types.Frame`).
    tool: the robot's tool (:class:`~app.robot.tool_links.ControllerTool` for the app's
        simulated arm, :class:`~app.sim.tool.SimTool` for a stand-alone one,
        :class:`~app.robot.tool_links.JointStateTool` for a real arm jogged by hand), or
        None when no robot is connected.
    get_profile: returns the profile the pipeline uses now (None when it has none).
    on_save: called with the saved profile; must switch the running pipeline to it.
    profile_dir: folder profiles are saved to (``<name>.yaml``).
    markers_w: (M, 2) markers of the robot workspace W in [m].
    T_robot_workspace_shown: (4, 4) where W's markers are drawn in the scene (see
        :class:`~app.ui.wizard.robot.RobotStep`).
    get_hand_px: returns the operator's hand keypoints (21, 2) [px] for the live H → W
        preview; by default taken from frames that carry hands (the demo's).
    on_preview: called with the draft profile whenever K_s / rotation / offset change.
    on_step: called with the step index (0 Camera … 3 Save) whenever a step opens, e.g. to
        pause teleoperation while the Robot step (index 2) moves the arm.
    board: the board selected at start.
    master: the printed workspace master step 2 can use instead of the board (the
        paper's 13 markers by default).
    scene_root: scene node whose frame is the robot frame R.
    demo_board: on the demo source, what draws a board into its image: steps 1 and 2 then
        show switches that hold one up to the camera / lay one on the table.
    """

    def __init__(self, server: viser.ViserServer, get_frame: FrameGetter, *,
                 tool: ToolLink | None, get_profile: Callable[[], CalibrationProfile | None],
                 on_save: Callable[[CalibrationProfile], None] | None, profile_dir: Path,
                 markers_w: np.ndarray,
                 T_robot_workspace_shown: np.ndarray | None = None,
                 get_hand_px: Callable[[], np.ndarray | None] | None = None,
                 on_preview: Callable[[CalibrationProfile], None] | None = None,
                 on_step: Callable[[int], None] | None = None,
                 board: Board | None = None, master: WorkspaceMaster | None = None,
                 scene_root: str = "/calibration",
                 config: WizardConfig | None = None,
                 workspace_size_m: tuple[float, float] | None = None,
                 demo_board: DemoBoard | None = None) -> None:
        self.config = config or WizardConfig()
        self._server = server
        self._get_frame = get_frame
        self._get_profile = get_profile
        self._get_hand_px = get_hand_px
        self._on_step = on_step
        self.draft = WizardDraft()
        # Every scene node of the wizard hangs below this frame (identity: R), so that
        # close() takes them all away.
        self._scene_frame = server.scene.add_frame(scene_root, show_axes=False)
        gui = server.gui
        folder = gui.add_folder(self.config.folder_label)
        with folder:
            steps = gui.add_button_group("Step", STEP_TITLES)
            live = gui.add_image(np.zeros((48, 64, 3), np.uint8), label="Live view",
                                 format="jpeg", jpeg_quality=80)
            self.camera = CameraStep(server, self.draft, get_frame, config=self.config.camera,
                                     board=board)
            self.plane = PlaneStep(server, self.draft, get_frame, self._camera_for_plane,
                                   master=master, reference_plane=self._last_plane)
            self.robot = RobotStep(server, self.draft, tool, markers_w,
                                   T_robot_workspace_shown=T_robot_workspace_shown,
                                   scene_root=scene_root)
            self.jog = None
            if tool is not None and tool.can_move and T_robot_workspace_shown is not None:
                self.jog = JogControls(server, self.robot, T_robot_workspace_shown)
            self.save = SaveStep(server, self.draft, profile_dir, get_profile, on_save,
                                 on_preview, scene_root=scene_root,
                                 default_name=self.config.profile_name,
                                 centre_w=(np.min(markers_w, axis=0)
                                           + np.max(markers_w, axis=0)) / 2
                                 if workspace_size_m is None
                                 else np.asarray(workspace_size_m, float) / 2,
                                 workspace_size_m=workspace_size_m)
            self.demo = None if demo_board is None else DemoBoardSwitches(
                server, demo_board, self.camera, self.plane, lambda: self.draft.board)
        self.gui = WizardGui(folder, steps, live)
        self._steps: tuple[CameraStep | PlaneStep | RobotStep | SaveStep, ...] = (
            self.camera, self.plane, self.robot, self.save)
        self.step = 0
        self._lock = threading.Lock()
        steps.on_click(lambda event: self.show_step(STEP_TITLES.index(event.target.value)))
        self.show_step(0)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="calibration-wizard",
                                        daemon=True)
        self._thread.start()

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
        """One live-view update: the newest frame with the open step's drawing."""
        if not self._server.get_clients():
            return
        with self._lock:
            item = self._get_frame()
            image = frame_image(item)
            if image is None:
                return
            image = image.copy()
            if self.step == 0:
                image = self.camera.live_view(image)
            elif self.step == 1:
                image = self.plane.live_view(image)
            elif self.step == 3:
                hand = self._get_hand_px() if self._get_hand_px else _hand_from_frame(item)
                self.save.draw_hand(hand)
            else:
                return
            width = self.config.max_view_width_px
            if image.shape[1] > width:
                scale = width / image.shape[1]
                image = cv2.resize(image, (width, int(round(image.shape[0] * scale))),
                                   interpolation=cv2.INTER_AREA)
            self.gui.live.image = image[:, :, ::-1]

    def _run(self) -> None:
        period = 1.0 / self.config.rate_hz
        while not self._stop.wait(period):
            try:
                self.refresh()
            except Exception as exc:  # noqa: BLE001 - a live-view glitch must not kill the loop
                self._steps[self.step].message.error(f"live view failed: {exc}")

    def close(self) -> None:
        """Stop the live view and remove the wizard's GUI and scene nodes."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.gui.folder.remove()
        self._scene_frame.remove()
