"""Hand perception: MediaPipe Hands' models in torch, the tracker and its overlay.

>>> tracker = HandTracker(model="full", device="auto", max_hands=2)
>>> hands = tracker.process(frame_bgr)          # video; tracker.detect(image) for photos
>>> overlay = draw_hands(frame_bgr, hands)

Importing this package sets ``OMP_WAIT_POLICY=PASSIVE`` unless the environment already
sets it, before torch is loaded (only :mod:`app.perception` imports torch). With the default
policy, torch's idle OpenMP threads spin; on a 2-core machine that is also busy with other
work they take the cores from the thread with work to do, and the landmark model went from
11 ms to 89-265 ms a call in our measurements (LiteRT, with its own thread pool, stayed at
9-16 ms). Sleeping idle threads keep it at 11-14 ms under the same load.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from app.perception.drawing import FINGER_COLORS_BGR, PALM_COLOR_BGR, draw_hands  # noqa: E402
from app.perception.tracker import STAGES, HandTracker, TrackerConfig  # noqa: E402
from app.perception.validation import check_image  # noqa: E402

__all__ = [
    "FINGER_COLORS_BGR",
    "PALM_COLOR_BGR",
    "STAGES",
    "HandTracker",
    "TrackerConfig",
    "check_image",
    "draw_hands",
]
