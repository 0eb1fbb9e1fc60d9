"""Wizard step 1, Camera: choose the board, capture views, compute the intrinsics.

The live image shows the corners found in the newest frame; each captured view adds its
corners to a coverage map of the image. Compute runs :func:`app.geometry.calibrate_camera`
on the captured views and shows the RMS and each view's error; a bad view can be dropped
and the fit redone. The rules (size, board found, no duplicate view) are the headless
session's (:class:`app.geometry.calibration_session.CalibrationSession`, the draft).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np
import viser

from app.errors import CalibrationError, ConfigError, HandsFreeError
from app.geometry.board import ARUCO_DICTIONARIES, Board, BoardDetection
from app.geometry.calibration_session import DEFAULT_BOARD, CapturedView
from app.geometry.camera import CameraCalibrationConfig, Coverage
from app.security.page_text import md_text
from app.ui.wizard.draw import coverage_image, draw_corners, points_coverage_overlay
from app.ui.wizard.state import FrameGetter, StepMessage, WizardDraft, frame_image

LIVE_CPU_SHARE = 0.1
"""Largest share of one CPU core the live corner detection may use."""

@dataclass
class CameraStepGui:
    """GUI handles of the Camera step."""

    folder: viser.GuiFolderHandle
    kind: viser.GuiDropdownHandle
    cols: viser.GuiNumberHandle
    rows: viser.GuiNumberHandle
    square_mm: viser.GuiNumberHandle
    marker_mm: viser.GuiNumberHandle
    dictionary: viser.GuiDropdownHandle
    capture: viser.GuiButtonHandle
    compute: viser.GuiButtonHandle
    drop_index: viser.GuiNumberHandle
    drop: viser.GuiButtonHandle
    clear: viser.GuiButtonHandle
    counter: viser.GuiMarkdownHandle
    coverage: viser.GuiImageHandle
    result: viser.GuiMarkdownHandle


class CameraStep:
    """Step 1. ``draft.board`` and ``draft.camera`` are its outputs.

    config: thresholds of :func:`calibrate_camera` (``min_views`` is what the counter asks
        for).
    """

    title = "1 Camera"

    def __init__(self, server: viser.ViserServer, draft: WizardDraft, get_frame: FrameGetter,
                 *, config: CameraCalibrationConfig | None = None,
                 board: Board | None = None) -> None:
        self._server = server
        self._draft = draft
        self._get_frame = get_frame
        self.config = config or CameraCalibrationConfig()
        # viser runs GUI callbacks concurrently; each action runs alone and reads the GUI
        # values when it starts, so the last one to run sees the newest settings.
        self._lock = threading.RLock()
        self._next_view = 1
        self._live_detection: BoardDetection | None = None
        self._live_board: Board | None = None
        self._next_detect_s = 0.0
        board = board or DEFAULT_BOARD
        draft.board = board
        gui = server.gui
        folder = gui.add_folder("Step 1: camera intrinsics", visible=False)
        with folder:
            gui.add_markdown("Hold the board in front of the camera, fully in view. Capture "
                             f"at least {self.config.min_views} views (10–20 is better) at "
                             "different places and tilts, covering the whole image; then "
                             "press **Compute camera**.")
            kind = gui.add_dropdown("Board", ("chessboard", "charuco"), initial_value=board.kind)
            cols = gui.add_number("Columns", board.cols, min=2, max=40, step=1)
            rows = gui.add_number("Rows", board.rows, min=2, max=40, step=1)
            square = gui.add_number("Square [mm]", round(board.square_m * 1e3, 3), min=1.0,
                                    max=500.0, step=0.5)
            marker = gui.add_number("Marker [mm]", round((board.marker_m or 0.75 * board.square_m)
                                                         * 1e3, 3), min=1.0, max=500.0, step=0.5)
            dictionary = gui.add_dropdown("Dictionary", ARUCO_DICTIONARIES,
                                          initial_value=board.dictionary or "DICT_5X5_100")
            capture = gui.add_button("Capture view")
            counter = gui.add_markdown(" ")
            coverage = gui.add_image(np.zeros((60, 80, 3), np.uint8), label="Coverage")
            compute = gui.add_button("Compute camera")
            drop_index = gui.add_number("View to drop", 1, min=1, max=999, step=1)
            drop = gui.add_button("Drop view")
            clear = gui.add_button("Clear views")
            self.message = StepMessage(server)
            result = gui.add_markdown(" ")
        self.gui = CameraStepGui(folder, kind, cols, rows, square, marker, dictionary, capture,
                                 compute, drop_index, drop, clear, counter, coverage, result)
        for handle in (kind, cols, rows, square, marker, dictionary):
            handle.on_update(lambda _e: self._locked(self._board_changed))
        marker.visible = dictionary.visible = board.kind == "charuco"
        capture.on_click(lambda _e: self._locked(self.capture))
        compute.on_click(lambda _e: self._locked(self.compute))
        drop.on_click(lambda _e: self._locked(lambda: self.drop(int(self.gui.drop_index.value))))
        clear.on_click(lambda _e: self._locked(self.clear))
        self._update_counter()

    @property
    def views(self) -> list[CapturedView]:
        """The captured views (the draft's)."""
        return self._draft.views

    def on_enter(self) -> None:
        """Nothing to prepare: the live view shows the corners."""

    def _locked(self, action):
        with self._lock:
            return action()

    # --- board -------------------------------------------------------------------------

    def _board_from_gui(self) -> Board:
        g = self.gui
        if g.kind.value == "chessboard":
            return Board.chessboard(int(g.cols.value), int(g.rows.value), g.square_mm.value / 1e3)
        return Board.charuco(int(g.cols.value), int(g.rows.value), g.square_mm.value / 1e3,
                             g.marker_mm.value / 1e3, g.dictionary.value)

    def _board_changed(self) -> None:
        is_charuco = self.gui.kind.value == "charuco"
        # Only send what changed: a prop update re-renders the inputs and could swallow
        # an edit the user is typing into a neighbour.
        for handle in (self.gui.marker_mm, self.gui.dictionary):
            if handle.visible != is_charuco:
                handle.visible = is_charuco
        try:
            board = self._board_from_gui()
        except ConfigError as exc:
            self.message.error(f"{exc}. Correct the board settings to match the printed board.")
            return
        if board == self._draft.board:
            return
        self._draft.board = board
        dropped = len(self.views)
        self._draft.clear_views()
        self._update_counter()
        self.message.info(f"Board set to {board.spec}"
                          + (f"; the {dropped} views of the previous board were cleared."
                             if dropped else "."))

    # --- actions -----------------------------------------------------------------------

    def capture(self) -> CapturedView | None:
        """Capture the newest frame as a view if the board is found in it."""
        image = frame_image(self._get_frame())
        if image is None:
            self.message.error("no camera frame yet. Check that the source is running.")
            return None
        try:
            view = self._draft.add_view(f"view {self._next_view}", image)
        except CalibrationError as exc:
            self.message.error(f"{exc}; then press Capture view again.")
            return None
        self._next_view += 1
        self._update_counter()
        self.message.info(f"Captured {view.name} ({len(view.detection.ids)} corners).")
        return view

    def compute(self):
        """Calibrate from the captured views; the result goes to ``draft.camera``."""
        try:
            camera = self._draft.calibrate(self.config)
        except CalibrationError as exc:
            self.message.error(f"{exc}. Capture more sharp views of the whole board, then "
                               "press Compute again.")
            return None
        except HandsFreeError as exc:
            self.message.error(f"{exc}.")
            return None
        self._show_result(camera)
        self.message.ok(f"RMS {camera.rms:.3f} px over {len(camera.view_names)} views. Drop a "
                        "view with a large error if you like, or go on to step 2.")
        return camera

    def drop(self, number: int) -> None:
        """Remove "view ``number``" and redo the fit when one was computed."""
        name = f"view {number}"
        try:
            self._draft.drop_view(name)
        except CalibrationError as exc:
            self.message.error(f"{exc}.")
            return
        self._update_counter()
        if self._draft.camera is not None:
            self.compute()
            if self._draft.camera is not None and self.message.level != "error":
                self.message.ok(f"dropped {name}; RMS now {self._draft.camera.rms:.3f} px over "
                                f"{len(self._draft.camera.view_names)} views.")
        else:
            self.message.info(f"Dropped {name}.")

    def clear(self) -> None:
        """Forget every captured view (the computed camera stays until recomputed)."""
        self._draft.clear_views()
        self._update_counter()
        self.message.info("Views cleared.")

    # --- display -----------------------------------------------------------------------

    def coverage(self) -> Coverage | None:
        """Image cells holding corners of the captured views (None before the first view)."""
        return self._draft.coverage(self.config.coverage_grid)

    def _update_counter(self) -> None:
        n = len(self.views)
        need = self.config.min_views
        cov = self.coverage()
        covered = f"; coverage {cov.fraction * 100:.0f} % of the image" if cov else ""
        self.gui.counter.content = (f"**Views: {n}** (at least {need} needed){covered}")
        grid = self.config.coverage_grid
        cells = cov.cells if cov is not None else np.zeros((grid[1], grid[0]), bool)
        self.gui.coverage.image = coverage_image(cells)

    def _show_result(self, camera) -> None:
        lines = [f"**RMS {camera.rms:.3f} px**, fx {camera.fx:.1f}, fy {camera.fy:.1f}, "
                 f"cx {camera.cx:.1f}, cy {camera.cy:.1f} px", "",
                 "| view | error [px] |", "|---|---|"]
        lines += [f"| {md_text(n)} | {e:.3f} |" for n, e in zip(camera.view_names, camera.per_view)]
        lines += [f"| {md_text(r.name)} | rejected: {md_text(r.reason)} |" for r in camera.rejected]
        self.gui.result.content = "\n".join(lines)

    def live_view(self, image: np.ndarray) -> np.ndarray:
        """The live image with the corners found in it and those of the captured views.

        Detection runs at most ``LIVE_CPU_SHARE`` of the time: after a search that took
        t [s] the next one waits t / LIVE_CPU_SHARE (a chessboard search that finds
        nothing is slow); frames in between show the latest result.
        """
        now = time.monotonic()
        if now >= self._next_detect_s or self._live_board != self._draft.board:
            self._live_board = self._draft.board
            self._live_detection = self._draft.board.detect(image)
            spent = time.monotonic() - now
            self._next_detect_s = now + spent / LIVE_CPU_SHARE
        detection = self._live_detection
        points_coverage_overlay(image, [v.detection.image_px for v in self.views
                                        if v.image_bgr.shape == image.shape])
        draw_corners(image, None if detection is None else detection.image_px,
                     found=detection is not None)
        return image
