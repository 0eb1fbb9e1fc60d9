"""A user walks the four wizard steps in headless Chromium, on the demo source and the sim.

The demo source's camera (known K, no distortion, looking down at the table) sees a
ChArUco board drawn into its image at known poses: held up in front of the camera for
step 1, lying on the table for step 2. The sim Sawyer (PlaCo IK) is jogged to W's markers
for step 3. Bad input on the way (no views, no board, collinear markers) must say what to
do and leave the active profile in use and its file untouched; the saved profile must
reproduce the demo's camera, table and robot workspace.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import new_page, wait_until
from playwright.sync_api import expect

from app.config import REPO_ROOT, SourceConfig
from app.geometry import CalibrationProfile
from app.geometry.mapper import HandMapper
from app.sim import DemoSource
from app.sim.board_poses import calibration_poses
from app.sim.board_render import board_overlay
from app.sim.tool import SimTool
from app.ui.page.scene_quality import configure_lighting
from app.ui.wizard.calibration_wizard import CalibrationWizard
from app.ui.wizard.robot import default_markers_w
from app.ui.wizard.state import WizardLinks, WizardWorkspace

from .conftest import BOARD, rotation_angle_deg

pytestmark = [pytest.mark.browser, pytest.mark.slow]

N_VIEWS = 8
BOARD_ORIGIN_TABLE_M = (0.075, 0.1725)
"""Where the board's first corner lies on the demo table (table frame, z up) in [m]."""


class BoardHolder:
    """Moves the synthetic board in the demo camera's view, as the user's hands would."""

    def __init__(self, source: DemoSource):
        self.source = source
        self._overlay = None

    def show(self, T_camera_board: np.ndarray | None) -> None:
        """Draw the board at this pose (None: take it away) and wait for a frame with it."""
        shown = None if T_camera_board is None else board_overlay(BOARD, T_camera_board)
        self.source.replace_overlay(self._overlay, shown)
        self._overlay = shown
        index = self.source.latest().index
        assert self.source.wait_newer(index + 1, 5.0) is not None, "the demo source stalled"


@pytest.fixture()
def demo(tmp_path):
    source = DemoSource(SourceConfig(spec="demo", fps=15.0))
    source.start()
    assert source.wait_newer(-1, 5.0) is not None
    yield source
    source.stop()


