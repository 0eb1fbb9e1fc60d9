"""Finding the files a URDF refers to: ``package://`` URIs, ``file://`` URIs, relative paths.

``package://NAME/rest`` is looked up in ``ROS_PACKAGE_PATH`` (ROS 1: each entry is a
package folder or a folder holding packages) and in ``AMENT_PREFIX_PATH`` (ROS 2: each
prefix holds ``share/NAME``). Relative paths are relative to the URDF's folder.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping
from pathlib import Path

from app.errors import ConfigError

_PACKAGE_XML_NAME = re.compile(r"<name>\s*([^<\s]+)\s*</name>")
_MAX_SEARCH_DEPTH = 4


def _package_name(folder: Path) -> str | None:
    xml = folder / "package.xml"
    if not xml.is_file():
        return None
    match = _PACKAGE_XML_NAME.search(xml.read_text(errors="replace"))
    return match.group(1) if match else None


def _search_ros_package_path(entry: Path, name: str) -> Path | None:
    if _package_name(entry) == name:
        return entry
    if (entry / name).is_dir():
        return entry / name
    frontier = [entry]
    for _ in range(_MAX_SEARCH_DEPTH):
        nxt = []
        for folder in frontier:
            try:
                children = sorted(p for p in folder.iterdir() if p.is_dir())
            except OSError:
                continue
            for child in children:
                if _package_name(child) == name:
                    return child
                nxt.append(child)
        frontier = nxt
    return None


def find_package(name: str, env: Mapping[str, str] | None = None) -> Path:
    """The folder of ROS package ``name``, from ROS_PACKAGE_PATH then AMENT_PREFIX_PATH.

    Raises ConfigError naming the places searched when it is not found.
    """
    env = os.environ if env is None else env
    searched = []
    for entry in filter(None, env.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        searched.append(f"ROS_PACKAGE_PATH entry {entry}")
        found = _search_ros_package_path(Path(entry), name)
        if found is not None:
            return found
    for prefix in filter(None, env.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        candidate = Path(prefix) / "share" / name
        searched.append(str(candidate))
        if candidate.is_dir():
            return candidate
    where = "; ".join(searched) if searched else "ROS_PACKAGE_PATH and AMENT_PREFIX_PATH are empty"
    raise ConfigError(f"ROS package {name!r} not found (searched: {where}); "
                      "set ROS_PACKAGE_PATH or AMENT_PREFIX_PATH to the folder that holds it")


def resolve_uri(uri: str, urdf_dir: str | Path, env: Mapping[str, str] | None = None) -> Path:
    """The file a URDF's ``filename`` attribute points at.

    uri: ``package://NAME/rel``, ``file:///abs``, an absolute path, or a path relative to
        the URDF's folder ``urdf_dir``.
    Raises ConfigError when the file does not exist.
    """
    if uri.startswith("package://"):
        rest = uri[len("package://"):]
        name, _, rel = rest.partition("/")
        path = find_package(name, env) / rel
    elif uri.startswith("file://"):
        path = Path(uri[len("file://"):])
    else:
        path = Path(uri)
        if not path.is_absolute():
            path = Path(urdf_dir) / path
    if not path.is_file():
        raise ConfigError(f"file {uri!r} referenced by the URDF not found (looked at {path})")
    return path.resolve()


def filename_handler(urdf_path: str | Path,
                     env: Mapping[str, str] | None = None) -> Callable[[str], str]:
    """A ``filename_handler`` for ``yourdfpy.URDF.load`` that applies :func:`resolve_uri`."""
    urdf_dir = Path(urdf_path).resolve().parent

    def handler(fname: str) -> str:
        return str(resolve_uri(fname, urdf_dir, env))

    return handler
