"""The demo's wizard walked end to end in real headless Chromium at 1280×720, with the
page's own buttons as a user presses them, then teleoperation on the saved profile.

Step 1 holds the demo board up to the camera and captures 8 views (the demo's *next board
pose* between them), step 2 lays it on the table, step 3 snaps the sim tool to W's five
markers and fits W → R, step 4 centres the hand in W (once the demo operator has gone
round its whole script) and saves. With Enable ticked, the targets the commander then
produces for a round of the script go through the controller's own safety stage:
at most 5 % of them may be clipped against W (the issue saw 47 of 85).

Every wait is on a state (the app's, the page's), none on a fixed time: the machine may be
a loaded 2-core one.
"""

from __future__ import annotations

import shutil
import time

import numpy as np
import pytest
from conftest import free_port, new_page, wait_until, without_robot_meshes
from playwright.sync_api import expect

from app.config import DEFAULT_PROFILE, AppConfig, ServerConfig, SourceConfig
from app.ui import TeleopApp

pytestmark = [pytest.mark.browser, pytest.mark.slow]

N_VIEWS = 8
MAX_CLIPPED = 0.05
"""Most targets that may be clipped against W after the walk [1]."""
DETECT_TRIES = 8
DETECT_GAP_FRAMES = 6
"""Presses of *Detect board on table* at most, and new demo frames between two: the
demo's hand, going round its script over the table, may cover the board for a whole
phase of it (three presses two frames apart all failed once, at load 10)."""
ROUNDS = 1
"""Rounds of the demo operator's script teleoperation is watched for (one round visits
every point of the script; the next repeats them)."""


@pytest.fixture()
def app(tmp_path):
    """The demo app (simple robot shapes, light scene) on a copy of the default profile,
    so the wizard saves into ``tmp_path``."""
    shutil.copy(DEFAULT_PROFILE, tmp_path / "default.yaml")
    config = AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0,
                                           scene_quality="light"),
                       source=SourceConfig(spec="demo"), profile=tmp_path / "default.yaml")
    with without_robot_meshes(True):
        app = TeleopApp(config)
        app.start()
    yield app
    app.stop()


def calls_of(obj, name: str) -> list[int]:
    """Count the finished calls of ``obj.name`` (the real method still runs): a press of
    the button behind it is then known to be handled, whatever it showed."""
    calls: list[int] = []
    method = getattr(obj, name)

    def counted(*args, **kwargs):
        try:
            return method(*args, **kwargs)
        finally:
            calls.append(1)
    setattr(obj, name, counted)
    return calls


