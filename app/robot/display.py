"""The robot as the page draws it: the kinematic URDF plus ``display.yaml`` beside it.

``display.yaml`` adds the gripper's fingers (display-only prismatic joints that open and
close with the pinch gripper state) and names meshes (``package://`` URIs) to draw in place
of the URDF's simple shapes. When every mesh resolves (the cache of ``handsfree robots
fetch``, then ``ROS_PACKAGE_PATH`` / ``AMENT_PREFIX_PATH``) the page shows them; otherwise it
keeps the simple shapes and :attr:`DisplayRobot.note` says how to get the meshes. The arm's
kinematics are never touched: the display URDF is the kinematic URDF with visuals swapped
and the fingers appended.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from app.errors import ConfigError, choices_message
from app.robot.description import cached_description, how_to_fetch, package_env
from app.robot.model import RobotModel
from app.robot.urdf import resolve_uri

DISPLAY_FILE = "display.yaml"


@dataclass(frozen=True)
class DisplayRobot:
    """What the scene draws.

    urdf: the display ``yourdfpy.URDF``, meshes loaded.
    real_meshes: True when Rethink's meshes are drawn, False for the simple shapes.
    note: one line for the page (which model is shown; how to get the meshes).
    arm_joints: the controlled joints, in command order.
    finger_open_m / finger_closed_m: finger joint name → position in [m].
    """

    urdf: Any
    real_meshes: bool
    note: str
    arm_joints: tuple[str, ...]
    finger_open_m: Mapping[str, float]
    finger_closed_m: Mapping[str, float]

    def cfg(self, q: np.ndarray, gripper_closed: bool) -> np.ndarray:
        """Joint positions in the display URDF's actuated order: the arm at ``q`` (n,)
        [rad], the fingers open or closed [m]."""
        fingers = self.finger_closed_m if gripper_closed else self.finger_open_m
        values = {**dict(zip(self.arm_joints, np.asarray(q, float).tolist())), **fingers}
        return np.array([values.get(name, 0.0) for name in self.urdf.actuated_joint_names])


def _spec(model: RobotModel) -> dict | None:
    path = model.config.urdf_path.parent / DISPLAY_FILE
    if not path.is_file():
        return None
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("meshes", {}), dict):
        raise ConfigError(f"{path}: expected a mapping with 'meshes' (link → visuals)")
    return data


def _visual(parent: ET.Element, item: dict, colours: dict, filename: str | None) -> None:
    """Append one <visual>: a mesh file (absolute path) or a box; origin and colour."""
    visual = ET.SubElement(parent, "visual")
    xyz = " ".join(str(v) for v in item.get("xyz", (0, 0, 0)))
    rpy = " ".join(str(v) for v in item.get("rpy", (0, 0, 0)))
    ET.SubElement(visual, "origin", xyz=xyz, rpy=rpy)
    geometry = ET.SubElement(visual, "geometry")
    if filename is not None:
        ET.SubElement(geometry, "mesh", filename=filename)
    else:
        ET.SubElement(geometry, "box", size=" ".join(str(v) for v in item["box"]))
    rgba = colours.get(item.get("colour"), (0.5, 0.5, 0.5, 1.0))
    material = ET.SubElement(visual, "material", name=f"display_{item.get('colour', 'grey')}")
    ET.SubElement(material, "color", rgba=" ".join(str(v) for v in rgba))


def _link(robot: ET.Element, name: str) -> ET.Element:
    link = ET.SubElement(robot, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "mass", value="0.01")
    ET.SubElement(inertial, "inertia", ixx="1e-6", ixy="0", ixz="0", iyy="1e-6", iyz="0",
                  izz="1e-6")
    return link


def _joint(robot: ET.Element, name: str, kind: str, parent: str, child: str, xyz) -> ET.Element:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=" ".join(str(v) for v in xyz), rpy="0 0 0")
    return joint


def _resolve_all(spec: dict, urdf_dir: Path, env: Mapping[str, str]) -> dict[str, str] | None:
    """Every mesh URI of ``spec`` → its file, or None when any one is missing."""
    items = [item for visuals in spec.get("meshes", {}).values() for item in visuals]
    for finger in spec.get("fingers", {}).get("list", []):
        items += [finger["mesh"], finger["tip"]["mesh"]]
    try:
        return {item["mesh"]: str(resolve_uri(item["mesh"], urdf_dir, env)) for item in items}
    except ConfigError:
        return None


def display_urdf_text(model: RobotModel, spec: dict, files: dict[str, str] | None) -> str:
    """The kinematic URDF with the fingers appended and, when ``files`` (URI → path) is
    given, the listed links' visuals replaced by their meshes."""
    robot = ET.fromstring(model.config.urdf_path.read_text())
    colours = spec.get("colours", {})
    links = {link.get("name"): link for link in robot.findall("link")}
    if files is not None:
        for name, visuals in spec.get("meshes", {}).items():
            if name not in links:
                raise ConfigError(f"{DISPLAY_FILE}: " + choices_message("link", name, links))
            for old in links[name].findall("visual"):
                links[name].remove(old)
            for item in visuals:
                _visual(links[name], item, colours, files[item["mesh"]])
    fingers = spec.get("fingers", {})
    for finger in fingers.get("list", []):
        base, tip = finger["name"], finger["name"] + "_tip"
        for link_name, part in ((base, finger), (tip, finger["tip"])):
            link = _link(robot, link_name)
            if files is not None:
                _visual(link, part["mesh"], colours, files[part["mesh"]["mesh"]])
            else:
                _visual(link, part["shape"], colours, None)
        joint = _joint(robot, base + "_joint", "prismatic", fingers["parent"], base,
                       finger["xyz"])
        ET.SubElement(joint, "axis", xyz=" ".join(str(v) for v in fingers["axis"]))
        lo, hi = sorted((finger["open_m"], finger["closed_m"]))
        ET.SubElement(joint, "limit", lower=str(lo), upper=str(hi), effort="20", velocity="0.2")
        _joint(robot, tip + "_fixed", "fixed", base, tip, finger["tip"]["xyz"])
    return ET.tostring(robot, encoding="unicode")


