"""The teleop loop with its robot, assembled from the app's settings, without any page.

:class:`TeleopSession` builds the robot bridge and controller, the calibration chain, the
commander and the :class:`~app.teleop.loop.Pipeline`, and owns what happens to them when
the operator switches the source or the profile, loses control, or the wizard moves the arm.
With ``--dataset`` / ``--mcap`` it also runs the episode recorder (``app.record``), fed by the
pipeline's snapshots off the frame path.
The page (``app.ui.teleop_app``) draws a session's state and turns page events into calls.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from app.config import AppConfig
from app.geometry.mapper import HandMapper
from app.geometry.profile import CalibrationProfile
from app.robot import RobotController, RobotModel
from app.seam.commands import OperatorCommand, Sender
from app.seam.snapshot import StateSnapshot
from app.sim.demo_source import DemoSource
from app.sources import FrameRecorder, FrameSource
from app.teleop.control_arbiter import ControlArbiter
from app.teleop.loop import Pipeline
from app.teleop.openers import open_app_source, open_bridge
from app.teleop.operator import Teleop, robot_config_for
from app.teleop.robot_port import RobotAdapter, TimedBridge
from app.teleop.rules import CommandRules
from app.teleop.stages import LazyTracker, make_commander

if TYPE_CHECKING:
    from app.record.recorder import Recorder


class TeleopSession:
    """Robot loop and pipeline of one ``handsfree serve``.

    config: the app's settings.
    source: a frame source to use instead of ``config.source.spec`` (tests, benchmarks).
    tracker: a hand tracker to use instead of the lazily built HandTracker.
    """

    def __init__(self, config: AppConfig, source: FrameSource | None = None,
                 tracker=None) -> None:
        self.config = config
        profile = CalibrationProfile.load(config.profile)
        robot_cfg = robot_config_for(config, profile)
        self.robot_model = RobotModel(robot_cfg)
        self.bridge = TimedBridge(open_bridge(config, robot_cfg))
        self.controller = RobotController.for_robot(robot_cfg, self.bridge)
        self.mapper = HandMapper(profile)
        self.gestures = make_commander(profile)
        # the robot moves only while someone holds control with Enable on (the sim too)
        self.robot = RobotAdapter(self.controller, enabled=False, bridge=self.bridge)
        self.teleop = Teleop(self.mapper, self.gestures, self.robot)
        self._released: list[Callable[[str], None]] = []
        self.arbiter = ControlArbiter(config.server.control_lease_s, self._control_released)
        self.rules = CommandRules(self.teleop, self.arbiter)
        self.gate = self.rules.gate
        """Who may do what; the page asks ``gate.viewer_may(client_id, action)``."""
        src = source if source is not None else open_app_source(config.source.spec,
                                                                       config.source)
        self.pipeline = Pipeline(src, tracker if tracker is not None else
                                 LazyTracker(config.pipeline), self.gestures, self.mapper,
                                 self.robot, config.pipeline)
        self.frame_recorder: FrameRecorder | None = None
        self.episode_recorder: Recorder | None = None  # with --dataset / --mcap, built by start()

    # -- lifecycle -----------------------------------------------------------------------
    def start(self) -> None:
        """Open the episode recorder (a bad ``--dataset`` / ``--mcap`` raises here, before
        anything moves), then start the robot loop and the pipeline (its source with it)."""
        self._start_episodes()
        self.controller.start()
        self.pipeline.start()

    def _start_episodes(self) -> None:
        from app.record.recorder import AutoSplit
        from app.record.setup import make_recorder

        c = self.config
        self.episode_recorder = make_recorder(
            c.dataset, c.dataset_repo_id, c.mcap, c.source.fps,
            lambda: self.controller.state.measured_q,
            AutoSplit(c.record_split_on_fist, c.record_max_episode_s))
        if self.episode_recorder is not None:
            self.pipeline.add_listener(self.episode_recorder.on_snapshot)

    def start_recording(self, folder: Path) -> None:
        """Record every processed frame without errors and its snapshot into ``folder``."""
        recorder = FrameRecorder(folder)
        last = [-1]

        def record(snap: StateSnapshot) -> None:
            if snap.frame is not None and snap.frame.index != last[0] and not snap.errors:
                last[0] = snap.frame.index
                recorder.add(snap.frame, snap.to_json())

        self.frame_recorder = recorder
        self.pipeline.add_listener(record)

    def stop(self) -> None:
        """Stop the pipeline, then the recorders (an episode still open is saved with
        every frame the pipeline published), then the robot loop; the robot holds."""
        self.pipeline.stop()
        if self.frame_recorder is not None:
            self.frame_recorder.close()
        if self.episode_recorder is not None:
            self.episode_recorder.close()
        self.controller.stop()

    # -- what the operator changes -------------------------------------------------------
    def apply(self, commands: OperatorCommand | Sequence[OperatorCommand],
              sender: Sender) -> dict[str, Any]:
        """The one entry of the operator's commands (page, HTTP API, keyboard): who may,
        in which order, what the e-stop overrides (:mod:`app.teleop.rules`); returns the
        settings afterwards. Raises :class:`app.errors.NotInControlError` or
        :class:`app.errors.InvalidInputError` with nothing applied."""
        return self.rules.apply(commands, sender)

    def on_control_released(self, callback: Callable[[str], None]) -> None:
        """Call ``callback(reason)`` after control is released or lost (and the robot
        made to hold)."""
        self._released.append(callback)

    def _control_released(self, reason: str) -> None:
        self.control_lost(reason)
        for callback in list(self._released):
            callback(reason)

    def control_lost(self, reason: str) -> None:
        """Control was released or its client went away: the deadman drops, the robot
        holds until someone takes control and enables it again."""
        self.robot.set_enabled(False)
        self.robot.hold(f"{reason}; take control and tick 'Enable' to move")

    def switch_source(self, spec: str) -> FrameSource:
        """Open ``spec`` and feed the pipeline from it (raises when it cannot be opened)."""
        source = open_app_source(spec, self.config.source)
        self.pipeline.switch_source(source)
        return source

    def switch_profile(self, profile: CalibrationProfile) -> None:
        """The calibration wizard saved ``profile``: new mapping from the next frame on, the
        robot holds; nothing restarts."""
        self.teleop.switch_profile(profile, self.robot_model.config)

    def pause_for_wizard(self) -> bool:
        """The wizard moves the arm: teleoperation lets go (deadman off) so the hand does
        not pull the tool away from the marker being recorded. True when it was enabled."""
        if not self.robot.enabled:
            return False
        self.robot.set_enabled(False)
        return True

    @property
    def demo_source(self) -> DemoSource | None:
        """The running source when it is the simulated operator (the wizard draws boards
        into its image), else None."""
        source = self.pipeline.source
        return source if isinstance(source, DemoSource) else None

    def hand_px(self) -> np.ndarray | None:
        """(21, 2) [px] keypoints of the hand the commander drives, or None."""
        hand = self.pipeline.snapshot().driving_hand
        return None if hand is None else hand.keypoints_px
