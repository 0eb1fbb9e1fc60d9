"""Where the operator's fingertip has been lately, for step 4 of the wizard.

The targets the robot gets come from the index fingertip (keypoint 8), not the middle of
the hand, and a working hand moves: the demo operator's visits four points in 14 s. One
instant's position is a poor place to centre W on, and one instant's "outside W"
flickers. This keeps the fingertips of the last ``WINDOW_S``: step 4 centres W on the
middle of their range (``app.geometry.calibration_session.centred_offset``) and judges
"most targets would be clipped" on the share of them that map outside W.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable

import numpy as np

from app.types import INDEX_TIP

WINDOW_S = 15.0
"""How far back the history reaches [s]: a few seconds of a hand working over its area
(or held still over its middle)."""


class HandHistory:
    """Index fingertips [px] with their monotonic times [s], the last ``window_s`` kept."""

    def __init__(self, window_s: float = WINDOW_S) -> None:
        self._window_s = window_s
        self._lock = threading.Lock()  # the live view's thread adds, GUI callbacks read
        self._items: deque[tuple[float, np.ndarray]] = deque()

    def add(self, hand_px: np.ndarray, now_s: float) -> None:
        """Record the fingertip of the hand keypoints (21, 2) [px] seen at ``now_s`` [s]
        (anything but 21 finite keypoints is left out)."""
        hand = np.asarray(hand_px, float).reshape(-1, 2)
        if len(hand) <= INDEX_TIP or not np.all(np.isfinite(hand[INDEX_TIP])):
            return
        with self._lock:
            self._items.append((now_s, hand[INDEX_TIP].copy()))
            self._drop_before(now_s - self._window_s)

    def _drop_before(self, oldest_s: float) -> None:
        while self._items and self._items[0][0] < oldest_s:
            self._items.popleft()

    def fingertips(self, now_s: float) -> np.ndarray:
        """The fingertips (M, 2) [px] of the last ``window_s`` before ``now_s``."""
        with self._lock:
            self._drop_before(now_s - self._window_s)
            return np.array([c for _, c in self._items], float).reshape(-1, 2)

    def span_s(self, now_s: float) -> float:
        """How long the kept fingertips cover [s] (0 with fewer than two)."""
        with self._lock:
            self._drop_before(now_s - self._window_s)
            return self._items[-1][0] - self._items[0][0] if len(self._items) > 1 else 0.0

    def share_outside(self, to_workspace: Callable[[np.ndarray], np.ndarray],
                      size_w: tuple[float, float], now_s: float) -> tuple[int, int]:
        """(outside, of): how many of the window's fingertips ``to_workspace`` (pixels →
        W [m]) puts outside W's ``size_w`` [m], and of how many."""
        tips = self.fingertips(now_s)
        if len(tips) == 0:
            return 0, 0
        w = to_workspace(tips)
        inside = np.all((w >= 0.0) & (w <= np.asarray(size_w, float)), axis=1)
        return int(np.count_nonzero(~inside)), len(tips)