def test_a_user_calibrates_the_demo_rig_in_the_browser(server, demo, sawyer, ik, tmp_path,
                                                       browser):
    model, config, workspace = sawyer
    rig = demo.rig
    active_path = tmp_path / "active.yaml"
    CalibrationProfile.load(REPO_ROOT / "calibration" / "default.yaml").save(active_path)
    active_bytes = active_path.read_bytes()
    state = {"active": CalibrationProfile.load(active_path), "saved": []}

    def on_save(profile, path, _client_id):  # what the app does: write, then switch
        profile.save(path)
        state["saved"].append(profile)
        state["active"] = profile

    configure_lighting(server.scene, "light")  # the wizard is under test, not the lighting
    wizard = CalibrationWizard(
        server, WizardLinks(demo.latest, SimTool(model, ik), get_profile=lambda: state["active"],
                            on_save=on_save, profile_dir=tmp_path),
        WizardWorkspace(default_markers_w(config.workspace.size_m),
                        T_robot_workspace_shown=workspace.T_robot_workspace))
    holder = BoardHolder(demo)
    poses = calibration_poses(BOARD, rig.K, rig.image_size, N_VIEWS, seed=2)
    x0, y0 = BOARD_ORIGIN_TABLE_M
    T_table_board = np.array([[1.0, 0, 0, x0], [0, -1.0, 0, y0], [0, 0, -1.0, 0], [0, 0, 0, 1]])
    T_camera_board_table = rig.T_camera_table @ T_table_board

    def untouched():
        assert active_path.read_bytes() == active_bytes and state["saved"] == []

    try:
        page = new_page(browser, viewport={"width": 1280, "height": 1000})
        try:
            page.goto(f"http://127.0.0.1:{server.get_port()}")

            def click(name: str) -> None:
                page.get_by_role("button", name=name, exact=True).click()

            def shows(text: str, timeout_ms: float = 20000) -> None:
                expect(page.get_by_text(text).first).to_be_visible(timeout=timeout_ms)

            def press_until_shown(button: str, text: str, tries: int = 3) -> None:
                """Press ``button`` until ``text`` shows, as a user would when the demo's
                moving hand happens to cover the board in the frame that was taken."""
                for attempt in range(tries):
                    click(button)
                    try:
                        shows(text, timeout_ms=8000)
                        return
                    except AssertionError:
                        if attempt == tries - 1:
                            raise
                        time.sleep(0.5)  # time passing: the demo's hand moves on

            def type_into(box, text: str, taken) -> None:
                """Type like a user: enter the value, then wait until the app has it
                (``taken()``) before the next field. Edits sent faster than the page's
                round trip can be overwritten by the echo of the previous one, so an
                edit that did not arrive is typed again."""
                for attempt in range(3):
                    box.fill(text)
                    box.press("Enter")
                    try:
                        wait_until(taken, 3.0, f"the page delivering {text!r}")
                        return
                    except AssertionError:
                        if attempt == 2:
                            raise

            def set_number(label: str, value: float, handle) -> None:
                type_into(page.get_by_label(label, exact=True), f"{value:g}",
                          lambda: abs(float(handle.value) - value) < 1e-9)

            def inputs_of(label: str):
                """The input boxes of a labelled viser row (vector and text inputs)."""
                return page.locator(f"xpath=//label[text()='{label}']/ancestor::"
                                    "div[contains(@class,'mantine-Flex-root')][1]//input")

            def choose(label: str, option: str) -> None:
                page.get_by_label(label, exact=True).click()
                page.get_by_role("option", name=option, exact=True).click()

            # Step 1: choose the printed board.
            expect(page.get_by_role("button", name="Capture view")).to_be_visible(timeout=30000)
            choose("Board", "charuco")
            g = wizard.camera.gui
            for label, value, handle in (("Columns", 7, g.cols), ("Rows", 5, g.rows),
                                         ("Square [mm]", 40, g.square_mm),
                                         ("Marker [mm]", 30, g.marker_mm)):
                set_number(label, value, handle)
            shows(f"Board set to {BOARD.spec}")

            # Bad: compute with no views; capture with no board in view.
            click("Compute camera")
            shows("Problem: 0 views captured, at least 3 are needed")
            holder.show(None)
            click("Capture view")
            shows(f"Problem: no {BOARD.spec} board found in this frame")

            for k, T in enumerate(poses, start=1):
                holder.show(T)
                press_until_shown("Capture view", f"Views: {k}")
            click("Compute camera")
            shows("Done: RMS")
            # The user drops the worst view (the demo's hand may have covered part of the
            # board in it) and the fit is redone without it.
            camera = wizard.draft.camera
            worst = camera.view_names[int(np.argmax(camera.per_view))]
            expect(page.get_by_role("cell", name=worst, exact=True)).to_be_visible()
            set_number("View to drop", int(worst.split()[-1]), g.drop_index)
            click("Drop view")
            shows(f"Done: dropped {worst}; RMS now")
            assert worst not in wizard.draft.camera.view_names
            untouched()

            # Step 2: the board on the table; first the table without it.
            click("2 Plane H")
            shows("Camera from step 1")
            holder.show(None)
            click("Detect board on table")
            shows(f"Problem: no charuco {BOARD.spec} found in the image. Lay the board")
            holder.show(T_camera_board_table)
            press_until_shown("Detect board on table", "Done: plane fitted")
            shows("Predicted error of a point")
            untouched()

            # Step 3: jog the sim tool to the markers; M1, M3, M5 lie on one diagonal.
            click("3 Robot W→R")
            targets = inputs_of("Tool target [mm]")
            tool_text = page.get_by_text("Tool at (")

            def bring_tool_to(marker: int) -> None:
                label = wizard.robot.label(marker)
                choose("Marker", label)
                p_R = workspace.to_robot(wizard.robot.markers_w[marker]) * 1e3
                before = tool_text.inner_text()
                for axis in range(3):
                    type_into(targets.nth(axis), f"{p_R[axis]:.1f}", lambda a=axis: abs(
                        wizard.robot.gui.target_mm.value[a] - round(p_R[a], 1)) < 1e-6)
                click("Move tool")
                expect(tool_text).not_to_have_text(before, timeout=20000)
                click("Record tool at marker")
                shows(f"Recorded {label}")

            for marker in (0, 2, 4):
                bring_tool_to(marker)
            click("Fit W → R")
            shows("collinear")
            shows("record a marker off that line")
            untouched()
            for marker in (1, 3):
                bring_tool_to(marker)
            click("Fit W → R")
            shows("Done: rigid fit")

            # Step 4 with its defaults: the new table plane's origin is the board's corner,
            # so the wizard centres the camera's view on W (the demo's own offset).
            click("4 Save")
            shows("now maps to W's centre")
            k_s = state["active"].workspace.scale
            name = inputs_of("Profile name").first
            type_into(name, "demo_wizard", lambda: wizard.save.gui.name.value == "demo_wizard")
            wait_until(lambda: wizard.draft.mapping is not None and np.allclose(
                wizard.draft.mapping.offset_m, (k_s * x0, k_s * y0), atol=0.004),
                10.0, "the offset reaching the wizard")
            click("Save profile")
            shows("Done: saved to")
            shows("Teleoperation is ready")
        finally:
            page.close()
    finally:
        wizard.close()

    saved_path = tmp_path / "demo_wizard.yaml"
    profile = CalibrationProfile.load(saved_path)
    assert active_path.read_bytes() == active_bytes, "another profile's file was changed"
    assert len(state["saved"]) == 1 and state["active"].name == "demo_wizard"

    # Camera: the demo's K.
    K = profile.camera.K
    np.testing.assert_allclose([K[0, 0], K[1, 1]], [rig.K[0, 0], rig.K[1, 1]], rtol=0.01)
    # The principal point within three of the fit's own standard deviations (and 4 px).
    sigma_c = np.asarray(state["active"].camera.std_intrinsics[2:4])
    assert np.all(np.abs(K[[0, 1], [2, 2]] - rig.K[[0, 1], [2, 2]]) < np.maximum(4.0, 3 * sigma_c))
    # Plane: H is the demo table's frame moved to the board's corner (z up).
    T_true = T_camera_board_table @ np.diag([1.0, -1.0, -1.0, 1.0])
    T_fit = profile.plane.T_camera_plane
    assert rotation_angle_deg(T_fit[:3, :3], T_true[:3, :3]) < 1.5
    assert np.linalg.norm(T_fit[:3, 3] - T_true[:3, 3]) < 0.005
    # Robot: the sim's W.
    T_rw = profile.robot.T_robot_workspace
    assert rotation_angle_deg(T_rw[:3, :3], workspace.T_robot_workspace[:3, :3]) < 0.2
    assert np.linalg.norm(T_rw[:3, 3] - workspace.T_robot_workspace[:3, 3]) < 0.001
    # The whole chain: table pixels map into R where the demo's own profile maps them.
    w, h = rig.image_size
    uv = np.array([[u, v] for u in np.linspace(0.3 * w, 0.7 * w, 5)
                   for v in np.linspace(0.3 * h, 0.7 * h, 5)])
    reference = HandMapper(CalibrationProfile.load(REPO_ROOT / "calibration" / "default.yaml"))
    error_R = np.linalg.norm(HandMapper(profile).pixel_to_robot(uv) - reference.pixel_to_robot(uv),
                             axis=1)
    assert error_R.max() < 0.003, f"pixel → R differs by up to {error_R.max() * 1e3:.1f} mm"
    # and so the demo operator's hand, anywhere on the table's workspace, lands inside W
    size_w, size_h = config.workspace.size_m
    grid_w = np.array([[x, y] for x in np.linspace(0.02, size_w - 0.02, 5)
                       for y in np.linspace(0.02, size_h - 0.02, 5)])
    xy_w = HandMapper(profile).pixel_to_workspace(reference.workspace_to_pixel(grid_w))
    assert np.all((xy_w >= 0) & (xy_w <= [size_w, size_h])), "the hand maps outside W"
