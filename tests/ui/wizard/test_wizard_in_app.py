"""The wizard as the app mounts it: saving switches the running pipeline, no restart."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from apphelpers import RawViewer, make_app
from conftest import wait_until

from app.config import DEFAULT_PROFILE, SourceConfig
from app.geometry import CalibrationProfile
from app.geometry.mapper import HandMapper


@pytest.mark.slow
def test_saving_in_the_app_switches_the_running_pipeline_to_the_new_profile(tmp_path):
    active = tmp_path / "default.yaml"
    shutil.copy(DEFAULT_PROFILE, active)
    before_bytes = active.read_bytes()
    app = make_app(robot_shapes=True, fps=10.0, profile=active)  # the wizard, not the meshes
    try:
        wizard = app.wizard
        assert wizard is not None, "the app did not mount the calibration wizard"
        previous = app.mapper.profile
        wizard.show_step(3)
        wizard.save.gui.offset_mm.value = (10.0, -5.0)
        assert app.mapper.profile is previous, "editing must not change the running profile"
        wizard.save.gui.name.value = "retuned"
        assert wizard.save.save() is None and "take control first" in wizard.save.message.text
        assert not (tmp_path / "retuned.yaml").exists(), "written without control"
        assert app.arbiter.take_viewer(1)    # as viewer #1 pressing Save in control
        path = wizard.save.save(client_id=1)
        assert path == tmp_path / "retuned.yaml", wizard.save.message.text

        now = app.mapper.profile
        assert now.name == "retuned" and now.workspace.offset_m == (0.01, -0.005)
        uv = np.array([[300.0, 260.0]])
        shift = HandMapper(now).pixel_to_workspace(uv) - HandMapper(previous).pixel_to_workspace(uv)
        np.testing.assert_allclose(shift, [[0.01, -0.005]], atol=1e-9)
        assert CalibrationProfile.load(path).workspace == now.workspace
        assert active.read_bytes() == before_bytes, "the profile the app started with changed"

        seq = app.pipeline.snapshot().seq
        wait_until(lambda: app.pipeline.snapshot().seq > seq + 3, 5.0,
                   "the pipeline running on after the switch")
        assert app.pipeline.running
    finally:
        app.stop()


def test_demo_board_follows_a_new_demo_source():
    """Switching the source away from the demo and back opens a new DemoSource; the demo
    board of step 1 must draw into that one, not the stopped source it was built with."""
    app = make_app(robot_shapes=True, fps=10.0)  # the wizard is under test, not the meshes
    try:
        first = app.pipeline.source
        app.wizard.show_step(0)
        app.wizard.demo.held.value = True
        assert not first.show_hand and first._overlays
        app.switch_source("browser")
        app.switch_source("demo")
        second = app.pipeline.source
        assert second is not first
        assert not second.show_hand and len(second._overlays) == 1
        app.wizard.demo.held.value = False
        assert second.show_hand and not second._overlays
    finally:
        app.stop()


def test_no_frame_lacks_the_board_while_it_moves_to_the_next_pose():
    """The next board pose replaces the board drawn in one step: a frame rendered while
    the new pose is being worked out shows the old board, never none (the demo walk's
    captures said "no board found" on such frames on a loaded machine)."""
    from app.geometry.board import Board
    from app.sim import DemoSource
    from app.ui.wizard.demo_board import DemoBoard

    source = DemoSource(SourceConfig(spec="demo"))
    demo = DemoBoard(source)
    demo.show("camera views", Board.parse("chessboard:9x6:25mm"))
    seen: list[int] = []  # the boards a frame could draw: counted as each change lets go

    class Watched:
        def __init__(self, lock) -> None:
            self._lock = lock

        def __enter__(self):
            return self._lock.__enter__()

        def __exit__(self, *exc):
            seen.append(len(source._overlays))
            return self._lock.__exit__(*exc)
    source._lock = Watched(source._lock)
    for _ in range(3):
        demo.next_view()
    assert seen and seen == [1] * len(seen), seen
    demo.show("off", None)
    assert source._overlays == [] and source.show_hand


@pytest.mark.slow
def test_the_demo_board_switches_live_in_the_steps_that_use_them():
    """On the demo, step 1 holds a board up (the hand steps away), step 2 lays it on the
    table, both of step 1's board; leaving a step takes its board away."""
    from app.geometry.board import Board

    app = make_app(robot_shapes=True, fps=10.0)  # the wizard is under test, not the meshes
    try:
        wizard, source = app.wizard, app.pipeline.source
        demo = wizard.demo
        assert demo.held._impl.parent_container_id == wizard.camera.gui.folder._impl.uuid
        assert demo.on_table._impl.parent_container_id == wizard.plane.gui.folder._impl.uuid
        assert demo.held.order < wizard.camera.gui.capture.order
        assert demo.on_table.order < wizard.plane.gui.detect.order

        def board_found(frames: int = 4) -> bool:
            """The board in any of the next ``frames`` frames (the demo's moving hand
            may cover it in one)."""
            for _ in range(frames):
                frame = source.wait_newer(source.latest().index + 1, 5.0)
                if wizard.draft.board.detect(frame.image_bgr) is not None:
                    return True
            return False

        wizard.show_step(0)
        wizard.draft.board = Board.chessboard(9, 6, 0.025)
        assert not board_found()
        demo.held.value = True
        assert not source.show_hand and board_found()
        demo.next_view.value = True  # a press
        assert board_found()
        wizard.show_step(1)  # step 1's board goes away
        assert not demo.held.value and source.show_hand and not source._overlays
        demo.on_table.value = True
        assert source.show_hand and board_found()
        wizard.show_step(2)
        assert not demo.on_table.value and not source._overlays
    finally:
        app.stop()


