"""Wizard step 3, Robot workspace W → R: bring the tool to each marker of W and record.

With the simulated robot the user drags a transform control in the scene (or types a tool
target); the IK moves the arm there. With a real robot the user jogs it (hand guiding or
the pendant) and the step reads the joint state and computes the tool position by forward
kinematics. Fit runs :func:`app.geometry.fit_robot_workspace` and shows every marker's
residual, its leave-one-out error and any outlier, in a table and in the 3-D scene.

Scene nodes live under ``<scene_root>/robot_fit``; the scene root is the robot frame R.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import viser

from app.errors import CalibrationError, HandsFreeError
from app.geometry.robot_fit import FIT_METHODS, RobotFit, fit_robot_workspace
from app.robot.tool_links import ToolLink
from app.transform import Transform
from app.ui.wizard.state import StepMessage, WizardDraft, mm
from app.ui.wizard.step_view import bring_into_view

MARKER_RGB = (250, 200, 40)
RECORDED_RGB = (60, 140, 250)
FITTED_RGB = (60, 200, 60)
OUTLIER_RGB = (230, 40, 40)


def default_markers_w(size_m: tuple[float, float], inset_m: float = 0.05) -> np.ndarray:
    """(5, 2) markers on a W pane of ``size_m`` (width, height) [m]: the four corners moved
    ``inset_m`` [m] inward, then the centre."""
    w, h = size_m
    a = inset_m
    return np.array([[a, a], [w - a, a], [w - a, h - a], [a, h - a], [w / 2, h / 2]])


@dataclass
class RobotStepGui:
    """GUI handles of the robot step."""

    folder: viser.GuiFolderHandle
    marker: viser.GuiDropdownHandle
    target_mm: viser.GuiVector3Handle
    move: viser.GuiButtonHandle
    tool: viser.GuiMarkdownHandle
    record: viser.GuiButtonHandle
    clear: viser.GuiButtonHandle
    method: viser.GuiDropdownHandle
    fit: viser.GuiButtonHandle
    table: viser.GuiMarkdownHandle


class RobotStep:
    """Step 3. ``draft.robot_fit`` is its output.

    markers_w: (M, 2) positions of W's markers in [m] (the printed master).
    T_robot_workspace_shown: (4, 4) where the markers are drawn in the scene: the simulated
        master's true place in sim, or a previous estimate as a guide with a real robot;
        None draws no markers.
    """

    title = "3 Robot W→R"

    def __init__(self, server: viser.ViserServer, draft: WizardDraft, tool: ToolLink | None,
                 markers_w: np.ndarray, *, T_robot_workspace_shown: np.ndarray | None = None,
                 scene_root: str = "/calibration") -> None:
        self._server = server
        self._draft = draft
        self._tool = tool
        self.markers_w = np.asarray(markers_w, dtype=np.float64).reshape(-1, 2)
        self.recorded: dict[int, np.ndarray] = {}
        self._fit_order: list[int] = []
        self._busy = threading.RLock()  # GUI callbacks run concurrently: one action at a time
        self._gizmo_target: np.ndarray | None = None
        self._snap_gizmo = False
        self._root = f"{scene_root}/robot_fit"
        self._T_shown = T_robot_workspace_shown
        gui = server.gui
        labels = tuple(self.label(i) for i in range(len(self.markers_w)))
        folder = gui.add_folder("Step 3: robot workspace W → R", visible=False)
        with folder:
            how = ("drag the gizmo at the tool in the 3-D view (or type a target and press "
                   "**Move tool**)" if tool is not None and tool.can_move else
                   "jog the robot (hand guiding or the pendant)")
            gui.add_markdown(f"For each marker of W: {how} until the tool sits in the "
                             "marker, then press **Record tool at marker**. Record at least "
                             "3 markers that are not on one line, then **Fit W → R**.")
            marker = gui.add_dropdown("Marker", labels or ("none",))
            start = self._tool_position_or_none()
            target = gui.add_vector3("Tool target [mm]",
                                     tuple(np.round((start if start is not None
                                                     else np.zeros(3)) * 1e3, 1)),
                                     step=0.1, visible=tool is not None and tool.can_move)
            move = gui.add_button("Move tool", visible=tool is not None and tool.can_move)
            tool_md = gui.add_markdown(" ")
            record = gui.add_button("Record tool at marker")
            clear = gui.add_button("Clear recordings")
            method = gui.add_dropdown("Fit method", FIT_METHODS, initial_value="rigid")
            fit = gui.add_button("Fit W → R")
            self.message = StepMessage(server)
            table = gui.add_markdown(" ")
        self.gui = RobotStepGui(folder, marker, target, move, tool_md, record, clear, method,
                                fit, table)
        def on_move(_e: object) -> None:
            self.move_tool(np.asarray(self.gui.target_mm.value) / 1e3)

        def on_record(_e: object) -> None:
            self.record(self._marker_index())

        def on_fit(_e: object) -> None:
            self.fit()

        move.on_click(on_move)
        record.on_click(on_record)
        clear.on_click(lambda _e: self.clear())
        fit.on_click(on_fit)
        self._gizmo = None
        self.scene_controls: tuple[str, ...] = ()
        """Names of this step's scene nodes a user drags (only the controller may)."""
        if tool is not None and tool.can_move and start is not None:
            self._gizmo = server.scene.add_transform_controls(
                f"{self._root}/tool_target", scale=0.15, disable_rotations=True,
                position=tuple(start), visible=False)
            self._gizmo.on_update(self._gizmo_moved)
            self.scene_controls = (self._gizmo.name,)
        self._tool_node = server.scene.add_icosphere(
            f"{self._root}/tool", radius=0.012, color=RECORDED_RGB, visible=False,
            position=tuple(start) if start is not None else (0.0, 0.0, 0.0))
        self._draw_markers()
        self._show_tool(start)
        self._update_table()

    # --- helpers -----------------------------------------------------------------------

    def label(self, i: int) -> str:
        """The marker's name in the GUI: "M1 (50, 50) mm" (0-based ``i``)."""
        x, y = self.markers_w[i] * 1e3
        return f"M{i + 1} ({x:.0f}, {y:.0f}) mm"

    def _marker_index(self) -> int:
        labels = [self.label(i) for i in range(len(self.markers_w))]
        return labels.index(self.gui.marker.value) if self.gui.marker.value in labels else 0

    def _tool_position_or_none(self) -> np.ndarray | None:
        if self._tool is None:
            return None
        try:
            return self._tool.tool_position_R()
        except HandsFreeError:
            return None

    def _show_tool(self, p_R: np.ndarray | None) -> None:
        if p_R is None:
            self.gui.tool.content = ("No robot connected: connect the robot to record."
                                     if self._tool is None else "Waiting for the joint state.")
            return
        self.gui.tool.content = f"Tool at {mm(p_R)} mm in R."
        self._tool_node.position = _xyz(p_R)

    def on_enter(self) -> None:
        """Show where the tool is now, and put the gizmo and the typed target there."""
        p_R = self._tool_position_or_none()
        self._show_tool(p_R)
        if p_R is not None and self._tool is not None and self._tool.can_move:
            self.gui.target_mm.value = _xyz(np.round(p_R * 1e3, 1))  # type: ignore[misc]  # viser's handle types hide the value setter
            if self._gizmo is not None:
                self._gizmo.position = _xyz(p_R)
        # what the user is asked to drag, beside the control panel, not behind it
        node = self._gizmo if self._gizmo is not None else self._tool_node
        bring_into_view(self._server, np.asarray(node.position, float))

    def set_visible(self, visible: bool) -> None:
        """Show or hide this step's scene nodes (the gizmo only while the step is open)."""
        if self._gizmo is not None:
            self._gizmo.visible = visible
        self._tool_node.visible = visible

    # --- actions -----------------------------------------------------------------------

    def move_tool(self, p_R: np.ndarray) -> np.ndarray | None:
        """Sim: drive the tool to ``p_R`` (3,) [m] by IK; returns where it got."""
        if self._tool is None or not self._tool.can_move:
            self.message.error("this robot is moved by jogging it; use its hand-guiding "
                               "mode or pendant.")
            return None
        try:
            with self._busy:
                reached = self._tool.move_tool_to(np.asarray(p_R, dtype=np.float64))
        except HandsFreeError as exc:
            self.message.error(f"{exc}. Choose a target the arm can reach.")
            return None
        self._show_tool(reached)
        if self._gizmo is not None:
            self._gizmo.position = _xyz(reached)
        gap = float(np.linalg.norm(reached - p_R))
        if gap > 1e-3:
            self.message.error(f"the tool stopped {gap * 1e3:.1f} mm from the target (out of "
                               "reach or at a joint limit). Pick a target closer to the robot.")
        return reached

    def _gizmo_moved(self, event) -> None:
        """Follow the gizmo while it is dragged. Drag updates that arrive during a move are
        merged into the newest one; when the drag ends the gizmo snaps to where the tool
        actually got."""
        gizmo, tool = self._gizmo, self._tool
        if gizmo is None or tool is None:
            return  # the gizmo exists only with a tool that moves
        self._gizmo_target = np.asarray(gizmo.position, dtype=np.float64)
        if getattr(event, "phase", None) == "end":
            self._snap_gizmo = True
        while self._gizmo_target is not None:
            if not self._busy.acquire(blocking=False):
                return  # the move under way takes the newest target when it ends
            try:
                while self._gizmo_target is not None:
                    target, self._gizmo_target = self._gizmo_target, None
                    reached = tool.move_tool_to(target)
                    self._show_tool(reached)
                if self._snap_gizmo:
                    self._snap_gizmo = False
                    gizmo.position = _xyz(reached)
            except HandsFreeError as exc:
                self.message.error(f"{exc}. Drag the gizmo to a place the arm can reach.")
                self._gizmo_target = None
            finally:
                self._busy.release()

    def record(self, index: int) -> np.ndarray | None:
        """Record the tool's position now as marker ``index`` (0-based)."""
        with self._busy:
            return self._record(index)

    def _record(self, index: int) -> np.ndarray | None:
        if self._tool is None:
            self.message.error("no robot is connected. Connect the robot (sim or real) and "
                               "try again.")
            return None
        if not 0 <= index < len(self.markers_w):
            self.message.error(f"there is no marker {index + 1}; markers are 1 to "
                               f"{len(self.markers_w)}.")
            return None
        try:
            p_R = self._tool.tool_position_R()
        except HandsFreeError as exc:
            self.message.error(f"{exc}.")
            return None
        self.recorded[index] = np.asarray(p_R, dtype=np.float64).copy()
        self._show_tool(p_R)
        self.message.info(f"Recorded {self.label(index)} at {mm(p_R)} mm "
                          f"({len(self.recorded)} of {len(self.markers_w)} markers).")
        nxt = next((i for i in range(len(self.markers_w)) if i not in self.recorded), None)
        if nxt is not None:
            self.gui.marker.value = self.label(nxt)  # type: ignore[misc]  # viser's handle types hide the value setter
        self._draw_recorded()
        self._update_table()
        return p_R

    def clear(self) -> None:
        """Forget the recorded positions."""
        with self._busy:
            self._clear()

    def _clear(self) -> None:
        self.recorded.clear()
        self._draw_recorded()
        self._update_table()
        self.message.info("Recordings cleared.")

    def fit(self) -> RobotFit | None:
        """Fit W → R to the recorded markers; the result goes to ``draft.robot_fit``."""
        with self._busy:
            return self._fit()

    def _fit(self) -> RobotFit | None:
        order = sorted(self.recorded)
        points_w = self.markers_w[order] if order else np.zeros((0, 2))
        points_r = np.array([self.recorded[i] for i in order]).reshape(-1, 3)
        try:
            fit = fit_robot_workspace(points_w, points_r, method=self.gui.method.value)
        except CalibrationError as exc:
            if len(order) >= 3:
                what = ("record a marker off that line (a corner not on the same edge, or "
                        "the centre), then press Fit again")
            else:
                what = (f"record at least {3 - len(order)} more marker(s), not all on one "
                        "line, then press Fit again")
            self.message.error(f"{exc}; {what}.")
            return None
        self._draft.robot_fit = fit
        self._fit_order = order
        self._update_table()
        self._draw_fit(fit)
        outliers = [self.label(order[i]) for i in fit.outliers]
        note = (f" Outlier: {', '.join(outliers)}; record it again." if outliers else "")
        self.message.ok(f"{fit.method} fit, RMS {fit.rms_m * 1e3:.2f} mm over {len(order)} "
                        f"markers, leave-one-out RMS "
                        f"{np.sqrt(np.nanmean(fit.loo_errors_m ** 2)) * 1e3:.2f} mm.{note}")
        return fit

    # --- display -----------------------------------------------------------------------

    def _update_table(self) -> None:
        fit = self._draft.robot_fit
        order = self._fit_order
        per = {}
        if fit is not None and len(fit.residuals_m) == len(order):
            flagged = set(int(i) for i in fit.outliers)
            for k, i in enumerate(order):
                per[i] = (fit.residuals_m[k], fit.loo_errors_m[k], k in flagged)
        lines = ["| marker | W [mm] | tool in R [mm] | residual [mm] | LOO [mm] |",
                 "|---|---|---|---|---|"]
        for i in range(len(self.markers_w)):
            rec = mm(self.recorded[i]) if i in self.recorded else "not recorded"
            res, loo, bad = per.get(i, (np.nan, np.nan, False))
            res_s = "" if np.isnan(res) else f"{res * 1e3:.2f}" + (" **outlier**" if bad else "")
            loo_s = "" if np.isnan(loo) else f"{loo * 1e3:.2f}"
            lines.append(f"| M{i + 1} | {mm(self.markers_w[i], 0)} | {rec} | {res_s} | {loo_s} |")
        lines.append("")
        lines.append("LOO (leave-one-out): the error at that marker of a fit made without it.")
        self.gui.table.content = "\n".join(lines)

    def _draw_markers(self) -> None:
        if self._T_shown is None or len(self.markers_w) == 0:
            return
        T = np.asarray(self._T_shown, dtype=np.float64)
        pts = np.column_stack([self.markers_w, np.zeros(len(self.markers_w))])
        pts_R = Transform(T).apply(pts)
        for i, p in enumerate(pts_R):
            self._server.scene.add_icosphere(f"{self._root}/markers/m{i + 1}", radius=0.01,
                                             color=MARKER_RGB, position=tuple(p))
            self._server.scene.add_label(f"{self._root}/markers/m{i + 1}/label", f"M{i + 1}",
                                         position=(0.0, 0.0, 0.03))

    def _draw_recorded(self) -> None:
        pts = np.array([self.recorded[i] for i in sorted(self.recorded)]).reshape(-1, 3)
        self._server.scene.add_point_cloud(f"{self._root}/recorded", pts.astype(np.float32),
                                           colors=RECORDED_RGB, point_size=0.02,
                                           point_shape="circle")

    def _draw_fit(self, fit: RobotFit) -> None:
        fitted = fit.workspace_to_robot(fit.points_w)
        flagged = set(int(i) for i in fit.outliers)
        colours = np.array([OUTLIER_RGB if k in flagged else FITTED_RGB
                            for k in range(len(fitted))], dtype=np.uint8)
        self._server.scene.add_point_cloud(f"{self._root}/fitted", fitted.astype(np.float32),
                                           colors=colours, point_size=0.02, point_shape="diamond")
        segments = np.stack([fitted, fit.points_r], axis=1).astype(np.float32)
        self._server.scene.add_line_segments(
            f"{self._root}/residuals", segments,
            colors=np.repeat(colours[:, None, :], 2, axis=1), thickness=0.004)


def _xyz(p: np.ndarray) -> tuple[float, float, float]:
    """A (3,) array as the (x, y, z) float tuple viser's positions and vectors take."""
    x, y, z = (float(v) for v in p)
    return x, y, z
