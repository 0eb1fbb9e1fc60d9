"""Debouncing of per-frame gestures: k frames to enter, m frames to leave."""

from __future__ import annotations

from app.gestures.config import DebounceConfig
from app.types import Gesture


class Debouncer:
    """Turns a flickering per-frame gesture into a stable one.

    A gesture is reported once it has been seen in ``enter_frames`` (k) consecutive frames.
    A reported gesture stays reported through glitches shorter than ``leave_frames`` (m)
    frames; after m consecutive frames of anything else it is dropped, to NONE, or straight
    to the new gesture if that one has already been seen k times in a row.
    ``DebounceConfig(1, 1)`` passes every frame through unchanged.
    """

    def __init__(self, config: DebounceConfig | None = None) -> None:
        self.config = config or DebounceConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the history: the stable gesture is NONE."""
        self._stable = Gesture.NONE
        self._candidate = Gesture.NONE
        self._run = 0
        self._misses = 0

    @property
    def stable(self) -> Gesture:
        """The gesture reported by the last :meth:`update`."""
        return self._stable

    def update(self, raw: Gesture) -> Gesture:
        """Feed one frame's gesture; returns the debounced gesture."""
        if raw is self._candidate:
            self._run += 1
        else:
            self._candidate, self._run = raw, 1
        if raw is self._stable:
            self._misses = 0
            return self._stable
        self._misses += 1
        if self._run >= self.config.enter_frames and raw is not Gesture.NONE:
            self._stable, self._misses = raw, 0
        elif self._misses >= self.config.leave_frames:
            self._stable, self._misses = Gesture.NONE, 0
        return self._stable
