"""A scripted operator that does "put the red cube in the bin" with gestures alone.

:class:`PickPlaceOperatorSource` is the demo source's synthetic hand, told the scene's
object poses: it shows an open hand over the cube, points at it (the discrete pick), waits
for the robot to hover there, pinches (the grasp), then does the same over the bin (the
release). Its frames go through the real pipeline (gesture classifier, commander, mapping,
pick-and-place port, IK, controller, physics); only the tracker is skipped, as for every
demo frame. If the cube is not in the bin after a release, it tries again.

It aims like a person looking at the result: the fingertip is drawn 2–3 cm above the
table, so it first checks where the camera sees that fingertip land on W (through the
profile, as the pipeline will map it) and moves the hand by the difference.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.config import SourceConfig
from app.physics.world import PhysicsState
from app.sim.demo_source import DemoPhase, DemoSource

_FRAME_S = 1.0 / 30.0


@dataclass(frozen=True)
class OperatorView:
    """What the operator sees of the robot and the scene: the physics' latest
    :class:`app.physics.world.PhysicsState`, whether a grasp or release runs, and the
    robot's tool point on W (3,) [m]."""

    scene: Callable[[], PhysicsState]
    busy: Callable[[], bool]
    tool_W: Callable[[], np.ndarray]


@dataclass(frozen=True)
class OperatorTiming:
    """How long the operator shows each pose [s], and how long it waits for the robot."""

    open_s: float = 0.7
    point_s: float = 0.8
    pinch_s: float = 0.5
    wait_timeout_s: float = 10.0
    near_m: float = 0.015
    done_s: float = 3.0


class PickPlaceOperatorSource(DemoSource):
    """The demo source playing a pick-and-place operator (module docstring).

    config: the source settings (fps). mapper: the profile's chain (W → H for aiming,
    pixels → W as the pipeline maps them). view: what it sees of the scene and the robot.
    hover_m: the pick-and-place hover height [m].
    on_done: called ``timing.done_s`` after each success (the demo starts a new episode);
    a new episode (its ``episode`` counter changes) starts the plan over.
    """

    def __init__(self, config: SourceConfig, mapper, view: OperatorView,
                 hover_m: float = 0.12, timing: OperatorTiming | None = None,
                 on_done: Callable[[], None] | None = None) -> None:
        script = tuple(DemoPhase(p, 1.0, (0.1, 0.1), (0.1, 0.1))
                       for p in ("open", "index", "pinch"))
        super().__init__(config, script=script)
        self._mapper = mapper
        self._scene = view.scene
        self._busy = view.busy
        self._tool_W = view.tool_W
        self._hover_m = hover_m
        self.timing = timing or OperatorTiming()
        self._lock = threading.Lock()
        self._step = "pick"
        self._stage = 0
        self._stage_t: float | None = None
        self._goal_W: np.ndarray | None = None
        self._anchor_H: np.ndarray | None = None
        self._saw_busy = False
        self._episode = -1
        self._on_done = on_done
        self.attempts = 0
        """How many grasps the operator has started."""

    def phase_at(self, t_s: float) -> tuple[str, np.ndarray]:
        """The hand's pose and index-tip anchor on the table (2,) [m] at time ``t_s``."""
        with self._lock:
            return self._advance(t_s)

    # -- the plan ----------------------------------------------------------------------------
    def _advance(self, t: float) -> tuple[str, np.ndarray]:
        state = self._scene()
        tm = self.timing
        if state.episode != self._episode:         # a new episode: start over
            self._episode, self._step, self._stage_t = state.episode, "pick", None
        if self._stage_t is None:
            self._begin(t, state)
        assert self._stage_t is not None and self._anchor_H is not None
        if self._step == "done":                   # an open hand over the bin, then again
            if self._on_done is not None and t - self._stage_t > tm.done_s:
                self._stage_t = t
                self._on_done()
            return "open", self._anchor_H
        assert self._goal_W is not None
        elapsed = t - self._stage_t
        stage = self._stage
        if stage == 0:                                           # arm: open hand
            if elapsed > tm.open_s:
                self._next(t)
            return "open", self._anchor_H
        if stage == 1:                                           # point: the pick
            if elapsed > tm.point_s:
                self._next(t)
            return "index", self._anchor_H
        if stage == 2:                                           # wait for the hover
            tool = self._tool_W()
            near = np.linalg.norm(tool[:2] - self._goal_W) < tm.near_m and \
                abs(tool[2] - self._hover_m) < tm.near_m
            if near or elapsed > tm.wait_timeout_s:
                self._next(t)
            return "index", self._anchor_H
        if stage == 3:                                           # pinch: grasp or release
            if elapsed > tm.pinch_s:
                self._saw_busy = self._busy()
                self._next(t)
            return "pinch", self._anchor_H
        busy = self._busy()                                      # 4: wait for the action
        self._saw_busy = self._saw_busy or busy
        if (self._saw_busy and not busy) or elapsed > tm.wait_timeout_s:
            self._finish(t, state)
        return "index", self._anchor_H

    def _begin(self, t: float, state) -> None:
        """Start a pick (at the task object) or a place (at the bin)."""
        if self._step == "pick":
            self.attempts += 1
            goal = state.objects[0].p_W[:2]
        else:
            goal = state.bin_W[:2]
        self._goal_W = np.array(goal, dtype=float)
        self._anchor_H = self._aim(self._goal_W)
        self._stage, self._stage_t, self._saw_busy = 0, t, False

    def _next(self, t: float) -> None:
        self._stage += 1
        self._stage_t = t

    def _finish(self, t: float, state) -> None:
        if self._step == "pick":
            held = state.grasped == state.objects[0].name
            self._step = "place" if held else "pick"
        elif state.success:
            self._step = "done"
        else:
            self._step = "pick"
        if self._step == "done":
            self._stage_t = t
        else:
            self._begin(t, state)

    def _aim(self, goal_W: np.ndarray) -> np.ndarray:
        """The table anchor (2,) [m] whose drawn fingertip the pipeline maps to ``goal_W``."""
        wmap = self._mapper.profile.workspace
        anchor = wmap.workspace_to_plane(goal_W.reshape(1, 2))[0]
        for _ in range(4):
            seen_W = self._seen_W(anchor)
            error_H = (wmap.workspace_to_plane(goal_W.reshape(1, 2))[0]
                       - wmap.workspace_to_plane(seen_W.reshape(1, 2))[0])
            anchor = anchor + error_H
        return anchor

    def _seen_W(self, anchor_H: np.ndarray) -> np.ndarray:
        from app.sim.demo_hand import place_hand

        points = place_hand(self._skeletons["index"], anchor_H, 0.0, 0.03)
        tip_px = self.rig.project(points[8:9])
        return self._mapper.pixel_to_workspace(tip_px)[0]

    @property
    def done(self) -> bool:
        """The operator saw the task succeed and stopped."""
        return self._step == "done"
