"""The perception and gesture stages of the teleop loop, as the worker calls them.

:class:`LazyTracker` loads the hand models on the first real frame; :class:`GestureAdapter`
puts the Commander behind a lock (the worker steps it, the page changes its settings).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from app.config import PipelineConfig
from app.geometry.profile import CalibrationProfile
from app.gestures.commander import Commander
from app.gestures.config import CommanderConfig
from app.types import Hand

if TYPE_CHECKING:
    from app.perception import HandTracker


class LazyTracker:
    """A :class:`app.perception.HandTracker` built on first use, so the demo starts without
    loading the models and a real source loads them once."""

    def __init__(self, config: PipelineConfig) -> None:
        self._config = config
        self._tracker: HandTracker | None = None
        self._lock = threading.Lock()

    def _get(self) -> HandTracker:
        with self._lock:
            if self._tracker is None:
                from app.perception import HandTracker

                c = self._config
                self._tracker = HandTracker(model=c.model, device=c.device,
                                            max_hands=c.max_hands, backend=c.backend)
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


def make_commander(profile: CalibrationProfile) -> GestureAdapter:
    """The paper's discrete mode with N = 7 and the robust classifier."""
    return GestureAdapter(Commander(CommanderConfig(), K=profile.camera.K))
