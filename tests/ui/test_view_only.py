"""What a viewer without control is shown (no browser): the calibration wizard's veil
line, and which recording widgets each viewer may use; a press that slips through is
still refused by the control gate (real recorder, real arbiter and gate)."""

from __future__ import annotations

from contextlib import nullcontext

import viser

from app.config import AppConfig, SourceConfig
from app.record import LeRobotWriter, Recorder
from app.sim import DemoSource
from app.teleop.control_arbiter import Controller
from app.teleop.session import TeleopSession
from app.ui.page.record_panel import RecordEnabled, RecordPanel, RecordView, record_enabled
from app.ui.wizard.view_only import VEIL_TESTID, veil_html, veil_text


def test_the_veil_says_who_has_control_and_hides_for_the_controller() -> None:
    viewer_2 = Controller("viser", "2", 0.0)
    assert veil_text(viewer_2, 2) is None
    assert veil_text(viewer_2, 5) == ("View only — viewer #2 has control. Take control to "
                                      "calibrate.")
    assert veil_text(None, 5) == "Take control to calibrate."
    http = Controller("http", "2", 0.0)  # a token that happens to read "2" is no viewer
    assert veil_text(http, 2) == ("View only — an HTTP client has control. Take control "
                                  "to calibrate.")


def test_the_veil_marks_its_line_and_escapes_it() -> None:
    page = veil_html("<b>x</b> & y")
    assert f'data-testid="{VEIL_TESTID}"' in page
    assert "&lt;b&gt;x&lt;/b&gt; &amp; y" in page and "<b>" not in page
    assert "pointer-events: none" in page and "cursor: not-allowed" in page
    assert "mantine" not in page.lower()  # no viser / Mantine class names


def test_record_widgets_follow_control_and_the_recording() -> None:
    idle, busy = RecordView("", False, True), RecordView("", True, True)
    assert record_enabled(idle, False) == record_enabled(busy, False) == RecordEnabled(
        False, False, False)
    assert record_enabled(idle, True) == RecordEnabled(task=True, record=True, stop=False)
    assert record_enabled(busy, True) == RecordEnabled(task=True, record=False, stop=True)


def test_a_record_press_without_control_is_refused(tmp_path) -> None:
    recorder = Recorder(LeRobotWriter(tmp_path / "ds"))
    session = TeleopSession(AppConfig(), source=DemoSource(SourceConfig()))
    session.episode_recorder = recorder       # what start() builds with --dataset
    arbiter = session.arbiter
    panel = RecordPanel(session, nullcontext())
    try:
        assert panel.view == RecordView("Not recording. Episodes saved this session: 0",
                                        False, True)

        def press(client_id: int, action: str) -> None:
            panel.act(viser.GuiEvent(None, client_id, None), action, "pick the red cube")

        press(3, "start")                      # nobody holds control
        assert not recorder.status.recording
        assert arbiter.take_viewer(4)
        press(3, "start")                      # viewer #4 does
        assert not recorder.status.recording
        press(4, "start")
        assert recorder.status.recording and recorder.status.task == "pick the red cube"
        assert panel.view.recording and "Recording episode 0" in panel.view.text
        press(3, "discard")
        assert recorder.status.recording
        press(4, "discard")
        assert not recorder.status.recording and not panel.view.recording
    finally:
        recorder.close()


def test_a_viewer_without_control_is_sent_no_drag_gizmo() -> None:
    """Step 3's gizmo is shared; a viewer without control gets its own hidden node of the
    same name (viser draws a viewer's own variant instead of the shared one), taken away
    when that viewer takes control."""
    from apphelpers import PANEL_APP, RawViewer, make_app

    app = make_app(**PANEL_APP)
    try:
        (gizmo,) = app.wizard.robot.scene_controls
        viewer = RawViewer(app)
        try:
            own = [m for m in viewer.received_until_marker(app)
                   if m.get("name") == gizmo and m.get("owner") not in ("", None)]
            assert [m["type"] for m in own] == ["FrameMessage", "SetSceneNodeVisibilityMessage"]
            assert own[1]["visible"] is False
            assert app.arbiter.take_viewer(int(own[0]["owner"]))
            lifted = [m for m in viewer.received_until(lambda ms: any(
                m.get("name") == gizmo and m["type"] == "RemoveSceneNodeMessage" for m in ms),
                what="the viewer's own gizmo node removed") if m.get("name") == gizmo]
            assert [m["type"] for m in lifted] == ["RemoveSceneNodeMessage"]
            assert lifted[0]["owner"] == own[0]["owner"]
        finally:
            viewer.close()
    finally:
        app.stop()


def test_every_control_is_disabled_together() -> None:
    """``ControlHandles.all`` lists every field, so a viewer without control gets each
    widget disabled (a field added to the dataclass and not to the list would stay live)."""
    from dataclasses import fields

    from app.ui.page.controls_panel import ControlHandles

    handles = ControlHandles(*(object() for _ in fields(ControlHandles)))
    assert handles.all() == [getattr(handles, f.name) for f in fields(ControlHandles)]
