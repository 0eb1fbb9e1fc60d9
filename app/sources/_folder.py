"""``folder:DIR``: the images of a folder, in name order, at a fixed rate."""

from __future__ import annotations

import time
from pathlib import Path

import cv2

from app.config import SourceConfig
from app.errors import InvalidInputError, SourceError
from app.sources._base import ThreadedSource
from app.sources._images import check_image

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")


class FolderSource(ThreadedSource):
    """Plays the images of ``folder`` at ``config.fps``; unreadable files are dropped and
    counted.

    folder: a directory holding .jpg/.jpeg/.png/.bmp files.
    """

    def __init__(self, folder: Path, config: SourceConfig) -> None:
        super().__init__(f"folder:{folder}")
        if not folder.is_dir():
            raise SourceError(f"folder source: {folder} is not a directory")
        self._paths = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self._paths:
            raise SourceError(f"folder source: no {'/'.join(IMAGE_SUFFIXES)} images in {folder}")
        self._config = config

    def _run(self) -> None:
        period = 1.0 / self._config.fps
        next_t = time.monotonic()
        while not self._stop.is_set():
            for path in self._paths:
                if self._stop.is_set():
                    return
                image = cv2.imread(str(path), cv2.IMREAD_COLOR)
                try:
                    image = check_image(image, self._config.max_width, self._config.max_height)
                except InvalidInputError as exc:
                    self._drop(f"{path.name}: {exc}")
                else:
                    self._publish(self._make_frame(image))
                next_t += period
                self._stop.wait(max(0.0, next_t - time.monotonic()))
            if not self._config.loop:
                self._set_status("ended")
                return
