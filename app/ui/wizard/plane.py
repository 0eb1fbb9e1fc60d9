"""Wizard step 2, User workspace H: the board (or the printed master) on the table is H.

Detect finds the board in the newest frame and fits the plane pose
(:meth:`app.geometry.WorkspacePlane.from_board`, or ``from_master`` for the workspace
master) with the step-1 camera (or the active profile's). From then on the live image
shows H's origin, axes and a metric grid projected back through the fit, so the user sees
whether it sits on the table, and the step reports the error the fit predicts for a point.

H's axes with the board: origin at its first inner corner, x along its columns. The board
frame itself has z *into* the table, so seen from above its y runs the other way round
than in a z-up table frame (the master's, the demo rig's, ``calibration/default.yaml``'s);
an H → W similarity cannot undo that mirror. By default (*Standard axes: z up from the
table*) y is therefore taken against the board's rows (``from_board(z_up=True)``).
A plain chessboard reads from either end; H keeps the last table plane's axes
(``from_board(near=...)``) unless *I moved the camera* is ticked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser

from app.errors import CalibrationError, InvalidInputError
from app.geometry.calibration_session import TiltedPlaneError
from app.geometry.master import WorkspaceMaster
from app.geometry.plane import WorkspacePlane
from app.ui.wizard.draw import OK_BGR, banner, draw_plane_grid
from app.ui.wizard.state import FrameGetter, StepMessage, WizardDraft, frame_image, mm

GRID_STEP_M = 0.05
"""Spacing of the metric grid drawn on the table, [m]."""

TARGETS = ("calibration board", "workspace master")
"""What lies on the table to define H."""


@dataclass
class PlaneStepGui:
    """GUI handles of the plane step."""

    folder: viser.GuiFolderHandle
    camera_note: viser.GuiMarkdownHandle
    target: viser.GuiDropdownHandle
    z_up: viser.GuiCheckboxHandle
    detect: viser.GuiButtonHandle
    pixel_noise: viser.GuiNumberHandle
    result: viser.GuiMarkdownHandle


class PlaneStep:
    """Step 2. ``draft.plane`` is its output.

    camera_source: returns the camera to use and where it comes from ("step 1" or
        "active profile"), or (None, "") when there is none yet.
    master: the printed workspace master (the paper's 13 markers by default).
    reference_plane: returns the last table plane (this session's or the active
        profile's), or None; a new fit tilted more than
        :data:`~app.geometry.calibration_session.MAX_TILT_DEG` from it is refused while
        *I moved the camera* is not ticked.
    """

    title = "2 Plane H"

    def __init__(self, server: viser.ViserServer, draft: WizardDraft, get_frame: FrameGetter,
                 camera_source, master: WorkspaceMaster | None = None,
                 reference_plane=None) -> None:
        self._reference_plane = reference_plane or (lambda: None)
        self._master = master or WorkspaceMaster.paper()
        self._draft = draft
        self._get_frame = get_frame
        self._camera_source = camera_source
        gui = server.gui
        folder = gui.add_folder("Step 2: user workspace H (the table)", visible=False)
        with folder:
            gui.add_markdown("Lay the board (or the printed master) flat on the table where "
                             "H's origin should be (the board's first corner, or the master's "
                             "P0, is the origin; x along the board's columns), fully in view; "
                             "then press **Detect board on table**.")
            camera_note = gui.add_markdown(" ")
            target = gui.add_dropdown("On the table", TARGETS, initial_value=TARGETS[0])
            z_up = gui.add_checkbox(
                "Standard axes: z up from the table", True,
                hint="The table frame H points its z axis up, out of the table, as the "
                     "printed master and the default profile do (its y then runs against "
                     "the board's rows). Untick only for a profile made the other way.")
            self.camera_moved = gui.add_checkbox(
                "I moved the camera", False,
                hint="Tick after moving or turning the camera since the last table plane: "
                     "the board may then lie at any angle to the plane found before")
            detect = gui.add_button("Detect board on table")
            pixel_noise = gui.add_number("Pixel noise [px]", 0.5, min=0.0, max=10.0, step=0.1)
            self.message = StepMessage(server)
            result = gui.add_markdown(" ")
        self.gui = PlaneStepGui(folder, camera_note, target, z_up, detect, pixel_noise, result)
        def on_detect(_e: object) -> None:
            self.detect()

        detect.on_click(on_detect)
        target.on_update(lambda _e: setattr(self.gui.z_up, "visible",
                                            self.gui.target.value == TARGETS[0]))
        pixel_noise.on_update(lambda _e: self._show_result())

    def on_enter(self) -> None:
        """Say which camera the plane will be fitted with."""
        camera, origin = self._camera_source()
        if camera is None:
            self.gui.camera_note.content = "No camera calibration yet: do step 1 first."
        else:
            self.gui.camera_note.content = (f"Camera from {origin}: fx {camera.fx:.1f} px, "
                                            f"{camera.image_size[0]}×{camera.image_size[1]} px.")

    def detect(self) -> WorkspacePlane | None:
        """Fit H to the board in the newest frame; the result goes to ``draft.plane``."""
        camera, _ = self._camera_source()
        if camera is None:
            self.message.error("there is no camera calibration. Do step 1 (Camera) first.")
            return None
        image = frame_image(self._get_frame())
        if image is None:
            self.message.error("no camera frame yet. Check that the source is running.")
            return None
        try:
            if self.gui.target.value == TARGETS[1]:
                plane = WorkspacePlane.from_master(camera, image, self._master)
            else:
                plane = WorkspacePlane.from_board(camera, image, self._draft.board,
                                                  z_up=bool(self.gui.z_up.value),
                                                  near=self._near_plane())
        except CalibrationError as exc:
            what = ("the master" if self.gui.target.value == TARGETS[1]
                    else f"the board ({self._draft.board.spec})")
            self.message.error(f"{exc}. Lay {what} flat on the table, entirely inside the "
                               "image and not covered by a hand, then press Detect again.")
            return None
        except InvalidInputError as exc:
            self.message.error(f"{exc}. Redo step 1 (Camera) at this resolution.")
            return None
        try:
            self._draft.accept_plane(plane, reference=self._reference_plane(),
                                     camera_moved=bool(self.camera_moved.value))
        except TiltedPlaneError as exc:
            self.message.error(f"{exc} (press Detect again); if the camera itself moved, "
                               "tick 'I moved the camera'.")
            return None
        self._show_result()
        height = abs(plane.camera_center_h[2])
        self.message.ok(f"plane fitted to {plane.num_points} corners, RMS "
                        f"{plane.rms_px:.2f} px; the camera is {height:.3f} m from the table. "
                        "Check that the grid lies on the table, then go on to step 3.")
        return plane

    def _near_plane(self) -> WorkspacePlane | None:
        """The table plane whose axes a chessboard's H keeps (it reads either way round),
        unless the camera moved."""
        return None if self.camera_moved.value else self._reference_plane()

    def _axes(self) -> np.ndarray:
        """(2,) signs that turn board (x, y) into H (x, y)."""
        return np.array([1.0, -1.0 if self.gui.z_up.value else 1.0])

    def predicted_error_m(self, uv_px: np.ndarray) -> np.ndarray:
        """(N,) predicted RMS error in [m] of the table point seen at pixels (N, 2) [px]."""
        plane = self._draft.plane
        if plane is None:
            raise CalibrationError("there is no table plane yet; press Detect board on table")
        cov = plane.point_covariance(uv_px, float(self.gui.pixel_noise.value))
        return np.sqrt(np.trace(cov, axis1=1, axis2=2))

    def _show_result(self) -> None:
        plane = self._draft.plane
        if plane is None:
            return
        w, h = plane.camera.image_size
        probes = np.array([[w / 2, h / 2], [0.1 * w, 0.1 * h], [0.9 * w, 0.1 * h],
                           [0.9 * w, 0.9 * h], [0.1 * w, 0.9 * h]])
        err = self.predicted_error_m(probes)
        on_table = np.isfinite(err)
        worst = float(np.nanmax(err)) if on_table.any() else float("nan")
        sigma = float(self.gui.pixel_noise.value)
        self.gui.result.content = (
            f"**Predicted error of a point** (pose uncertainty plus {sigma:.1f} px noise on "
            f"the point): {mm(err[0], 2)} mm at the image centre, up to {mm(worst, 2)} mm "
            "near the image corners.")

    def live_view(self, image: np.ndarray) -> np.ndarray:
        """The live image with H's origin, axes and metric grid drawn through the fit."""
        plane = self._draft.plane
        size = (image.shape[1], image.shape[0])
        if plane is None or plane.camera.image_size != size:
            banner(image, "press Detect board on table", OK_BGR)
            return image
        if self.gui.target.value == TARGETS[1]:
            x0, y0, x1, y1 = self._master.extent_m()
            lo, hi = np.array([x0, y0]), np.array([x1, y1])
            axis_m = 2 * self._master.marker_m
        else:
            board = self._draft.board
            bw, bh = board.size_m
            sq = board.square_m
            corners = np.array([[-sq, -sq], [bw - sq, bh - sq]]) * self._axes()
            lo, hi = corners.min(axis=0), corners.max(axis=0)
            axis_m = 2 * sq
        lo, hi = lo - GRID_STEP_M, hi + GRID_STEP_M
        extent = (lo[0], lo[1], hi[0], hi[1])
        draw_plane_grid(image, plane.plane_to_pixel, extent, GRID_STEP_M, axis_m=axis_m)
        banner(image, f"H grid {GRID_STEP_M * 100:.0f} cm", OK_BGR)
        return image