@pytest.mark.slow
def test_save_step_previews_the_hand_that_drives():
    app = make_app(robot_shapes=True, fps=10.0)  # the wizard is under test, not the meshes
    try:
        wait_until(lambda: app.pipeline.snapshot().fingertip_px is not None, 5.0,
                   "the demo's hand tracked")
        hand = app.wizard._get_hand_px()
        assert hand is not None and hand.shape == (21, 2)
        app.wizard.save.draw_hand(hand)
        assert app.wizard.save.mapped_hand_R is not None
    finally:
        app.stop()


def test_the_live_view_searches_for_the_board_only_while_a_viewer_holds_control():
    """Nobody in control (the wizard veiled for every viewer) or an HTTP client in control:
    the live view goes on showing the camera but does not search it for the board; a
    viewer takes control, and the board is searched again."""
    app = make_app(robot_shapes=True, fps=10.0)  # the wizard is under test, not the meshes
    viewer = RawViewer(app)  # the live view runs only while a viewer is connected
    try:
        wizard, searches = app.wizard, []
        search = wizard.camera.live_view
        wizard.camera.live_view = lambda image: (searches.append(1), search(image))[1]
        wizard.show_step(0)

        def two_refreshes() -> None:
            for _ in range(2):
                shown = wizard.gui.live.image
                wait_until(lambda s=shown: wizard.gui.live.image is not s, 10.0,
                           "a new live view image")
        two_refreshes()
        assert app.arbiter.holder is None and searches == [], "searched with nobody in control"
        assert app.arbiter.take_viewer(viewer.client_id)
        wait_until(lambda: len(searches) >= 2, 10.0, "the board searched for the viewer")
        app.arbiter.release_viewer(viewer.client_id, "test")
        assert app.arbiter.take_http() is not None
        two_refreshes()  # the refresh running at the hand-over may still search once
        before = len(searches)
        two_refreshes()
        assert len(searches) == before, "searched with an HTTP client in control"
    finally:
        viewer.ws.close()
        app.stop()
