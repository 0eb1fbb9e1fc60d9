"""Frame sources: cameras, URLs and files (OpenCV), folders, the browser, replays.

The simulated operator (``demo``, :class:`app.sim.DemoSource`) and MCAP replays
(``replay:FILE.mcap``, ``app.record``) are opened through the :class:`SourceOpeners`
``app.teleop.openers`` registers, so this package needs only ``app.types``, ``app.errors``,
``app.images``, ``app.config``, ``app.security``'s image-header check and the thread
primitives ``app.worker`` / ``app.write_queue``.

Every source keeps only the newest frame (latest-frame-wins) and counts what it drops.
"""

from app.sources._base import (
    FrameSource,
    LatestFrameSlot,
    ScriptedFrame,
    SourceStats,
    ThreadedSource,
)
from app.sources._folder import FolderSource
from app.sources._images import decode_jpeg
from app.sources._opencv import OpenCVSource
from app.sources._push import PushSource
from app.sources._replay import FrameRecorder, ReplaySource
from app.sources._spec import (
    VALID_FORMS,
    Opener,
    SourceOpeners,
    SourceSpec,
    open_source,
    parse_source_spec,
)

__all__ = [
    "VALID_FORMS", "FolderSource", "FrameRecorder", "FrameSource", "LatestFrameSlot",
    "OpenCVSource", "Opener", "PushSource", "ReplaySource", "ScriptedFrame", "SourceOpeners", "SourceSpec",
    "SourceStats", "ThreadedSource", "decode_jpeg", "open_source", "parse_source_spec",
]
