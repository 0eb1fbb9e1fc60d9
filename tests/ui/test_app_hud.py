"""The HUD and the safety bar's words, from snapshots (no browser)."""

from __future__ import annotations

import re

import numpy as np

from app.seam.snapshot import GestureReport, RobotView, StateSnapshot
from app.teleop.control_arbiter import Controller
from app.types import Frame, Gesture
from app.ui.page.hud import ROW_HEIGHT_PX, Hud, RateSmoother
from app.ui.page.safety_bar import bar_state, chip_html


def test_bunched_frames_give_a_steady_rate() -> None:
    """Frames that arrive in pairs (0 ms, then 66 ms apart: 30 fps on average) must not
    make the HUD jump between 0 and huge values."""
    rate, t, shown = RateSmoother(), 0.0, []
    for k in range(120):
        t += 0.0005 if k % 2 else 0.0662
        rate.add(t)
        shown.append(rate.fps(t))
    late = np.array(shown[40:])
    assert np.all((late > 24) & (late < 36)), (late.min(), late.max())
    assert rate.fps(t + 2.0) < 1.0, "a stopped source must read ~0 fps"


def _snap(seq: int, **robot) -> StateSnapshot:
    frame = Frame(image_bgr=np.zeros((48, 64, 3), np.uint8), timestamp_s=seq * 0.03,
                  index=seq, source="demo")
    return StateSnapshot(seq=seq, time_s=seq * 0.03, frame=frame, source="demo",
                         gesture=GestureReport(gesture=Gesture.PINCH, gripper_closed=True,
                                               status="gripper toggled"),
                         robot=RobotView(**robot),
                         latencies_ms={"capture": 2.0, "perception": 20.0, "gestures": 1.0,
                                       "mapping": 0.5, "handover": 0.5, "send": 6.0})


def test_hud_rows_are_fixed_in_number_and_height_and_speak_plainly() -> None:
    hud = Hud()
    htmls = []
    for seq, reason in ((1, ""), (2, "a much longer reason " * 8), (3, "x")):
        snap = _snap(seq, enabled=True, holding=bool(reason), reason=reason)
        hud.add(snap)
        htmls.append(hud.html(snap, snap.time_s))
    for html in htmls:
        rows = re.findall(r'<div title="[^"]*" style="height:(\d+)px;', html)
        assert rows == [str(ROW_HEIGHT_PX)] * 6
        assert "nowrap" in html and "K_s (W per H)" not in html and "clipped" not in html
    assert "Gripper</b>closed" in htmls[0]
    assert "30 ms" in htmls[-1] and "hf-sparkline" in htmls[-1]
    assert hud.latency_history_ms == [30.0, 30.0, 30.0]
    assert _snap(1).to_json()["gripper"] == {"closed": True}
    assert _snap(1).to_json()["end_to_end_ms"] == 30.0


def test_the_chip_and_the_control_line_for_each_state() -> None:
    me, other = 3, Controller("viser", "5", 0.0)
    live = bar_state(RobotView(enabled=True, holding=False), None, me)
    assert live.chip == "LIVE" and live.can_take and not live.in_control
    assert live.control.startswith("Nobody in control")
    hold = bar_state(RobotView(enabled=True, holding=True, reason="no hand"), other, me)
    assert hold.chip == "HOLD" and hold.detail == "no hand"
    assert hold.control == "Viewing — viewer #5 has control" and not hold.can_take
    off = bar_state(RobotView(enabled=False), Controller("viser", "3", 0.0), me)
    assert off.chip == "DISABLED" and off.in_control and off.control == "You are in control"
    stop = bar_state(RobotView(enabled=True, estop=True,
                               reason="e-stop pressed by viewer #5"), other, me)
    assert stop.chip == "E-STOP LATCHED" and "by viewer #5" in stop.detail
    assert "#c81e1e" in chip_html(stop) and "width:124px" in chip_html(stop)
    # the one who pressed it reads "you"; another viewer (#35 is not #3) reads the number
    mine = bar_state(RobotView(estop=True, reason="e-stop pressed by viewer #3"), other, me)
    assert mine.detail == "pressed by you · Reset e-stop to clear"
    theirs = bar_state(RobotView(estop=True, reason="e-stop pressed by viewer #35"), other, me)
    assert "pressed by viewer #35" in theirs.detail
