"""The stage protocols of the teleop loop: what :class:`app.teleop.loop.Pipeline` needs of
each stage package, so that a test or a benchmark can wrap or fake one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from app.seam.snapshot import IkReport, RobotView
from app.types import Hand


class Tracker(Protocol):
    """What the worker needs of :class:`app.perception.HandTracker`."""

    def process(self, frame_bgr: np.ndarray) -> list[Hand]: ...

    def reset(self) -> None: ...


class GestureStage(Protocol):
    """The commander of app.gestures: hands of one frame → one ``Command``."""

    def update(self, hands: list[Hand], timestamp_s: float): ...

    def reset(self) -> None: ...


class Mapper(Protocol):
    """Pixel → H → W → R through the calibration profile (app.geometry)."""

    def snapshot(self) -> Mapper:
        """The chain of the profile in use now, fixed: the worker maps one frame with it."""
        ...

    def pixel_to_workspace(self, uv_px: np.ndarray) -> np.ndarray:
        """(N, 2) [px] → (N, 2) [m] on W."""
        ...

    def workspace_to_robot(self, xy_w: np.ndarray) -> np.ndarray:
        """(N, 2) [m] on W, or (N, 3) with the offset along W's normal → (N, 3) [m] in R."""
        ...

    def robot_to_workspace(self, p_r: np.ndarray) -> np.ndarray:
        """(N, 3) [m] in R → (N, 2) [m] on W."""
        ...


class RobotPort(Protocol):
    """The robot side (app.robot): safety, IK and the control loop behind one object."""

    def set_target(self, p_R: np.ndarray, timestamp_s: float) -> IkReport: ...

    def hold(self, reason: str) -> None: ...

    def view(self) -> RobotView: ...


@dataclass(frozen=True)
class Stages:
    """The four stages a :class:`app.teleop.loop.Pipeline` runs on each frame.

    tracker: finds hands in real frames (None: only frames that bring their own hands);
    gestures: classifier plus commander; mapper: pixel → W → R; robot: safety, IK and the
    control loop.
    """

    tracker: Tracker | None
    gestures: GestureStage
    mapper: Mapper
    robot: RobotPort
