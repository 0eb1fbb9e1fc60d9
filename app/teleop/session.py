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
from app.errors import HandsFreeError, RobotError
from app.geometry.mapper import HandMapper
from app.geometry.profile import CalibrationProfile
from app.robot import RobotController, RobotModel, Workspace
from app.seam.commands import OperatorCommand, Record, SaveCalibration, Sender
from app.seam.snapshot import StateSnapshot
from app.sim.demo_source import DemoSource
from app.sources import FrameRecorder, FrameSource
from app.teleop.control_arbiter import ControlArbiter
from app.teleop.loop import Pipeline
from app.teleop.openers import open_app_source, open_bridge
from app.teleop.operator import Teleop, robot_config_for
from app.teleop.ports import Stages
from app.teleop.robot_port import RobotAdapter, TimedBridge
from app.teleop.rules import CommandRules
from app.teleop.stages import LazyTracker, make_commander

if TYPE_CHECKING:
    from app.physics.bridge import MujocoBridge
    from app.physics.pick_place import PickPlacePort
    from app.physics.recording import SceneRecording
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
        bridge = open_bridge(config, robot_cfg)
        self.physics: MujocoBridge | None = bridge if config.bridge == "mujoco" else None  # type: ignore[assignment]
        """The physics scene's bridge with ``--bridge mujoco``, else None."""
        self.scene_note: str | None = None
        """Physics only: why the table is not yet on the profile's W, or None."""
        self._table_wanted: Workspace | None = None
        """Physics: W the table moves to at the next episode (a recalibration waits)."""
        self.bridge = TimedBridge(bridge)
        self.controller = RobotController.for_robot(robot_cfg, self.bridge)
        self.mapper = HandMapper(profile)
        self.gestures = make_commander(profile)
        # the robot moves only while someone holds control with Enable on (the sim too)
        self.robot = RobotAdapter(self.controller, enabled=False, bridge=self.bridge)
        self.teleop = Teleop(self.mapper, self.gestures, self.robot)
        self._released: list[Callable[[str], None]] = []
        self._switched: list[Callable[[FrameSource], None]] = []
        self.arbiter = ControlArbiter(config.server.control_lease_s, self._control_released)
        self.rules = CommandRules(self.teleop, self.arbiter, self)
        self.gate = self.rules.gate
        """Who may do what; the page asks ``gate.viewer_may(client_id, action)``."""
        port, stage, self.pick_place = self._pick_and_place()
        src = source if source is not None else self._open_source(config.source.spec)
        stages = Stages(tracker if tracker is not None else LazyTracker(config.pipeline),
                        stage, self.mapper, port)
        self.pipeline = Pipeline(src, stages, config.pipeline)
        self.frame_recorder: FrameRecorder | None = None
        self.episode_recorder: Recorder | None = None  # with --dataset / --mcap, built by start()
        self.scene_recording: SceneRecording | None = None  # physics + --dataset

    def _pick_and_place(self) -> tuple[Any, Any, PickPlacePort | None]:
        """With the physics: the pipeline's robot port and gesture stage go through
        pick-and-place by gesture (``app.physics.pick_place``)."""
        if self.physics is None:
            return self.robot, self.gestures, None
        from app.physics.pick_place import ObservedGestures, PickPlacePort

        pick_place = PickPlacePort(self.robot, self.physics)
        return pick_place, ObservedGestures(self.gestures, pick_place.on_command), pick_place

    def _open_source(self, spec: str) -> FrameSource:
        """``spec``'s source; with the physics, ``demo`` is the scripted operator doing the
        task (``app.physics.scripted_operator``) instead of the demo's four points."""
        if self.physics is None or spec != "demo":
            return open_app_source(spec, self.config.source)
        from app.physics.scripted_operator import OperatorView, PickPlaceOperatorSource

        def busy() -> bool:
            return self.pick_place is not None and self.pick_place.state().action is not None

        def tool_W() -> np.ndarray:
            return self.controller.workspace.to_workspace(np.asarray(self.robot.view().tool_R))

        physics = self.physics
        return PickPlaceOperatorSource(self.config.source, self.mapper,
                                       OperatorView(physics.state, busy, tool_W),
                                       on_done=self.new_episode)

    def new_episode(self, seed: int | None = None) -> None:
        """Physics only: the robot holds, the scene resets (objects drawn from the next
        seed, or ``seed``), any grasp or release is forgotten."""
        if self.physics is None or self.pick_place is None:
            return
        if self._table_wanted is not None:          # a recalibration waited for this
            self._rebuild_table(self._table_wanted, seed)
            return
        self.robot.hold("new episode: the scene was reset")
        self.pick_place.new_episode()
        self.physics.new_episode(seed)

    def physical(self, snap: StateSnapshot) -> StateSnapshot:
        """``snap`` as the physics has it (``--bridge mujoco``): the arm at its simulated
        joints, the gripper as the fingers are commanded, the gesture status with the
        pick-and-place phase (the page and its HUD show these)."""
        if self.physics is None or self.pick_place is None:
            return snap
        from dataclasses import replace

        state = self.physics.state()
        phase = self.pick_place.state().phase
        status = snap.gesture.status if phase == "idle" else f"{phase} · {snap.gesture.status}"
        # to 0.1 mrad: a resting arm shows the same joints, and the page skips its FK
        return replace(snap, robot=replace(snap.robot, q=np.round(state.arm_q, 4)),
                       gesture=replace(snap.gesture, gripper_closed=state.gripper_closed,
                                       status=status))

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
        scene = None
        if self.physics is not None and c.dataset is not None:
            from app.physics.recording import SceneRecording

            self.scene_recording = SceneRecording(self.physics)
            scene = self.scene_recording.sample
        self.episode_recorder = make_recorder(
            c.dataset, c.dataset_repo_id, c.mcap, c.source.fps,
            lambda: self.controller.state.measured_q,
            AutoSplit(c.record_split_on_fist, c.record_max_episode_s), scene=scene)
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
        if self.scene_recording is not None:
            self.scene_recording.stop()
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

    def on_source_switched(self, callback: Callable[[FrameSource], None]) -> None:
        """Call ``callback(source)`` after the pipeline switched to ``source``."""
        self._switched.append(callback)

    def switch_source(self, spec: str) -> FrameSource:
        """Open ``spec`` and feed the pipeline from it (raises when it cannot be opened).
        An operator's switch comes through :meth:`apply` (``SwitchSource``)."""
        source = self._open_source(spec)
        self.pipeline.switch_source(source)
        for callback in list(self._switched):
            callback(source)
        return source

    def record(self, command: Record) -> dict[str, Any]:
        """Run ``command`` on the episode recorder (``--dataset``); returns its status.
        An operator's comes through :meth:`apply`."""
        from app.record.commands import apply_record

        return apply_record(self.episode_recorder, command)

    def switch_profile(self, profile: CalibrationProfile) -> None:
        """The calibration wizard saved ``profile``: new mapping from the next frame on, the
        robot holds; nothing restarts. With the physics the table follows the new W
        (:meth:`_follow_table`)."""
        self.teleop.switch_profile(profile, self.robot_model.config)
        if self.physics is not None:
            self._follow_table(profile)

    def _follow_table(self, profile: CalibrationProfile) -> None:
        """Physics only: rebuild the table (its top = the profile's W) with the objects and
        the bin re-placed on it, as a new episode, the robot held. Not while the gripper
        holds an object or a grasp or release runs: then :attr:`scene_note` says the table
        moves at the next episode (*New episode*, or the scripted operator's next)."""
        from app.teleop.operator import workspace_for

        assert self.physics is not None and self.pick_place is not None
        new = Workspace(workspace_for(self.robot_model.config, profile))
        pending = self.physics.pending_scene
        built = (pending if pending is not None else self.physics.world.scene).workspace
        if np.allclose(new.T_robot_workspace, built.T_robot_workspace, atol=1e-6) \
                and new.size_m == built.size_m:
            self._table_wanted = None
            self.scene_note = None
            return
        held = self.physics.state().grasped
        if held is None and self.pick_place.state().action is None:
            self._rebuild_table(new)
            return
        self._table_wanted = new
        what = f"holds the {held.replace('_', ' ')}" if held else "is grasping or releasing"
        self.scene_note = (f"W was recalibrated while the gripper {what}: the table moves "
                           "to the new W at the next episode (press New episode)")

    def _rebuild_table(self, workspace: Workspace, seed: int | None = None) -> None:
        """Physics only: the robot holds (whatever the targets) while the scene is built on
        ``workspace`` (W in R) and until the physics thread steps it, as a new episode
        (drawn from ``seed``, the next seed by default)."""
        from app.physics.scene import build_scene
        from app.robot.description import cached_mjcf

        assert self.physics is not None and self.pick_place is not None
        self.pick_place.pause("the table is being rebuilt on the recalibrated W")
        try:
            scene = build_scene(cached_mjcf(self.robot_model.config.name), workspace,
                                self.physics.world.scene.config)
        except RobotError as exc:
            self.pick_place.resume()
            self.scene_note = (f"the table could not be rebuilt on the new W ({exc}); it "
                               "stays at the old W until the app is restarted")
            return
        self.pick_place.new_episode()
        self.physics.replace_scene(scene, seed, taken=self.pick_place.resume)
        self._table_wanted = None
        self.scene_note = None

    def save_profile(self, command: SaveCalibration) -> None:
        """Write the command's profile to its path, then switch to it
        (:meth:`switch_profile`); a failed write switches nothing. An operator's save
        comes through :meth:`apply`."""
        try:
            command.profile.save(command.path)
        except (HandsFreeError, OSError) as exc:
            raise HandsFreeError(f"could not write {command.path}: {exc}; the active "
                                 "profile is unchanged") from exc
        try:
            self.switch_profile(command.profile)
        except HandsFreeError as exc:
            raise HandsFreeError(f"saved to {command.path}, but the app could not switch "
                                 f"to it: {exc}; it still uses the previous profile") from exc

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
