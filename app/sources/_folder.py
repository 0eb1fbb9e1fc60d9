"""``folder:DIR``: the images of a folder, in name order, at a fixed rate."""

from __future__ import annotations

from pathlib import Path

from app.config import SourceConfig
from app.errors import SourceError
from app.sources._base import ThreadedSource

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")


class FolderSource(ThreadedSource):
    """Plays the images of ``folder`` at ``config.fps`` (with ``config.every_frame``, each
    as the pipeline asks for it); unreadable files are dropped and counted.

    folder: a directory holding .jpg/.jpeg/.png/.bmp files.
    """

    def __init__(self, folder: Path, config: SourceConfig) -> None:
        super().__init__(f"folder:{folder}", every_frame=config.every_frame)
        if not folder.is_dir():
            raise SourceError(f"folder source: {folder} is not a directory")
        self._paths = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self._paths:
            raise SourceError(f"folder source: no {'/'.join(IMAGE_SUFFIXES)} images in {folder}")
        self._config = config

    def _run(self) -> None:
        period = 1.0 / self._config.fps
        next_t = self._clock.now()
        while not self._stop.is_set():
            for path in self._paths:
                if not self._next_turn(next_t - self._clock.now()):
                    return
                self._publish_file(path, self._config.max_width, self._config.max_height)
                next_t += period
            if not self._config.loop:
                self._set_status("ended")
                return
