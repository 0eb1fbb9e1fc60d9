"""Which hand drives the robot when the tracker sees more than one."""

from __future__ import annotations

from collections.abc import Sequence

from app.errors import ConfigError, choices_message
from app.gestures.config import HAND_CHOICES
from app.types import Hand


def select_hand(hands: Sequence[Hand], preference: str = "any") -> Hand | None:
    """The hand that drives (see :func:`select_hand_index`), or None."""
    index = select_hand_index(hands, preference)
    return None if index is None else hands[index]


def select_hand_index(hands: Sequence[Hand], preference: str = "any") -> int | None:
    """Position in ``hands`` of the hand that drives, chosen deterministically.

    preference: "Right" or "Left" (``Hand.handedness`` as MediaPipe labels it) or "any".
        With a side, only hands of that side are candidates. Among candidates the highest
        ``presence`` wins; ties go to the lower ``track_id``, then to the earlier hand in
        ``hands``.
    Returns None when no hand is a candidate.
    """
    if preference not in HAND_CHOICES:
        raise ConfigError(choices_message("hand", preference, HAND_CHOICES))
    candidates = [(i, h) for i, h in enumerate(hands)
                  if preference == "any" or h.handedness == preference]
    if not candidates:
        return None
    return min(candidates, key=lambda c: (-c[1].presence, c[1].track_id, c[0]))[0]


def hand_key(hand: Hand) -> tuple[str, int]:
    """Identity of a hand across frames: (handedness, track_id)."""
    return hand.handedness, hand.track_id
