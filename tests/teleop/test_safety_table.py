"""The safety table: every operator command × (in control / not in control / e-stop latched /
deadman off), for a viewer and for an HTTP client, through ``TeleopSession.apply`` — the one
entry the page, the API and the keyboard use — on the real session (controller, commander,
mapper, arbiter, source, episode recorder), headless: no viser, no tornado."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from app.config import DEFAULT_PROFILE, AppConfig, SourceConfig
from app.errors import InvalidInputError, NotInControlError
from app.geometry.profile import CalibrationProfile
from app.record import LeRobotWriter, Recorder
from app.seam.commands import (
    EStop,
    Home,
    HttpClient,
    PageViewer,
    Record,
    ReleaseControl,
    ResetEStop,
    SaveCalibration,
    SetEnabled,
    SetFramesToPick,
    SetMode,
    SetScale,
    SwitchSource,
    TakeControl,
)
from app.sim import DemoSource
from app.teleop.session import TeleopSession

CONDITIONS = ("in control", "not in control", "e-stop latched", "deadman off")
REFUSED = NotInControlError
LATCHED = InvalidInputError

COMMANDS = {
    "estop": EStop("the test"),
    "reset": ResetEStop(),
    "enable": SetEnabled(True),
    "disable": SetEnabled(False),
    "home": Home(),
    "mode": SetMode("continuous"),
    "N": SetFramesToPick(9),
    "K_s": SetScale(3.0),
    "source": SwitchSource("browser"),
    "record start": Record("start", "pick the cube"),
    "record stop": Record("stop"),
    "record discard": Record("discard"),
    "save calibration": SaveCalibration(
        replace(CalibrationProfile.load(DEFAULT_PROFILE), name="saved"), Path("saved.yaml")),
    "take control": TakeControl(),
    "release control": ReleaseControl(),
    "estop with enable, reset, home": (SetEnabled(True), Home(), ResetEStop(), EStop("the test")),
}

E_ON = {"estop": True, "enabled": False}
"""The e-stop latched and the deadman dropped."""
FREE = {"held": False, "enabled": False}
"""Control given back: nobody holds it and the deadman dropped."""
BROWSER = {"source": "browser"}
ON, OFF = {"recording": True}, {"recording": False}
RECORDING = ("record stop", "record discard")
"""The commands whose cases start with an episode being recorded."""
SAVED = {"profile": "saved", "written": True}
"""The profile written and the pipeline switched to it."""

TABLE = {
    # command:            in control,          not in control, e-stop latched,      deadman off
    "estop":              (E_ON,                 E_ON,           E_ON,                E_ON),
    "reset":              ({"enabled": False},   REFUSED,        {"estop": False},    {}),
    "enable":             ({},                   REFUSED,        LATCHED,             {"enabled": True}),
    "disable":            ({"enabled": False},   REFUSED,        {},                  {}),
    "home":               ({},                   REFUSED,        LATCHED,             {}),
    "mode":               ({"mode": "continuous"}, REFUSED,      {"mode": "continuous"}, {"mode": "continuous"}),
    "N":                  ({"frames_to_pick": 9}, REFUSED,       {"frames_to_pick": 9}, {"frames_to_pick": 9}),
    "K_s":                ({"scale": 3.0},       REFUSED,        {"scale": 3.0},      {"scale": 3.0}),
    "source":             (BROWSER,              REFUSED,        BROWSER,             BROWSER),
    "record start":       (ON,                   REFUSED,        ON,                  ON),
    "record stop":        (OFF,                  REFUSED,        OFF,                 OFF),
    "record discard":     (OFF,                  REFUSED,        OFF,                 OFF),
    "save calibration":   (SAVED,                REFUSED,        SAVED,               SAVED),
    "take control":       ({},                   REFUSED,        {},                  {}),
    "release control":    (FREE,                 {},             FREE,                FREE),
    "estop with enable, reset, home": (E_ON,     REFUSED,        E_ON,                E_ON),
}
"""What each command does from each condition: the settings that change (``{}``: none), or
the error it is refused with (nothing changes). Viewers and HTTP clients alike, except that
an HTTP client takes control with ``POST /api/control`` (below)."""


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    session = TeleopSession(AppConfig(), source=DemoSource(SourceConfig()))
    # what start() builds with --dataset, without starting the loop
    session.episode_recorder = Recorder(LeRobotWriter(tmp_path_factory.mktemp("ds") / "ds"))
    yield session
    session.episode_recorder.close()
    session.pipeline.source.stop()


def _state(session, saved_to: Path | None = None) -> dict:
    return {**session.rules.settings(), "held": session.arbiter.holder is not None,
            "source": session.pipeline.source.name,
            "recording": session.episode_recorder.status.recording,
            "profile": session.mapper.profile.name,
            "written": saved_to is not None and saved_to.exists()}


def _prepare(session, condition: str, kind: str, name: str = ""):
    """Start state: control held by the sender ('viewer' #1 or an 'http' client) or, for
    'not in control', by viewer #1 while viewer #2 / a stranger's token sends; the demo
    source; an episode being recorded for the commands that end one, else none."""
    holder = session.arbiter.holder
    if holder is not None:
        if holder.kind == "http":
            session.arbiter.release_token(holder.ident)
        else:
            session.arbiter.release_viewer(int(holder.ident), "the next case")
    session.controller.reset()
    if session.mapper.profile.name == "saved":
        session.switch_profile(CalibrationProfile.load(DEFAULT_PROFILE))
    if session.pipeline.source.name != "demo":
        session.switch_source("demo")
    recorder = session.episode_recorder
    if recorder.status.recording and name not in RECORDING:
        recorder.discard()
    elif not recorder.status.recording and name in RECORDING:
        recorder.start("the test")
    session.teleop.set_mode("discrete")
    session.teleop.set_frames_to_pick(7)
    session.teleop.set_scale(2.0)
    if kind == "http" and condition != "not in control":
        sender = HttpClient(session.arbiter.take_http())
    else:
        assert session.arbiter.take_viewer(1)
        sender = PageViewer(1) if kind == "viewer" else HttpClient(None)
        if condition == "not in control":
            sender = PageViewer(2) if kind == "viewer" else HttpClient("not-the-token")
    session.robot.set_enabled(condition in ("in control", "not in control"))
    if condition == "e-stop latched":
        session.teleop.estop(by="the test")
    return sender


CASES = [(name, condition, kind) for name in COMMANDS for condition in CONDITIONS
         for kind in ("viewer", "http")]


@pytest.mark.parametrize("name,condition,kind", CASES)
def test_safety_table(session, name, condition, kind, tmp_path):
    sender = _prepare(session, condition, kind, name)
    command, saved_to = COMMANDS[name], None
    if isinstance(command, SaveCalibration):  # written into this case's own folder
        command = replace(command, path=tmp_path / command.path)
        saved_to = command.path
    before = _state(session, saved_to)
    expected = TABLE[name][CONDITIONS.index(condition)]
    if kind == "http" and name == "take control":
        expected = InvalidInputError  # an HTTP client takes control with POST /api/control
    if kind == "http" and name == "release control" and condition == "not in control":
        expected = REFUSED            # a stranger's token holds nothing to give back
    if isinstance(expected, type):
        with pytest.raises(expected):
            session.apply(command, sender)
        assert _state(session, saved_to) == before, "a refused command changed something"
        return
    session.apply(command, sender)
    assert _state(session, saved_to) == {**before, **expected}


def test_the_table_covers_every_command_the_session_takes():
    module = sys.modules["app.seam.commands"]
    kinds = {type(c) for value in COMMANDS.values()
             for c in (value if isinstance(value, tuple) else (value,))}
    declared = set(module.OperatorCommand.__args__)
    assert kinds == declared
    assert set(TABLE) == set(COMMANDS)


@pytest.mark.parametrize("batch", [(SwitchSource("browser"), SetMode("continuous")),
                                   (Record("start", "pick"), EStop("the test"))])
def test_a_source_switch_or_a_recording_comes_alone(session, batch):
    sender = _prepare(session, "in control", "viewer")
    before = _state(session)
    with pytest.raises(InvalidInputError, match="in a request of its own"):
        session.apply(batch, sender)
    assert _state(session) == before


@pytest.mark.parametrize("command,message", [
    (lambda: SwitchSource(""), "command 'source' must be a source spec"),
    (lambda: SwitchSource(7), "command 'source' must be a source spec"),
    (lambda: Record("erase"), "unknown record action 'erase'"),
    (lambda: Record("start", None), "'start' needs 'task'"),
])
def test_a_hostile_source_or_record_never_becomes_a_command(command, message):
    with pytest.raises(InvalidInputError, match=message):
        command()


def test_a_reset_leaves_the_robot_holding_until_enable(session):
    sender = _prepare(session, "e-stop latched", "viewer")
    session.apply(ResetEStop(), sender)
    assert _state(session)["enabled"] is False
    session.apply(SetEnabled(True), sender)
    assert _state(session)["enabled"] is True


def test_reset_then_enable_in_one_request_enables(session):
    sender = _prepare(session, "e-stop latched", "viewer")
    session.apply((SetEnabled(True), ResetEStop()), sender)
    assert _state(session)["estop"] is False and _state(session)["enabled"] is True


def test_losing_control_drops_the_deadman_and_tells_the_listeners(session):
    reasons: list[str] = []
    session.on_control_released(reasons.append)
    sender = _prepare(session, "in control", "viewer")
    session.arbiter.release_viewer(1, "viewer #1 disconnected")
    assert _state(session)["enabled"] is False
    assert reasons[-1] == "control released: viewer #1 disconnected"
    assert sender == PageViewer(1)


@pytest.mark.parametrize("command,message", [
    (lambda: SetScale(float("nan")), "scale (K_s) must be a finite number"),
    (lambda: SetFramesToPick(0), "frames_to_pick (N) must be an integer in [1, 60]"),
    (lambda: SetMode("fast"), "unknown mode 'fast'"),
    (lambda: SetEnabled("yes"), "command 'enable' must be true or false"),
])
def test_a_hostile_value_never_becomes_a_command(command, message):
    with pytest.raises(InvalidInputError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]")):
        command()


def test_an_unknown_viewer_may_stop_but_not_take_control(session):
    _prepare(session, "deadman off", "viewer")
    with pytest.raises(REFUSED):
        session.apply(TakeControl(), PageViewer(None))
    session.apply(EStop("viewer #9"), PageViewer(None))
    assert _state(session)["estop"] is True


def test_the_rules_and_the_session_load_without_viser_or_tornado():
    code = ("import sys, app.teleop.session; "
            "print(sorted(m for m in ('viser', 'tornado') if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, cwd=str(Path(__file__).resolve().parents[2]))
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"
