"""The adapters of app.teleop.robot_port, with fake controllers (no robot model, no threads of
their own)."""

from __future__ import annotations

import threading
from types import SimpleNamespace

import numpy as np

from app.teleop.robot_port import RobotAdapter


class _RecordingController:
    """Records set_target / release; ``during_set_target`` runs inside set_target."""

    def __init__(self) -> None:
        self.calls: list[str] = []
        self.during_set_target = None
        self.estop_latch = SimpleNamespace(engaged=False)
        self.state = SimpleNamespace(ik_q=None, q=np.zeros(7), ik_error_m=float("nan"),
                                     reached=False, clipped=False)

    def set_target(self, p_R) -> None:
        if self.during_set_target is not None:
            self.during_set_target()
        self.calls.append("set_target")

    def hold(self) -> None:
        self.calls.append("release")


def test_deadman_released_during_set_target_still_releases_the_target():
    """The deadman dropped (UI thread) while the worker hands a target to the controller
    must leave the robot released, not following the target sent at that moment."""
    controller = _RecordingController()
    adapter = RobotAdapter(controller, enabled=True)
    adapter.set_target(np.zeros(3), 0.0)  # following since the previous frame
    releaser = threading.Thread(target=adapter.set_enabled, args=(False,))

    def release_meanwhile() -> None:
        releaser.start()
        releaser.join(timeout=0.3)  # with the adapter's lock it waits until we return

    controller.during_set_target = release_meanwhile
    adapter.set_target(np.zeros(3), 0.033)
    releaser.join(timeout=5.0)
    assert not adapter.enabled
    assert controller.calls[-1] == "release", controller.calls


def test_first_send_after_is_the_earliest_send_not_before_the_time():
    from app.teleop.robot_port import TimedBridge

    bridge = TimedBridge(SimpleNamespace(send=lambda q, qd: None), history=8)
    bridge._sends.extend([1.0, 2.0, 3.0, 4.0])
    assert bridge.first_send_after(2.5) == 3.0
    assert bridge.first_send_after(2.0) == 2.0
    assert bridge.first_send_after(0.0) == 1.0
    assert bridge.first_send_after(4.5) is None


def test_control_is_released_once_however_many_threads_see_it_lapse():
    """Threads that find the HTTP lease lapsed at the same time release it once, and a
    viewer that took control meanwhile keeps it."""
    import time

    from app.teleop.control_arbiter import ControlArbiter

    released = []
    arbiter = ControlArbiter(0.05, released.append)
    assert arbiter.take_http() is not None
    time.sleep(0.1)  # time passing: the 0.05 s lease lapses, unseen until the threads look
    threads = [threading.Thread(target=lambda: arbiter.holder) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(released) == 1, released
    assert arbiter.take_viewer(3)
    arbiter.release_viewer(4, "another viewer left")
    assert arbiter.is_viewer_controller(3) and len(released) == 1
    arbiter.release_viewer(3, "viewer 3 left")
    assert arbiter.holder is None and len(released) == 2
