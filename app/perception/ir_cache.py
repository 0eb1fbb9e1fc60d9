"""The cache of OpenVINO IR files exported from the torch port of a model.

One entry per model file and runtime: its folder name holds the model file's name, its
sha256, the OpenVINO and torch versions and :data:`RECIPE` (bumped whenever the export
recipe of :mod:`app.perception.openvino_runner` changes), so a new model file, a new
runtime or a new recipe never reads an old entry. An entry is ``model.xml`` +
``model.bin`` + ``manifest.json`` (the sha256 of both files).

Writes are atomic: an entry is written into a temporary folder beside its place and
renamed into it, so a reader sees a whole entry or none. Reads are verified: an entry whose
manifest is missing or whose files do not match it is reported as corrupt and removed, so
that the caller rebuilds it; a corrupt cache is never trusted.

Where: ``<user cache>/openvino-ir/`` (see :func:`app.perception.weights.cache_root`).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from app.perception.weights import cache_root, sha256_of

RECIPE = 1
"""Version of the export recipe (torch.export, convert_model, static H and W)."""

FILES = ("model.xml", "model.bin")


@dataclass(frozen=True)
class IrKey:
    """What an IR entry was made from.

    model_name: the model file's name, e.g. ``hand_landmark_full.tflite``.
    model_sha256: hex sha256 of that file.
    openvino_version, torch_version: the runtimes that exported it.
    """

    model_name: str
    model_sha256: str
    openvino_version: str
    torch_version: str

    @property
    def folder(self) -> str:
        """The entry's folder name (only file-name-safe characters)."""
        stem = "".join(c if c.isalnum() or c in "._-" else "_"
                       for c in Path(self.model_name).stem)
        versions = hashlib.sha256(json.dumps(self.as_dict(), sort_keys=True).encode())
        return (f"{stem}-{self.model_sha256[:16]}-ov{self.openvino_version.split('-')[0]}"
                f"-{versions.hexdigest()[:8]}")

    def as_dict(self) -> dict[str, object]:
        """The key as written into the entry's manifest (with :data:`RECIPE`)."""
        return {"model_name": self.model_name, "model_sha256": self.model_sha256,
                "openvino_version": self.openvino_version,
                "torch_version": self.torch_version, "recipe": RECIPE}


def ir_cache_dir() -> Path:
    """The folder that holds every IR entry."""
    return cache_root() / "openvino-ir"


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else ""


def entry_dir(key: IrKey, root: Path | None = None) -> Path:
    """Where the entry of ``key`` lives (it may not exist)."""
    return (root or ir_cache_dir()) / key.folder


def cached_xml(key: IrKey, root: Path | None = None) -> tuple[Path | None, str]:
    """The verified ``model.xml`` of ``key``, or None and why not.

    Returns (path, "") for a good entry, (None, "") when there is none, and
    (None, reason) when there was one that is corrupt (it is removed).
    """
    folder = entry_dir(key, root)
    if not folder.exists():
        return None, ""
    reason = ""
    try:
        manifest = json.loads((folder / "manifest.json").read_text())
        if manifest.get("key") != key.as_dict():
            reason = "its manifest names another model or runtime"
        else:
            for name in FILES:
                if manifest.get("sha256", {}).get(name) != _digest(folder / name):
                    reason = f"{name} does not match its manifest"
                    break
    except (OSError, ValueError, AttributeError) as exc:
        reason = f"its manifest is unreadable ({exc.__class__.__name__})"
    if not reason:
        return folder / "model.xml", ""
    remove_entry(key, root)
    return None, reason


def remove_entry(key: IrKey, root: Path | None = None) -> None:
    """Delete the entry of ``key`` if there is one."""
    shutil.rmtree(entry_dir(key, root), ignore_errors=True)


def store(key: IrKey, write: Callable[[Path], None], root: Path | None = None) -> Path:
    """Write an entry atomically and return its ``model.xml``.

    write: called with the path of ``model.xml`` in a fresh temporary folder; it must
        write ``model.xml`` and ``model.bin`` there.
    If another process stored the same entry meanwhile, that entry is kept.
    """
    final = entry_dir(key, root)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{key.folder}.", dir=final.parent))
    try:
        write(tmp / "model.xml")
        digests = {name: _digest(tmp / name) for name in FILES}
        manifest = {"key": key.as_dict(), "sha256": digests}
        if not all(digests.values()):
            raise OSError(f"the IR writer left no {' and '.join(FILES)} in {tmp}")
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1))
        try:
            os.rename(tmp, final)
        except OSError:
            if not (final / "manifest.json").is_file():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final / "model.xml"


def make_key(model_path: Path, openvino_version: str, torch_version: str) -> IrKey:
    """The key of a model file (its sha256 is computed here)."""
    return IrKey(model_path.name, sha256_of(model_path), openvino_version, torch_version)
