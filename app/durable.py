"""Crash-safe replacement of a small text file, keeping the previous one as ``<name>.bak``.

A ``kill -9`` (or a power cut) at any moment leaves both the file and its ``.bak`` whole:
each is written to a temporary file in the same folder, flushed with ``fsync``, and
renamed over its target (``rename`` is atomic), and the folder is fsynced after the
renames so they survive a power cut too. Saves into one folder take turns (an exclusive
``flock`` on the folder), so a temporary file found while holding the lock belongs to a
saver that died, and is removed.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import tempfile
from pathlib import Path


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _temp_beside(path: Path, mode: int) -> tuple[int, str]:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.chmod(tmp, mode)                       # mkstemp makes 0600; keep the target's mode
    return fd, tmp


def stale_temps(path: Path) -> list[Path]:
    """Temporary files of earlier saves of ``path`` (left by a saver that was killed)."""
    return sorted(path.parent.glob(f".{path.name}.*.tmp")) + sorted(
        path.parent.glob(f".{path.name}.bak.*.tmp"))


def _copy_durably(source: Path, target: Path) -> None:
    """``target`` becomes a whole copy of ``source`` (temp, fsync, rename)."""
    fd, tmp = _temp_beside(target, source.stat().st_mode & 0o777)
    try:
        with os.fdopen(fd, "wb") as out, source.open("rb") as src:
            shutil.copyfileobj(src, out)
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def replace_durably(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path``; an existing ``path`` becomes ``<path>.bak``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = os.open(path.parent, os.O_RDONLY)
    try:
        fcntl.flock(lock, fcntl.LOCK_EX)
        for stale in stale_temps(path):
            stale.unlink(missing_ok=True)
        mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
        fd, tmp = _temp_beside(path, mode)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            if path.exists():
                _copy_durably(path, path.with_name(path.name + ".bak"))
                _fsync_dir(path.parent)
            os.replace(tmp, path)
            _fsync_dir(path.parent)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    finally:
        os.close(lock)                        # closing releases the lock
    return path
