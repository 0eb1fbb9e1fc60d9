"""Wiring of the real stages: HandTracker, Commander, HandMapper and RobotController.

:class:`Teleop` is the one object the page and the API command; it adapts the packages'
public APIs to the pipeline's stage protocols without re-implementing any of them.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from app.config import AppConfig, PipelineConfig
from app.errors import InvalidInputError, SafetyError
from app.geometry.mapper import HandMapper
from app.geometry.profile import CalibrationProfile
from app.gestures.commander import Commander
from app.gestures.config import CommanderConfig
from app.pipeline import IkReport, RobotView
from app.robot import Mode, RobotConfig, RobotController, Workspace, WorkspaceConfig
from app.types import Hand


class LazyTracker:
    """A :class:`app.perception.HandTracker` built on first use, so the demo starts without
    loading the models and a real source loads them once."""

    def __init__(self, config: PipelineConfig) -> None:
        self._config = config
        self._tracker = None
        self._lock = threading.Lock()

    def _get(self):
        with self._lock:
            if self._tracker is None:
                from app.perception import HandTracker

                c = self._config
                self._tracker = HandTracker(model=c.model, device=c.device,
                                            max_hands=c.max_hands)
            return self._tracker

    def process(self, frame_bgr: np.ndarray) -> list[Hand]:
        return self._get().process(frame_bgr)

    def reset(self) -> None:
        if self._tracker is not None:
            self._tracker.reset()


class GestureAdapter:
    """The Commander behind a lock: the worker steps it, the UI changes its settings."""

    def __init__(self, commander: Commander) -> None:
        self._commander = commander
        self._lock = threading.Lock()

    def update(self, hands: Sequence[Hand], timestamp_s: float):
        with self._lock:
            return self._commander.update(hands, timestamp_s)

    def reset(self) -> None:
        with self._lock:
            self._commander.reset()

    @property
    def commander(self) -> Commander:
        """The commander in use; replacing it takes effect from the next frame."""
        return self._commander

    @commander.setter
    def commander(self, commander: Commander) -> None:
        with self._lock:
            self._commander = commander

    @property
    def mode(self) -> str:
        return self._commander.mode

    @mode.setter
    def mode(self, mode: str) -> None:
        with self._lock:
            self._commander.mode = mode

    @property
    def frames_to_pick(self) -> int:
        return self._commander.frames_to_pick

    @frames_to_pick.setter
    def frames_to_pick(self, n: int) -> None:
        with self._lock:
            self._commander.frames_to_pick = n


class TimedBridge:
    """Wraps a robot bridge and remembers when the last commands were sent
    (``time.monotonic()`` [s]), so the app can report target → command latency."""

    def __init__(self, bridge, history: int = 16) -> None:
        self._bridge = bridge
        self._sends: deque[float] = deque(maxlen=history)

    def keep_history(self, n: int) -> None:
        """Remember the last ``n`` send times (the benchmark keeps them all)."""
        self._sends = deque(self._sends, maxlen=n)

    def send_times(self) -> list[float]:
        """The remembered send times [s], oldest first."""
        return list(self._sends)

    def first_send_after(self, t_s: float) -> float | None:
        """Time [s] of the first command sent at or after ``t_s``, or None (not yet)."""
        first = None
        for t in reversed(list(self._sends)):  # newest first: only the sends after t_s
            if t < t_s:
                break
            first = t
        return first

    def send(self, q: np.ndarray, qd: np.ndarray) -> None:
        self._bridge.send(q, qd)
        self._sends.append(time.monotonic())

    def __getattr__(self, name: str):
        return getattr(self._bridge, name)


class RobotAdapter:
    """:class:`app.pipeline.RobotPort` over :class:`RobotController`, plus the deadman.

    The IK runs in the controller's loop, warm-started every tick; the :class:`IkReport`
    returned by :meth:`set_target` is that loop's newest solution (error, clipping).

    enabled: motion allowed from the start (the deadman is held).

    The worker's :meth:`set_target` and the deadman / :meth:`hold` of the UI and API
    threads run one at a time, so a deadman released while a target is being handed over
    always ends with the target released.
    """

    def __init__(self, controller: RobotController, enabled: bool,
                 bridge: TimedBridge | None = None) -> None:
        self.controller = controller
        self._lock = threading.RLock()
        self._enabled = enabled
        self._reason = "waiting for a target"
        self._bridge = bridge
        self._last_set: float | None = None
        self._send_ms: float | None = None
        self._following = False

    @property
    def enabled(self) -> bool:
        return self._enabled

    def set_enabled(self, enabled: bool) -> None:
        with self._lock:
            self._enabled = enabled
            if not enabled:
                self.hold("deadman released")

    def set_target(self, p_R: np.ndarray, timestamp_s: float) -> IkReport:
        state = self.controller.state
        with self._lock:
            if self._enabled and self.controller.estop_latch.engaged:
                self._enabled = False                # any e-stop drops the deadman
            if not self._enabled:
                self.hold("deadman released: tick 'Enable' to move")
            else:
                try:
                    self._update_send_ms()
                    self.controller.set_target(p_R)
                    self._following = True
                    self._last_set = time.monotonic()
                    self._reason = ""
                except SafetyError as exc:
                    self.hold(str(exc))
        q = state.ik_q if state.ik_q is not None else state.q
        return IkReport(q=np.asarray(q), error_m=float(state.ik_error_m),
                        reachable=bool(state.reached or not np.isfinite(state.ik_error_m)
                                       or state.ik_error_m < 0.01),
                        clipped=bool(state.clipped))

    def hold(self, reason: str) -> None:
        """Stop following the targets this adapter sent. Moves someone else started (the
        calibration wizard's) are left alone; the controller's watchdog still stops them
        when their stream ends."""
        with self._lock:
            self._reason = reason
            if self._following:
                self._following = False
                self.controller.release()

    def _update_send_ms(self) -> None:
        if self._bridge is None or self._last_set is None:
            return
        sent = self._bridge.first_send_after(self._last_set)
        if sent is not None:
            self._send_ms = (sent - self._last_set) * 1e3

    def view(self) -> RobotView:
        self._update_send_ms()
        s = self.controller.state
        moving = s.mode in (Mode.FOLLOW, Mode.HOME)
        reason = (s.estop_reason or "e-stop") if s.estop else (s.error or self._reason)
        return RobotView(joint_names=s.joint_names, q=s.q, tool_R=s.tool_position,
                         target_R=s.target, enabled=self._enabled, estop=s.estop,
                         holding=not moving, reason=reason,
                         send_ms=self._send_ms)


class Teleop:
    """The commands of the page and the API, over the real components.

    mapper: the calibration in use; gestures: the commander; robot: the robot side.
    """

    def __init__(self, mapper: HandMapper, gestures: GestureAdapter, robot: RobotAdapter) -> None:
        self.mapper = mapper
        self.gestures = gestures
        self.robot = robot

    def set_mode(self, mode: str) -> None:
        self.gestures.mode = mode
        self.robot.hold(f"mode changed to {mode}")

    def set_frames_to_pick(self, n: int) -> None:
        self.gestures.frames_to_pick = n

    def set_scale(self, k_s: float) -> None:
        self.mapper.update_workspace_map(scale=k_s)

    def set_enabled(self, enabled: bool) -> None:
        """The deadman; Enable is refused while the e-stop is latched."""
        if enabled and self.robot.controller.estop_latch.engaged:
            raise InvalidInputError("the e-stop is latched: reset it first, then enable")
        if enabled and not self.robot.enabled:
            self.gestures.reset()                    # a fresh arming gesture is needed
        self.robot.set_enabled(enabled)

    def estop(self) -> None:
        """Latch the e-stop, drop the deadman and forget the gestures' picks."""
        self.robot.controller.estop("operator e-stop")
        self.robot.set_enabled(False)
        self.gestures.reset()

    def reset(self) -> None:
        """Release the e-stop; the robot holds until Enable and a fresh arming gesture."""
        self.robot.set_enabled(False)
        self.gestures.reset()
        self.robot.controller.reset()

    def home(self) -> None:
        try:
            self.robot.controller.go_home()
        except SafetyError as exc:
            raise InvalidInputError(str(exc)) from None

    def settings(self) -> dict[str, Any]:
        return {"mode": self.gestures.mode, "frames_to_pick": self.gestures.frames_to_pick,
                "scale": self.mapper.workspace_map.scale, "enabled": self.robot.enabled,
                "estop": self.robot.controller.estop_latch.engaged}

    def switch_profile(self, profile: CalibrationProfile, robot: RobotConfig) -> None:
        """Use ``profile`` from the next frame on (the wizard's save): the robot holds, the
        safety stage clips to the new W, the mapping uses the new chain."""
        self.robot.hold("calibration profile switched")
        self.robot.controller.set_workspace(Workspace(workspace_for(robot, profile)))
        self.mapper.profile = profile


def workspace_for(robot: RobotConfig, profile: CalibrationProfile) -> WorkspaceConfig:
    """The robot's W placed where the profile's W → R fit puts it (same size and limits);
    the description's own W when the fit is not rigid (a similarity fit with scale)."""
    T = np.asarray(profile.robot.T_robot_workspace, dtype=float)
    ws = robot.workspace
    if abs(np.linalg.det(T[:3, :3]) - 1.0) > 1e-6:
        return ws
    return replace(ws, T_robot_workspace=tuple(tuple(float(v) for v in row) for row in T))


def robot_config_for(config: AppConfig, profile: CalibrationProfile) -> RobotConfig:
    """The robot description ``config.robot`` with W from ``profile``."""
    robot = RobotConfig.named(config.robot)
    return robot.with_workspace(workspace_for(robot, profile))


def make_commander(profile: CalibrationProfile) -> GestureAdapter:
    """The paper's discrete mode with N = 7 and the robust classifier."""
    return GestureAdapter(Commander(CommanderConfig(), K=profile.camera.K))
