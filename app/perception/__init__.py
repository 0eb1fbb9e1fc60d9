"""Hand perception: MediaPipe Hands' models in torch, the tracker and its overlay.

>>> tracker = HandTracker(model="full", device="auto", max_hands=2)
>>> hands = tracker.process(frame_bgr)          # video; tracker.detect(image) for photos
>>> overlay = draw_hands(frame_bgr, hands)

The models run on OpenVINO on the CPU by default, torch on CUDA when there is a GPU
(``backend="auto"``; see :mod:`app.perception.runtime`). Torch's OpenMP threads are set to
sleep when idle by :mod:`app` (see its docstring).
"""

from __future__ import annotations

from app.images import check_image
from app.perception.drawing import FINGER_COLORS_BGR, PALM_COLOR_BGR, draw_hands
from app.perception.tracker import STAGES, HandTracker, TrackerConfig

__all__ = [
    "FINGER_COLORS_BGR",
    "PALM_COLOR_BGR",
    "STAGES",
    "HandTracker",
    "TrackerConfig",
    "check_image",
    "draw_hands",
]
