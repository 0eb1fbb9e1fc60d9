"""The recorder ``handsfree serve`` runs, from its settings (None when recording is off)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from app.record.recorder import AutoSplit, Recorder
from app.record.sample import SceneSample


def make_recorder(dataset: Path | None, repo_id: str | None, mcap: Path | None, fps: float,
                  measured_q: Callable[[], np.ndarray | None],
                  auto: AutoSplit | None = None,
                  scene: Callable[[], SceneSample | None] | None = None) -> Recorder | None:
    """A :class:`Recorder` writing episodes to ``dataset`` and/or the session to ``mcap``.

    fps: the dataset's frame rate [Hz] (the source's nominal rate, rounded).
    scene: the physics scene's part of each frame (``--bridge mujoco``), or None.
    """
    if dataset is None and mcap is None:
        return None
    writer = sink = None
    if dataset is not None:
        from app.record.lerobot_writer import LeRobotWriter

        writer = LeRobotWriter(Path(dataset), fps=max(1, round(fps)), repo_id=repo_id)
    if mcap is not None:
        from app.record.mcap_writer import McapSink

        sink = McapSink(Path(mcap))
    return Recorder(writer, sink, measured_q=measured_q, auto=auto,
                    scene=scene if scene is not None else lambda: None)