def load_display_robot(model: RobotModel, env: Mapping[str, str] | None = None) -> DisplayRobot:
    """The robot to draw: Rethink's meshes when they resolve, else the simple shapes.

    env: the environment to resolve ``package://`` in (default ``os.environ``); the
    verified cache of ``handsfree robots fetch`` goes first on its ROS_PACKAGE_PATH.
    """
    import yourdfpy

    spec = _spec(model)
    arm = tuple(model.joint_names)
    if spec is None:
        return DisplayRobot(urdf=model.load_display_urdf(), real_meshes=False,
                            note="robot: the URDF's own visuals", arm_joints=arm,
                            finger_open_m={}, finger_closed_m={})
    name = str(spec.get("description", model.config.name))
    env = package_env(cached_description(name), env)
    files = _resolve_all(spec, model.config.urdf_path.parent, env)
    text = display_urdf_text(model, spec, files)
    with tempfile.TemporaryDirectory(prefix="handsfree-display-") as tmp:
        path = Path(tmp) / "display.urdf"
        path.write_text(text)
        urdf = yourdfpy.URDF.load(str(path), load_meshes=True, build_collision_scene_graph=False,
                                  load_collision_meshes=False)
    fingers = spec.get("fingers", {}).get("list", [])
    if files is not None:
        note = f"robot: Rethink's {name} meshes"
    else:
        note = f"robot: simple shapes; for Rethink's {name} meshes {how_to_fetch(name)}"
    return DisplayRobot(
        urdf=urdf, real_meshes=files is not None, note=note, arm_joints=arm,
        finger_open_m={f["name"] + "_joint": float(f["open_m"]) for f in fingers},
        finger_closed_m={f["name"] + "_joint": float(f["closed_m"]) for f in fingers})
