"""``--source`` specs: parsing and opening.

The kinds this package implements open here; the others (``demo``, ``replay:FILE.mcap``)
are :class:`SourceOpeners` the layer that assembles the app passes in
(``app.teleop.openers``), so this package imports nothing above it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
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


Opener = Callable[[SourceSpec, SourceConfig], FrameSource]
"""Makes the (not started) source of one spec."""


@dataclass(frozen=True)
class SourceOpeners:
    """Openers of source kinds implemented above this package, by kind (``"demo"``) or by
    kind and file suffix (``"replay:.mcap"``, which wins over the kind alone)."""

    by_kind: Mapping[str, Opener] = field(default_factory=dict)

    def find(self, spec: SourceSpec) -> Opener | None:
        """The opener registered for ``spec``, or None."""
        if spec.target is not None:
            suffix = Path(str(spec.target)).suffix
            if f"{spec.kind}:{suffix}" in self.by_kind:
                return self.by_kind[f"{spec.kind}:{suffix}"]
        return self.by_kind.get(spec.kind)


def _registered(spec: SourceSpec, config: SourceConfig, openers: SourceOpeners) -> FrameSource:
    opener = openers.find(spec)
    if opener is None:
        raise SourceError(f"the {spec.kind} source is not available here: open it through "
                          "app.teleop.openers.open_app_source, which registers it")
    return opener(spec, config)


def open_source(spec: SourceSpec | str, config: SourceConfig,
                openers: SourceOpeners | None = None) -> FrameSource:
    """Make the source for ``spec`` (not started).

    openers: the kinds registered from above this package (``demo``, ``replay:.mcap``).
    ``auto`` tries camera 0 and falls back to the demo when no camera opens. A missing file
    or folder, or a kind nobody registered, raises :class:`SourceError`.
    """
    from app.sources._folder import FolderSource
    from app.sources._opencv import OpenCVSource
    from app.sources._push import PushSource
    from app.sources._replay import ReplaySource

    openers = SourceOpeners() if openers is None else openers
    if isinstance(spec, str):
        spec = parse_source_spec(spec)
    if spec.kind == "auto":
        camera = OpenCVSource(0, "camera", config)
        try:
            camera.open_once()
        except SourceError:
            return _registered(SourceSpec("demo"), config, openers)
        return camera
    if spec.kind == "browser":
        return PushSource(config)
    if openers.find(spec) is not None or spec.kind == "demo":
        return _registered(spec, config, openers)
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
