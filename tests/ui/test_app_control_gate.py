"""Control gates every effect: a viewer without control presses the page's controls and
the calibration wizard's over viser's websocket; nothing reaches the app but the e-stop
(real viser server, real wizard, real controller; demo source)."""

from __future__ import annotations

import shutil

import msgspec
import pytest
from apphelpers import RawViewer, http
from conftest import free_port, wait_until, without_robot_meshes

from app.config import DEFAULT_PROFILE, AppConfig, ServerConfig, SourceConfig


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    from app.ui import TeleopApp

    folder = tmp_path_factory.mktemp("profiles")
    profile = folder / "default.yaml"
    shutil.copy(DEFAULT_PROFILE, profile)
    with without_robot_meshes():  # the gate is under test, not the meshes
        app = TeleopApp(AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0,
                                                      control_lease_s=60.0),  # a loaded machine
                                  source=SourceConfig(spec="demo"), profile=profile))
        app.start()
    yield app
    app.stop()


def _handles(app, label: str) -> list:
    return [h for h in app.server.gui._gui_input_handle_from_uuid.values()
            if getattr(h, "label", None) == label]


def _viewer(app) -> RawViewer:
    return RawViewer(app)  # returns once the app has built the viewer's whole panel


@pytest.mark.slow
def test_a_viewer_without_control_changes_nothing_but_may_stop(app, tmp_path) -> None:
    token = http("POST", app.api_url + "/api/control")[1]["token"]
    viewer = _viewer(app)
    try:
        assert http("POST", app.api_url + "/api/command", {"enable": True}, token=token)[0] \
            == 200
        profiles_before = sorted(app.config.profile.parent.iterdir())
        (wizard_scale,) = _handles(app, "K_s (W per H)")
        scale_before = wizard_scale.value
        (target,) = _handles(app, "Tool target [mm]")
        target_before = target.value
        (name,) = _handles(app, "Profile name")
        viewer.set(wizard_scale, 55.0)                   # the wizard's K_s, beyond the cap
        viewer.set(target, [0.0, 0.0, 0.0])
        viewer.set(name, "attacker")
        (save,) = _handles(app, "Save profile")
        (move,) = _handles(app, "Move tool")
        for button in (save, move, viewer.controls.home, viewer.bar.take):
            viewer.set(button, True)                     # Take control: held by HTTP
        viewer.set(viewer.controls.enable, False)
        viewer.set(viewer.controls.mode, "continuous")
        viewer.set(viewer.controls.scale, 7.0)
        wait_until(lambda: app.viser_gate.refused == 9, 10.0, "the nine refusals")
        assert wizard_scale.value == scale_before and target.value == target_before
        assert name.value != "attacker"
        assert sorted(app.config.profile.parent.iterdir()) == profiles_before  # nothing saved
        assert app.mapper.workspace_map.scale != 7.0
        settings = app.teleop.settings()
        assert settings["enabled"] and settings["mode"] == "discrete"  # nor paused by Move
        assert app.arbiter.holder.kind == "http"
        assert not app.controller.estop_latch.engaged
        assert app.viser_gate.refused == 9                # all but Take control
        viewer.ws.send(msgspec.msgpack.encode({             # a "press" that sets other fields
            "type": "GuiUpdateMessage", "uuid": viewer.bar.estop_button._impl.uuid,
            "updates": {"value": True, "removed": True}}))
        wait_until(lambda: app.viser_gate.refused == 10, 10.0, "the forged press refused")
        assert app.viser_gate.refused == 10 and not viewer.bar.estop_button._impl.removed
        assert not app.controller.estop_latch.engaged
        viewer.set(viewer.bar.estop_button, True)        # anyone may stop the robot
        wait_until(lambda: app.controller.estop_latch.engaged, 5.0, "the e-stop latched")
    finally:
        viewer.close()
        http("DELETE", app.api_url + "/api/control", token=token)
        app.teleop.reset()                               # the next test starts unlatched


@pytest.mark.slow
def test_the_viewer_holding_control_may_change_settings(app) -> None:
    viewer = _viewer(app)
    try:
        viewer.set(viewer.bar.take, True)
        wait_until(lambda: app.arbiter.holder is not None, 5.0, "control taken")
        viewer.set(viewer.controls.mode, "continuous")
        wait_until(lambda: app.teleop.settings()["mode"] == "continuous", 5.0,
                   "the mode changed")
        viewer.set(viewer.controls.mode, "discrete")
    finally:
        viewer.close()


def test_api_commands_go_through_the_same_gate(app) -> None:
    app.teleop.reset()
    assert app.gate.http_may(None, "estop") and not app.gate.http_may(None, "command")
    assert not app.gate.viewer_may(12345) and app.gate.viewer_may(12345, "take_control")
    status, _ = http("POST", app.api_url + "/api/command", {"estop": 1})  # not a bare estop
    assert status == 403 and not app.controller.estop_latch.engaged
