"""Frame sources: cameras, URLs and files (OpenCV), folders, the browser, and the demo.

Every source keeps only the newest frame (latest-frame-wins) and counts what it drops.
"""

from app.sources._base import FrameSource, LatestFrameSlot, ScriptedFrame, SourceStats
from app.sources._demo import DemoPhase, DemoSource, default_script
from app.sources._demo_rig import DemoRig
from app.sources._folder import FolderSource
from app.sources._images import check_image, decode_jpeg
from app.sources._opencv import OpenCVSource
from app.sources._push import PushSource
from app.sources._replay import FrameRecorder, ReplaySource
from app.sources._spec import VALID_FORMS, SourceSpec, open_source, parse_source_spec

__all__ = [
    "VALID_FORMS", "DemoPhase", "DemoRig", "DemoSource", "FolderSource", "FrameRecorder",
    "FrameSource", "ReplaySource",
    "LatestFrameSlot", "OpenCVSource", "PushSource", "ScriptedFrame", "SourceSpec",
    "SourceStats", "check_image", "decode_jpeg", "default_script", "open_source",
    "parse_source_spec",
]
