"""Where the operator's hand has been lately, for step 4 of the wizard.

The hand that step 4 previews moves (the demo operator's always does), so one instant's
position is a poor place to centre W on, and one instant's "outside W" flickers. This
keeps the hand centres of the last few seconds: step 4 centres W on their median (where
the hand works, which a moment's position is not) and judges "most targets would be
clipped" on the share of them that map outside W.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable

import numpy as np

WINDOW_S = 3.0
"""How far back the history reaches [s]."""


class HandHistory:
    """Hand centres [px] with their monotonic times [s], the last ``window_s`` kept."""

    def __init__(self, window_s: float = WINDOW_S) -> None:
        self._window_s = window_s
        self._lock = threading.Lock()  # the live view's thread adds, GUI callbacks read
        self._items: deque[tuple[float, np.ndarray]] = deque()

    def add(self, hand_px: np.ndarray, now_s: float) -> None:
        """Record the hand (N, 2) [px] seen at ``now_s`` [s]."""
        centre = np.asarray(hand_px, float).reshape(-1, 2).mean(axis=0)
        if not np.all(np.isfinite(centre)):
            return
        with self._lock:
            self._items.append((now_s, centre))
            self._drop_before(now_s - self._window_s)

    def _drop_before(self, oldest_s: float) -> None:
        while self._items and self._items[0][0] < oldest_s:
            self._items.popleft()

    def centres(self, now_s: float) -> np.ndarray:
        """The centres (M, 2) [px] of the last ``window_s`` before ``now_s``."""
        with self._lock:
            self._drop_before(now_s - self._window_s)
            return np.array([c for _, c in self._items], float).reshape(-1, 2)

    def median(self, now_s: float) -> tuple[np.ndarray, int] | None:
        """The median centre [px] of the window and how many it was taken over, or None
        when no hand was seen in it."""
        centres = self.centres(now_s)
        if len(centres) == 0:
            return None
        return np.median(centres, axis=0), len(centres)

    def share_outside(self, to_workspace: Callable[[np.ndarray], np.ndarray],
                      size_w: tuple[float, float], now_s: float) -> tuple[int, int]:
        """(outside, of): how many of the window's centres ``to_workspace`` (pixels →
        W [m]) puts outside W's ``size_w`` [m], and of how many."""
        centres = self.centres(now_s)
        if len(centres) == 0:
            return 0, 0
        w = to_workspace(centres)
        inside = np.all((w >= 0.0) & (w <= np.asarray(size_w, float)), axis=1)
        return int(np.count_nonzero(~inside)), len(centres)
