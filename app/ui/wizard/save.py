"""Wizard step 4, Save: tune H → W live, name the profile, write it, switch to it.

The H → W map (the paper's scale K_s, a rotation and an offset) is edited here (an affine
map of the active profile is replaced by the similarity once edited); every change
redraws the operator's hand mapped through the draft chain into the scene, so the user
sees where the hand would drive the robot before committing. Save assembles the
profile from this session's steps (falling back to the active profile for a step not
redone) and hands it to ``on_save``, which writes it atomically with a ``.bak`` of the
previous file (:meth:`CalibrationProfile.save`) and switches the running pipeline to it
(in the app a ``SaveCalibration`` through ``TeleopSession.apply``: only the viewer in
control may); without ``on_save`` the step writes the file itself. Nothing is written
before Save.
"""

from __future__ import annotations

import re
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import viser

from app.errors import HandsFreeError, NotInControlError
from app.geometry.calibration_session import centred_offset
from app.geometry.mapper import HandMapper
from app.geometry.profile import CalibrationProfile
from app.geometry.workspace_map import WorkspaceMap
from app.types import HAND_CONNECTIONS
from app.ui.wizard.hand import HandHistory
from app.ui.wizard.state import StepMessage, WizardDraft, WizardLinks, WizardWorkspace

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
HAND_RGB = (200, 80, 220)
"""Colour of the hand drawn through the draft chain (distinct from the live AR hand)."""


def assemble_profile(draft: WizardDraft, active: CalibrationProfile | None,
                     name: str) -> CalibrationProfile:
    """The profile this session would save (:meth:`CalibrationSession.assemble`: the
    draft's parts, else the active profile's; the rules are geometry's)."""
    return draft.assemble(active, name)


@dataclass
class SaveStepGui:
    """GUI handles of the Save step."""

    folder: viser.GuiFolderHandle
    scale: viser.GuiNumberHandle
    rotation_deg: viser.GuiNumberHandle
    offset_mm: viser.GuiVector2Handle
    summary: viser.GuiMarkdownHandle
    centre: viser.GuiButtonHandle
    name: viser.GuiTextHandle
    save: viser.GuiButtonHandle


