"""What the episode writer may touch in a dataset folder: only what it writes itself.

An episode is built in ``DIR/.staging/`` from :data:`STAGED_FILES`; the dataset's own files
are numbered ``chunk-NNN/file-NNN``. Cleaning up (after a save, a discard, a crash)
removes those names and nothing else; a staging folder holding anything else is refused
when the dataset is opened, never emptied (a user's file there was deleted before).
"""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

from app.errors import ConfigError, RecordingError
from app.record import lerobot_layout as L

STAGED_FILES = ("video.mp4", "data.parquet", "meta.parquet")
"""What the writer puts in the staging folder: the episode's video, data rows and row in
``meta/episodes``."""

MIN_FREE_BYTES = 200 * 1024 * 1024
"""Free space an episode needs on the dataset's disk to begin [bytes] (a few minutes of
H.264 at 640x480 and its rows)."""

_NUMBERED = re.compile(r"(?:chunk|file)-\d+")


def numbered(path: Path) -> bool:
    """Whether ``path`` is named as the writer names a dataset file (``chunk-N/file-N.*``)."""
    return bool(_NUMBERED.fullmatch(path.parent.name) and _NUMBERED.fullmatch(path.stem))


def check_staging(root: Path) -> None:
    """Raise ConfigError when ``root``'s staging folder holds anything the writer does not
    write there (or is not a plain folder)."""
    staging = root / L.STAGING_DIR
    if not staging.exists() and not staging.is_symlink():
        return
    if staging.is_symlink() or not staging.is_dir():
        raise ConfigError(f"{staging} is not a folder the recorder made; move it away "
                          "or choose another --dataset folder")
    foreign = sorted(p.name for p in staging.iterdir()
                     if p.name not in STAGED_FILES or not p.is_file() or p.is_symlink())
    if foreign:
        raise ConfigError(f"{staging} holds files the recorder did not write "
                          f"({', '.join(foreign[:5])}); move them away or choose another "
                          "--dataset folder")


def clear_staging(root: Path) -> None:
    """Remove the staging folder's :data:`STAGED_FILES`, then the folder when empty."""
    staging = root / L.STAGING_DIR
    if not staging.is_dir() or staging.is_symlink():
        return
    for name in STAGED_FILES:
        (staging / name).unlink(missing_ok=True)
    try:
        staging.rmdir()
    except OSError:
        pass  # something else is in it: not ours to remove


def check_space(root: Path) -> None:
    """Raise RecordingError saying so when ``root``'s disk has under
    :data:`MIN_FREE_BYTES` free."""
    try:
        free = shutil.disk_usage(root).free
    except OSError as exc:
        raise RecordingError(f"cannot record into {root}: {exc.strerror}") from None
    if free < MIN_FREE_BYTES:
        raise RecordingError(f"the disk holding {root} has {free / 2**20:.0f} MB free; an "
                             f"episode needs {MIN_FREE_BYTES / 2**20:.0f} MB: free some "
                             "space, then record")


def fsync_file(path: Path) -> None:
    """``path`` on disk (before a later write, e.g. info.json, names it)."""
    with path.open("rb") as fh:
        os.fsync(fh.fileno())


def write_json_atomic(path: Path, data: dict) -> None:
    """``data`` as JSON at ``path``, replaced atomically (a crash leaves old or new)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with tmp.open("w") as fh:
        json.dump(data, fh, indent=2)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
