"""``--source`` specs: parsing and opening."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from app.config import SourceConfig
from app.errors import ConfigError, SourceError
from app.sources._base import FrameSource

VALID_FORMS = ("auto", "camera:N", "url:RTSP_OR_HTTP", "file:VIDEO", "folder:DIR",
               "replay:DIR", "replay:FILE.mcap", "browser", "demo")
"""The forms a source spec may take, as shown to users."""


@dataclass(frozen=True)
class SourceSpec:
    """A parsed source spec: ``kind`` (auto, camera, url, file, folder, replay, browser, demo) and
    its ``target`` (camera index, URL or path; None for auto, browser and demo)."""

    kind: str
    target: int | str | None = None

    def __str__(self) -> str:
        return self.kind if self.target is None else f"{self.kind}:{self.target}"


def parse_source_spec(spec: str) -> SourceSpec:
    """Parse a ``--source`` value; a bad one raises :class:`ConfigError` listing the forms."""
    text = spec.strip()
    kind, sep, rest = text.partition(":")
    bad = ConfigError(f"invalid source {spec!r}; valid forms: {', '.join(VALID_FORMS)}")
    if not sep:
        if kind in ("auto", "browser", "demo"):
            return SourceSpec(kind)
        raise bad
    if kind == "camera":
        if not rest.isdigit():
            raise ConfigError(f"invalid source {spec!r}: camera:N needs a camera index N >= 0; "
                              f"valid forms: {', '.join(VALID_FORMS)}")
        return SourceSpec("camera", int(rest))
    if kind == "url":
        if "://" not in rest:
            raise ConfigError(f"invalid source {spec!r}: url: needs a full URL such as "
                              "rtsp://host/stream or http://host/video.mjpg; valid forms: "
                              + ", ".join(VALID_FORMS))
        return SourceSpec("url", rest)
    if kind in ("file", "folder", "replay"):
        if not rest:
            raise bad
        return SourceSpec(kind, rest)
    raise bad


def open_source(spec: SourceSpec | str, config: SourceConfig) -> FrameSource:
    """Make the source for ``spec`` (not started).

    ``auto`` tries camera 0 and falls back to the demo when no camera opens. A missing file
    or folder raises :class:`SourceError`.
    """
    from app.sim.demo_source import DemoSource
    from app.sources._folder import FolderSource
    from app.sources._opencv import OpenCVSource
    from app.sources._push import PushSource
    from app.sources._replay import ReplaySource

    if isinstance(spec, str):
        spec = parse_source_spec(spec)
    if spec.kind == "auto":
        camera = OpenCVSource(0, "camera", config)
        try:
            camera.open_once()
        except SourceError:
            return DemoSource(config)
        return camera
    if spec.kind == "demo":
        return DemoSource(config)
    if spec.kind == "browser":
        return PushSource(config)
    if spec.kind == "replay" and str(spec.target).endswith(".mcap"):
        from app.record.mcap_replay import McapReplaySource

        return McapReplaySource(Path(str(spec.target)), config)
    if spec.kind == "replay":
        return ReplaySource(Path(str(spec.target)), config)
    if spec.kind == "folder":
        return FolderSource(Path(str(spec.target)), config)
    if spec.kind == "file":
        path = Path(str(spec.target))
        if not path.is_file():
            raise SourceError(f"file source: {path} does not exist")
        source = OpenCVSource(str(path), "file", config)
        source.open_once()
        return source
    if spec.target is None:
        raise SourceError(f"{spec.kind} source: no camera index or URL given")
    source = OpenCVSource(spec.target, spec.kind, config)  # camera or url
    try:
        source.open_once()
    except SourceError:
        pass  # the capture thread keeps retrying with back-off; the robot holds meanwhile
    return source