class SaveStep:
    """Step 4.

    links: the profile folder (written to as ``<name>.yaml``), the active profile,
        ``on_save`` (writes the profile and switches the running pipeline to it) and
        ``on_preview``
        (called with the draft profile after each H → W edit).
    workspace: W (``scene_root``: where the mapped hand is drawn; its centre: a table plane
        new in this session starts with the offset that centres the camera's view on W,
        and *Centre the hand in W* works; with its size, a red warning says when the
        previewed hand falls outside W).
    """

    title = "4 Save"

    def __init__(self, server: viser.ViserServer, draft: WizardDraft, links: WizardLinks,
                 workspace: WizardWorkspace, default_name: str = "my_setup") -> None:
        self._size_w = workspace.size_m
        self._centre_w: np.ndarray | None = workspace.centre_w().reshape(2)
        self._server = server
        self._draft = draft
        self.profile_dir = Path(links.profile_dir)
        self._get_active = links.get_profile
        self._on_save = links.on_save
        self._on_preview = links.on_preview
        self._hand_node = f"{workspace.scene_root}/mapped_hand"
        self.saved_path: Path | None = None
        self._hand_px: np.ndarray | None = None
        self.hands = HandHistory()
        """The previewed hand's recent centres (``app.ui.wizard.hand``)."""
        self._lock = threading.Lock()  # concurrent GUI callbacks: one edit or save at a time
        self._draw_lock = threading.Lock()
        self._hand_handle: viser.LineSegmentsHandle | None = None
        self.mapped_hand_R: np.ndarray | None = None
        """(21, 3) the last hand drawn, mapped into R [m] through the draft chain."""
        base = self._base_map()
        gui = server.gui
        folder = gui.add_folder("Step 4: save the profile", visible=False)
        with folder:
            gui.add_markdown("Move your hand over the part of the table you will work in for "
                             "a few seconds (or hold it over its middle), then press **Centre "
                             "the hand in W**. Adjust how the table maps onto the robot's "
                             "workspace if you like (the hand in the 3-D view follows), name "
                             "the profile and press **Save profile**. The app switches to it "
                             "at once.")
            scale = gui.add_number("K_s (W per H)", round(base.scale, 6), min=0.01, max=100.0,
                                   step=0.01)
            rotation = gui.add_number("H→W rotation [deg]",
                                      round(float(np.degrees(base.rotation_rad)), 4),
                                      min=-180.0, max=180.0, step=0.5)
            offset = gui.add_vector2("H→W offset [mm]",
                                     (round(base.offset_m[0] * 1e3, 3),
                                      round(base.offset_m[1] * 1e3, 3)), step=1.0)
            centre = gui.add_button("Centre the hand in W",
                                    hint="Sets the offset so the middle of where your "
                                         "fingertip went in the last 15 s (without a hand: "
                                         "the middle of the camera image) maps to W's centre",
                                    visible=self._centre_w is not None)
            self.outside = gui.add_html("", visible=False)
            summary = gui.add_markdown(" ")
            name = gui.add_text("Profile name", default_name)
            save = gui.add_button("Save profile")
            self.message = StepMessage(server)
        self.gui = SaveStepGui(folder, scale, rotation, offset, summary, centre, name, save)

        def centre_on_hand(_event) -> None:
            self.centre(use_hand=True)

        centre.on_click(centre_on_hand)
        for handle in (scale, rotation, offset):
            handle.on_update(lambda _e: self._map_changed())
        def on_save_click(event: viser.GuiEvent) -> None:
            self.save(event.client_id)

        save.on_click(on_save_click)

    def _base_map(self) -> WorkspaceMap:
        if self._draft.mapping is not None:
            return self._draft.mapping
        active = self._get_active()
        return active.workspace if active is not None else WorkspaceMap()

    def _map_changed(self) -> None:
        with self._lock:
            self._apply_map()

    def _apply_map(self) -> None:
        try:
            self._draft.mapping = self._base_map().replace(
                scale=float(self.gui.scale.value),
                rotation_rad=float(np.radians(self.gui.rotation_deg.value)),
                offset_m=tuple(float(v) / 1e3 for v in self.gui.offset_mm.value),
                affine=None)
        except HandsFreeError as exc:
            self.message.error(str(exc))
            return
        self._redraw_hand()
        if self._on_preview is not None:
            try:
                self._on_preview(assemble_profile(self._draft, self._get_active(), "preview"))
            except HandsFreeError:
                pass

    def centre(self, use_hand: bool) -> tuple[float, float] | None:
        """Set the offset so that where the fingertip went (``use_hand`` and a hand seen in
        the last :data:`~app.ui.wizard.hand.WINDOW_S`: the middle of its range there, so a
        hand held still is centred where it is and a hand that works over an area is
        centred on that area) or, else, the image centre maps to W's centre; returns the
        offset [m], None when it cannot."""
        if self._centre_w is None:
            return None
        now = time.monotonic()
        try:
            profile = assemble_profile(self._draft, self._get_active(), "preview")
            tips = self.hands.fingertips(now) if use_hand else np.zeros((0, 2))
            if len(tips):
                uv, what = tips, (f"the middle of where the fingertip went over the last "
                                  f"{self.hands.span_s(now):.0f} s ({len(tips)} views)")
            else:
                uv = np.asarray(profile.camera.image_size, float) / 2
                what = "the middle of the camera image"
            offset = centred_offset(profile, uv, self._centre_w)
        except HandsFreeError as exc:
            self.message.error(f"cannot centre: {exc}")
            return None
        # (assigning the value runs the widget's callback, which applies the map)
        offset_mm = (round(float(offset[0]) * 1e3, 3), round(float(offset[1]) * 1e3, 3))
        self.gui.offset_mm.value = offset_mm  # type: ignore[misc]  # viser's handle types hide the value setter
        self._map_changed()
        share = self.clipped() if len(tips) else None
        if share is not None and 2 * share[0] > share[1]:
            self.message.error(f"{what} now maps to W's centre, but only "
                               f"{share[1] - share[0]} of those {share[1]} positions map "
                               "inside W: the hand's range is larger than W. Lower K_s, "
                               "then centre again.")
        else:
            inside = "" if share is None else (f"; {share[1] - share[0]} of those "
                                               f"{share[1]} positions map inside W")
            self.message.ok(f"offset set: {what} now maps to W's centre{inside}.")
        self._warn_outside()
        return offset

    def clipped(self) -> tuple[int, int] | None:
        """(outside, of) the hand's recent positions mapped outside W through the draft
        chain, or None (no W size, no hand seen, or no chain yet)."""
        if self._size_w is None:
            return None
        try:
            mapper = HandMapper(assemble_profile(self._draft, self._get_active(), "preview"))
        except HandsFreeError:
            return None
        outside, of = self.hands.share_outside(mapper.pixel_to_workspace, self._size_w,
                                               time.monotonic())
        return (outside, of) if of else None

    def _warn_outside(self) -> None:
        """Show the red warning while most of the hand's recent positions map outside W
        (where every target would be clipped); the step's message says the same."""
        share = self.clipped()
        most = share is not None and 2 * share[0] > share[1]
        if self.outside.visible == most:
            return
        self.outside.content = "" if not most else (
            '<div style="color:#c81e1e;font-weight:700;padding:0 12px">The hand maps outside '
            "the robot's workspace W: its targets would be clipped. Press <i>Centre the "
            "hand in W</i> or change the offset.</div>")
        self.outside.visible = most
        if most and self.message.text.startswith("Done: offset set"):
            self.message.error("after centring, the hand moved to where it maps outside W; "
                               "move it over the area you will work in, then centre again.")

    def on_enter(self) -> None:
        """Say which parts are new and which come from the active profile; a table plane
        new in this session starts centred on W (its origin is wherever the board lay)."""
        d = self._draft
        if d.plane is not None and d.mapping is None:
            self.centre(use_hand=False)
        active = self._get_active()
        parts = [("camera", d.camera, "step 1"), ("table plane", d.plane, "step 2"),
                 ("W → R", d.robot_fit, "step 3")]
        lines = []
        for what, new, step in parts:
            if new is not None:
                lines.append(f"- {what}: new, from {step}")
            elif active is not None:
                lines.append(f"- {what}: kept from the active profile")
            else:
                lines.append(f"- {what}: **missing**, do {step}")
        self.gui.summary.content = "\n".join(lines)

    def save(self, client_id: int | None = None) -> Path | None:
        """Write the profile and switch the pipeline to it, for viewer ``client_id`` who
        pressed Save (None: not a viewer's press); returns the path written."""
        with self._lock:
            return self._save(client_id)

    def _save(self, client_id: int | None) -> Path | None:
        name = str(self.gui.name.value).strip()
        if not NAME_PATTERN.fullmatch(name):
            self.message.error(f"the name {name!r} cannot be used; use 1–64 letters, digits, "
                               "'_', '-' or '.', starting with a letter or digit.")
            return None
        try:
            profile = assemble_profile(self._draft, self._get_active(), name)
        except HandsFreeError as exc:
            self.message.error(f"{exc}, then save again. Nothing was written.")
            return None
        path = self.profile_dir / f"{name}.yaml"
        if self._on_save is not None:
            try:
                self._on_save(profile, path, client_id)
            except NotInControlError as exc:
                self.message.error(f"{exc}. Nothing was written.")
                return None
            except HandsFreeError as exc:   # the app says what was written
                self.message.error(f"{exc}.")
                return None
        else:
            try:
                profile.save(path)
            except (HandsFreeError, OSError) as exc:
                self.message.error(f"could not write {path}: {exc}. The active profile is "
                                   "unchanged.")
                return None
        self.saved_path = path
        share = self.clipped()
        if share is not None and 2 * share[0] > share[1]:
            self.message.error(f"saved to {path}; the app now uses profile {name!r}, but "
                               f"{share[0]} of the hand's last {share[1]} positions map "
                               "outside W, so most targets would be clipped: not ready. "
                               "Press Centre the hand in W, then save again.")
            return path
        edge = "" if share is None or share[0] == 0 else (
            f" ({share[0]} of the hand's last {share[1]} positions map outside W: those "
            "targets stop at its edge.)")
        self.message.ok(f"saved to {path}; the app now uses profile {name!r}. "
                        "Teleoperation is ready: take control and tick Enable (deadman) "
                        f"to move.{edge}")
        return path

    def draw_hand(self, hand_px: np.ndarray | None) -> None:
        """A new view of the hand, keypoints (21, 2) [px]: kept in :attr:`hands` and drawn
        mapped through the draft chain into R."""
        if hand_px is None:
            return
        self._hand_px = np.asarray(hand_px, dtype=np.float64).reshape(-1, 2)
        self.hands.add(self._hand_px, time.monotonic())
        self._redraw_hand()

    def _redraw_hand(self) -> None:
        """Draw the last hand through the draft chain as it is now (after an edit)."""
        if self._hand_px is None:
            return
        try:
            mapper = HandMapper(assemble_profile(self._draft, self._get_active(), "preview"))
        except HandsFreeError:
            return
        pts = mapper.pixel_to_robot(self._hand_px)
        if not np.all(np.isfinite(pts)):
            return
        self._warn_outside()
        segments = np.array([[pts[a], pts[b]] for a, b in HAND_CONNECTIONS], dtype=np.float32)
        with self._draw_lock:  # the live-view thread and GUI edits both draw
            self.mapped_hand_R = pts
            if self._hand_handle is None:
                self._hand_handle = self._server.scene.add_line_segments(
                    self._hand_node, segments, colors=HAND_RGB, thickness=0.006)
            else:
                self._hand_handle.points = segments
