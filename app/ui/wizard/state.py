"""What the calibration wizard has found so far, and how a step talks to the user.

The draft holds the results of the steps done in this session; nothing in it is written to
disk or used by the pipeline until the Save step. A step not redone falls back to the
active profile's part, so one step can be redone on its own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from app.geometry.calibration_session import CalibrationSession
from app.geometry.profile import CalibrationProfile
from app.security.page_text import md_text
from app.types import Frame

if TYPE_CHECKING:
    from app.robot.tool_links import ToolLink
    from app.ui.wizard.demo_board import DemoBoard

_MAX_CHARS = 2000
"""Longest step message shown [characters] (they quote errors, which may be long)."""

FrameGetter = Callable[[], "np.ndarray | Frame | None"]
"""Returns the newest camera image: (H, W, 3) uint8 BGR, a :class:`Frame`, or None."""


def frame_image(item: np.ndarray | Frame | None) -> np.ndarray | None:
    """The BGR image of what a :data:`FrameGetter` returned (None when there is none)."""
    if item is None:
        return None
    image = item.image_bgr if isinstance(item, Frame) else item
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        return None
    return image


@dataclass(frozen=True)
class WizardLinks:
    """How the wizard reaches the app.

    get_frame: returns the newest camera image (BGR array or :class:`app.types.Frame`).
    tool: the robot's tool (:class:`~app.robot.tool_links.ControllerTool` for the app's
        simulated arm, :class:`~app.sim.tool.SimTool` for a stand-alone one,
        :class:`~app.robot.tool_links.JointStateTool` for a real arm jogged by hand), or
        None when no robot is connected.
    get_profile: returns the profile the pipeline uses now (None when it has none).
    on_save: ``on_save(profile, path, client_id)`` writes the profile to ``path`` and
        switches the running pipeline to it, for viewer ``client_id`` who pressed Save
        (None: not a viewer's press); raises :class:`app.errors.HandsFreeError` when it
        refuses or fails (in the app: a ``SaveCalibration`` through
        ``TeleopSession.apply``). None: the wizard writes the file and switches nothing.
    profile_dir: folder profiles are saved to (``<name>.yaml``).
    get_hand_px: returns the operator's hand keypoints (21, 2) [px] for the live H → W
        preview; None: taken from frames that carry hands (the demo's).
    on_preview: called with the draft profile whenever K_s / rotation / offset change.
    on_step: called with the step index (0 Camera … 3 Save) whenever a step opens.
    demo_board: on the demo source, what draws a board into its image: steps 1 and 2 then
        show switches that hold one up to the camera / lay one on the table.
    someone_calibrates: returns whether a viewer holds control, the one who may calibrate;
        while it returns False (the wizard veiled for everyone), the live view shows the
        camera without searching it for the board. None: always searched.
    """

    get_frame: FrameGetter
    tool: ToolLink | None
    get_profile: Callable[[], CalibrationProfile | None]
    on_save: Callable[[CalibrationProfile, Path, int | None], None] | None
    profile_dir: Path
    get_hand_px: Callable[[], np.ndarray | None] | None = None
    on_preview: Callable[[CalibrationProfile], None] | None = None
    on_step: Callable[[int], None] | None = None
    demo_board: DemoBoard | None = None
    someone_calibrates: Callable[[], bool] | None = None


@dataclass(frozen=True, eq=False)
class WizardWorkspace:
    """The robot workspace W as the wizard draws and uses it.

    markers_w: (M, 2) markers of W in [m] (step 3 brings the tool to each).
    T_robot_workspace_shown: (4, 4) where W's markers are drawn in the scene, or None.
    size_m: W's width and height [m], or None (then W's centre is the markers' middle).
    scene_root: scene node whose frame is the robot frame R.
    """

    markers_w: np.ndarray
    T_robot_workspace_shown: np.ndarray | None = None
    size_m: tuple[float, float] | None = None
    scene_root: str = "/calibration"

    def centre_w(self) -> np.ndarray:
        """(2,) W's centre [m]."""
        if self.size_m is not None:
            return np.asarray(self.size_m, float) / 2
        markers = np.asarray(self.markers_w, float)
        return (np.min(markers, axis=0) + np.max(markers, axis=0)) / 2


WizardDraft = CalibrationSession
"""What this wizard session has found (in memory only): the headless
:class:`~app.geometry.calibration_session.CalibrationSession`, whose rules (duplicate views,
tilted planes, assembling the profile) the steps apply."""


class StepMessage:
    """A markdown line at the top of a step that says what happened and what to do next.

    ``error`` texts start with "Problem:" so a user (and a test) can tell them apart. A
    problem after a success keeps that success in view (a failed retry never hides a good
    fit, which the step keeps).
    """

    TOP_ORDER = -10.0
    """GUI order below every default order: the line sorts first in its step's folder."""

    def __init__(self, server, initial: str = "") -> None:
        self._handle = server.gui.add_markdown(initial or " ", order=self.TOP_ORDER)
        self.text = initial
        self.level = "info"
        self._last_ok = ""

    def _set(self, level: str, text: str) -> None:
        self.level, self.text = level, text
        shown = md_text(text, _MAX_CHARS)
        if level == "error" and self._last_ok:
            kept = md_text(self._last_ok, _MAX_CHARS)
            shown = f"{shown}\n\nThe last good result is kept: {kept}"
        elif level == "ok":
            self._last_ok = text
        self._handle.content = shown

    def info(self, text: str) -> None:
        """A neutral instruction."""
        self._set("info", text)

    def ok(self, text: str) -> None:
        """A success, with the figures that show how good it is."""
        self._set("ok", f"Done: {text}")

    def error(self, text: str) -> None:
        """A failure: what went wrong and what to do about it."""
        self._set("error", f"Problem: {text}")


def mm(values: np.ndarray | float, digits: int = 1) -> str:
    """Metres → a millimetre string: 0.0123 → "12.3", (2,) → "(12.3, 4.5)"."""
    arr = np.atleast_1d(np.asarray(values, dtype=float)) * 1e3
    parts = [f"{v:.{digits}f}" for v in arr]
    return parts[0] if np.ndim(values) == 0 else "(" + ", ".join(parts) + ")"
