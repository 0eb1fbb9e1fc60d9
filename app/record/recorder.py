"""The recorder: the pipeline's published snapshots in, episodes and MCAP out, off the
frame path.

:meth:`Recorder.on_snapshot` is the pipeline listener: it only reads the (immutable)
snapshot and offers it to a :class:`WriteQueue`; building samples, encoding video and
JPEG, writing parquet and MCAP all happen on its worker thread. When the worker falls
behind, frames are dropped from the recording and counted (``EpisodeStatus.dropped``),
never waited for.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from app.errors import ConfigError
from app.record.episode import EpisodeModel, EpisodeStatus
from app.record.sample import SceneSample, sample_of
from app.seam.snapshot import StateSnapshot
from app.types import Gesture
from app.write_queue import WriteQueue

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AutoSplit:
    """When an episode ends by itself.

    on_fist: a FIST (the stop gesture) ends and saves the episode.
    max_length_s: an episode whose frames span this long [s] of capture time is saved and
        the next begins with the same task (None: no limit).
    """

    on_fist: bool = False
    max_length_s: float | None = None


class Recorder:
    """Episodes into ``dataset`` (a :class:`LeRobotWriter`), every frame into ``mcap``.

    measured_q: returns the bridge's measured joints (n,) [rad] or None; called in the
        pipeline thread, so it must be cheap (a property read).
    max_frames: frames waiting for the writer at most.
    scene: returns the physics scene's :class:`~app.record.sample.SceneSample` of now, or
        None (no physics); called in the pipeline thread, so it must be cheap.
    """

    def __init__(self, dataset=None, mcap=None,
                 measured_q: Callable[[], np.ndarray | None] = lambda: None,
                 max_frames: int = 64, auto: AutoSplit | None = None,
                 scene: Callable[[], SceneSample | None] = lambda: None) -> None:
        self.dataset = dataset
        self.mcap = mcap
        self.auto = auto or AutoSplit()
        self._measured_q = measured_q
        self._scene = scene
        self.model = EpisodeModel(0 if dataset is None else dataset.total_episodes)
        self._last_frame: tuple[str, int] | None = None
        self._last_gesture = Gesture.NONE
        self._episode_t0_s: float | None = None  # capture time of the episode's first frame
        self._begins = 0        # episodes begun (the API thread counts)
        self._begun = 0         # "begin" items the writer handled (its thread counts)
        self._lost: str | None = None  # why the writer's current episode was lost
        self._queue = WriteQueue(self._handle, self._failed, max_frames)

    @property
    def status(self) -> EpisodeStatus:
        return self.model.status

    # -- episode commands (page, API) ----------------------------------------------------
    def start(self, task: str) -> EpisodeStatus:
        """Begin an episode of ``task`` (needs a dataset)."""
        if self.dataset is None:
            raise ConfigError("no dataset to record into: start with --dataset DIR")
        self.dataset.check_space()
        status = self.model.start(task)
        self.model.set_error("")
        self._episode_t0_s = None
        self._begins += 1
        self._queue.control(("begin", status.task))
        return status

    def stop(self) -> EpisodeStatus:
        """End the episode and save it."""
        status = self.model.stop()
        self._queue.control(("save",))
        return status

    def discard(self) -> EpisodeStatus:
        """End the episode and remove every trace of it."""
        status = self.model.discard()
        self._queue.control(("discard",))
        return status

    def drain(self, timeout_s: float = 30.0) -> bool:
        """Wait until what is queued is written (tests, shutdown)."""
        return self._queue.drain(timeout_s)

    def close(self) -> None:
        """Shut down cleanly: an episode still open is saved like a *Stop & save* (nothing
        recorded is lost on a clean stop: Ctrl-C, SIGTERM, ``app.stop``); finish the MCAP
        file; return once everything queued is written."""
        if self.model.status.recording:
            self.stop()
        self._queue.control(("close",))
        self._queue.close()

    # -- the pipeline listener -----------------------------------------------------------
    def on_snapshot(self, snap: StateSnapshot) -> None:
        """Called by the pipeline after each snapshot; returns at once."""
        frame = snap.frame
        if frame is None or snap.errors:
            return
        key = (frame.source, frame.index)
        if key == self._last_frame:
            return
        self._last_frame = key
        status = self.model.status
        if status.recording:
            self._auto_split(snap, status)
            status = self.model.status
        if not status.recording and self.mcap is None:
            return
        item = ("frame", snap, self._measured_q(), status.recording, self._scene())
        if self._queue.offer(item):
            if status.recording:
                self.model.count_frame()
        elif status.recording or self.mcap is not None:
            self.model.count_drop()

    def _auto_split(self, snap: StateSnapshot, status: EpisodeStatus) -> None:
        """FIST onset: save. Length (capture time since the episode's first frame) reached:
        save and begin the next episode with the same task (this frame opens it)."""
        if snap.frame is None:
            return
        gesture = snap.gesture.gesture
        fist_now = gesture is Gesture.FIST and self._last_gesture is not Gesture.FIST
        self._last_gesture = gesture
        t_s = snap.frame.timestamp_s
        if self._episode_t0_s is None:
            self._episode_t0_s = t_s
        if self.auto.on_fist and fist_now and status.frames > 0:
            self.stop()
        elif self.auto.max_length_s is not None and \
                t_s - self._episode_t0_s >= self.auto.max_length_s:
            self.stop()
            self.start(status.task)
            self._episode_t0_s = t_s

    # -- the worker thread ---------------------------------------------------------------
    def _handle(self, item: tuple) -> None:
        try:
            self._write(item)
        except Exception as exc:  # noqa: BLE001 - the episode is dropped, the recorder goes on
            self._lose_episode(item[0], exc)

    def _write(self, item: tuple) -> None:
        kind = item[0]
        if kind == "frame":
            _, snap, measured, to_dataset, scene = item
            sample = sample_of(snap, measured, snap.gesture.gripper_closed,
                               with_hud=self.mcap is not None)
            if sample is None:
                return
            sample = replace(sample, scene=scene)
            if to_dataset and self.dataset is not None and self.dataset.recording:
                self.dataset.add(sample)
            if self.mcap is not None:
                self.mcap.add(sample)
        elif kind == "begin":
            self._begun += 1
            self._lost = None
            self.dataset.begin(item[1])
        elif kind == "save":
            if self._lost is not None and not self.dataset.recording:
                # its Stop & save counted an episode that was lost
                message, self._lost = self._lost, None
                self.model.failed(message, self.dataset.total_episodes, was_saved=True,
                                  ends_recording=False)
                return
            saved = self.dataset.save()
            if saved is not None:
                _log.info("saved episode %d (%d frames, %.1f s): %s", saved.episode_index,
                          saved.frames, saved.duration_s, saved.task)
        elif kind == "discard":
            self.dataset.discard()
        elif kind == "close" and self.mcap is not None:
            self.mcap.close()

    def _lose_episode(self, kind: str, exc: Exception) -> None:
        """A write failed: drop the writer's episode (the dataset stays as after its last
        save), say what happened, and let the next episode record."""
        message = f"recording failed, the episode was not saved: {type(exc).__name__}: {exc}"
        _log.error(message)
        if self.dataset is None:
            self.model.set_error(message)
            return
        lost = self.dataset.recording or kind in ("begin", "save")
        self.dataset.discard()  # never raises
        if kind == "save":
            self.model.failed(message, self.dataset.total_episodes, was_saved=True,
                              ends_recording=False)
        elif lost and self._begun == self._begins and self.model.status.recording:
            self.model.failed(message, self.dataset.total_episodes, was_saved=False,
                              ends_recording=True)
        else:
            # the lost episode's Stop & save (or Discard) is still queued: it says so
            self._lost = message if lost else None
            self.model.set_error(message)

    def _failed(self, exc: Exception) -> None:
        """The queue's last resort (a failure outside :meth:`_handle`)."""
        message = f"recording failed: {type(exc).__name__}: {exc}"
        _log.error(message)
        self.model.set_error(message)