@pytest.mark.timeout(1500)  # minutes on a loaded 2-core machine: software WebGL, 8 views
def test_the_demo_wizard_walk_leaves_teleoperation_inside_w(app, browser, tmp_path):
    wizard, source = app.wizard, app.pipeline.source
    page = new_page(browser, viewport={"width": 1280, "height": 720})

    def click(name: str) -> None:
        page.get_by_role("button", name=name, exact=True).click()

    def shows(text: str, timeout_ms: float = 60000) -> None:
        expect(page.get_by_text(text).first).to_be_visible(timeout=timeout_ms)

    def new_frames(n: int = 2) -> None:
        index = source.latest().index
        wait_until(lambda: source.latest().index >= index + n, 30, "new demo frames")

    def press(button: str, calls: list[int], tries: int = 3) -> None:
        """Press ``button`` until the app has handled a press (a press the busy page
        lost is pressed again, as a user would)."""
        before = len(calls)
        for attempt in range(tries):
            click(button)
            try:
                wait_until(lambda: len(calls) > before, 45, f"{button!r} handled")
                return
            except AssertionError:
                if attempt == tries - 1:
                    raise

    try:
        page.set_default_timeout(90000)  # the first page compiles the 3-D view in software
        page.goto(app.url)
        click("Take control")
        wait_until(lambda: app.arbiter.holder is not None, 60, "control taken")
        page.get_by_role("tab", name="Calibration").click()

        # Step 1: the demo holds the board up; a view at each of its poses.
        page.get_by_role("checkbox", name="Demo: hold the board up to the camera").check()
        wait_until(lambda: not source.show_hand and source._overlays, 30, "board held up")
        captures = calls_of(wizard.camera, "capture")
        for _ in range(4 * N_VIEWS):  # a pose may show too little of the board, or repeat
            if len(wizard.camera.views) >= N_VIEWS:
                break
            new_frames()
            press("Capture view", captures)
            shown = app.demo_board._overlay  # the board drawn now: the next pose replaces it
            click("Demo: next board pose")
            wait_until(lambda s=shown: app.demo_board._overlay is not s, 60,
                       "the next board pose drawn")
        assert len(wizard.camera.views) >= N_VIEWS, wizard.camera.message.text
        shows(f"Views: {N_VIEWS}")
        click("Compute camera")
        shows("Done: RMS")

        # Step 2: the board on the table.
        click("2 Plane H")
        page.get_by_role("checkbox", name="Demo: lay the board on the table").check()
        wait_until(lambda: source.show_hand and source._overlays, 30, "board on the table")
        detects = calls_of(wizard.plane, "detect")
        for _ in range(DETECT_TRIES):  # the demo's hand may cover the board a while
            new_frames(DETECT_GAP_FRAMES)
            press("Detect board on table", detects)
            if wizard.plane.message.text.startswith("Done: plane fitted"):
                break
        shows("Done: plane fitted")
        height_m = abs(wizard.draft.plane.camera_center_h[2])
        assert abs(height_m - source.rig.camera_height_m) < 0.02, height_m

        # Step 3: the sim tool onto each marker of W, recorded; then the fit.
        click("3 Robot W→R")
        wait_until(lambda: wizard.step == 2, 30, "step 3 open")
        jog = wizard.jog
        snaps = calls_of(jog, "snap_to_marker")
        for i in range(len(wizard.robot.markers_w)):
            label = wizard.robot.label(i)
            page.get_by_label("Marker", exact=True).click()
            page.get_by_role("option", name=label, exact=True).click()
            wait_until(lambda lab=label: wizard.robot.gui.marker.value == lab, 30,
                       f"{label} chosen")
            press("Snap tool to this marker", snaps)
            gap_m = np.linalg.norm(app.wizard_tool.tool_position_R() - jog.marker_R(i))
            assert gap_m < 1e-3, (label, gap_m, wizard.robot.message.text)
            click("Record tool at marker")
            shows(f"Recorded {label}")
        click("Fit W → R")
        shows("Done: rigid fit")

        # Step 4: once the hand has gone round its whole script, centre it; save.
        click("4 Save")
        shows("now maps to W's centre")
        script_s = sum(phase.duration_s for phase in source._script)
        wait_until(lambda: wizard.save.hands.span_s(time.monotonic()) >= script_s - 1.0,
                   script_s + 120, "a whole round of the demo hand seen")
        click("Centre the hand in W")
        shows("where the fingertip went")
        click("Save profile")
        shows("Teleoperation is ready")
        saved = app.mapper.profile
        assert saved.name == wizard.save.gui.name.value
        assert (tmp_path / f"{saved.name}.yaml").is_file()

        # Teleoperation on the saved profile: Enable, then a round of the script.
        page.get_by_role("tab", name="Teleop").click()
        page.get_by_role("checkbox", name="Enable (deadman)").check()
        wait_until(lambda: app.robot.enabled, 30, "Enable ticked")
        seen: set[int] = set()
        targets: list[np.ndarray] = []
        moved: list[bool] = []

        first_s: list[float] = []

        def rounds_done() -> bool:
            snap = app.pipeline.snapshot()
            if snap.seq not in seen and snap.target_R is not None:
                seen.add(snap.seq)
                targets.append(np.array(snap.target_R, float))
                moved.append(not snap.robot.holding)
                first_s[:] = first_s or [time.monotonic()]
            distinct = {tuple(np.round(t, 4)) for t in targets}
            # the script picks four points a round; its whole round watched
            return (len(distinct) >= 4 * ROUNDS
                    and time.monotonic() - first_s[0] >= ROUNDS * script_s)

        wait_until(rounds_done, ROUNDS * script_s + 120, "a round of targets", poll_s=0.02)
        clipped = sum(app.controller.safety.check(t).clipped for t in targets)
        print(f"after the walk: {clipped} of {len(targets)} targets clipped against W "
              f"({len({tuple(np.round(t, 4)) for t in targets})} distinct)")
        assert app.mapper.profile is saved
        assert any(moved), "the robot never followed a target"
        assert clipped <= MAX_CLIPPED * len(targets), \
            f"{clipped} of {len(targets)} targets clipped against W after the walk"
    finally:
        page.close()
