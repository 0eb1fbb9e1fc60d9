"""app.gestures: from hand skeletons to teleoperation commands.

Gesture logic only: no tracking, no drawing, no robot. Per frame,
``Commander.update(hands, timestamp_s) -> Command``; the pieces are usable alone.
"""

from __future__ import annotations

from app.gestures.classifier import FingerState, GestureClassifier
from app.gestures.command import Command
from app.gestures.commander import Commander
from app.gestures.config import (
    ClassifierConfig,
    CommanderConfig,
    DebounceConfig,
    DepthConfig,
    OneEuroConfig,
)
from app.gestures.debounce import Debouncer
from app.gestures.depth import DepthAxis, HandPosition, hand_position
from app.gestures.finger_states import HandFeatures, hand_features, hand_points
from app.gestures.one_euro import OneEuroFilter
from app.gestures.paper_rules import PaperRules
from app.gestures.selection import select_hand

__all__ = [
    "ClassifierConfig",
    "Command",
    "Commander",
    "CommanderConfig",
    "DebounceConfig",
    "Debouncer",
    "DepthAxis",
    "DepthConfig",
    "FingerState",
    "GestureClassifier",
    "HandFeatures",
    "HandPosition",
    "OneEuroConfig",
    "OneEuroFilter",
    "PaperRules",
    "hand_features",
    "hand_points",
    "hand_position",
    "select_hand",
]
