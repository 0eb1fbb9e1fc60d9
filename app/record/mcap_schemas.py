"""JSON schemas of the MCAP channels: Foxglove's well-known types (so Foxglove shows them
with no configuration) and two of ours (joint states, the HUD).

The Foxglove ones follow the field lists of Foxglove's published schemas
(``foxglove.CompressedImage``, ``ImageAnnotations``, ``FrameTransforms``, ``PoseInFrame``);
with JSON encoding, ``bytes`` fields are base64 strings.
"""

from __future__ import annotations

_TIME = {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0},
                                          "nsec": {"type": "integer", "minimum": 0}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POINT2 = {"type": "object", "properties": {k: {"type": "number"} for k in "xy"}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}


def _obj(title: str, properties: dict) -> dict:
    return {"title": title, "type": "object", "properties": properties}


COMPRESSED_IMAGE = _obj("foxglove.CompressedImage", {
    "timestamp": _TIME, "frame_id": {"type": "string"},
    "data": {"type": "string", "contentEncoding": "base64"}, "format": {"type": "string"}})

IMAGE_ANNOTATIONS = _obj("foxglove.ImageAnnotations", {
    "circles": {"type": "array", "items": {"type": "object"}},
    "points": {"type": "array", "items": _obj("foxglove.PointsAnnotation", {
        "timestamp": _TIME,
        "type": {"type": "integer", "description": "0 UNKNOWN, 1 POINTS, 2 LINE_LOOP, "
                                                   "3 LINE_STRIP, 4 LINE_LIST"},
        "points": {"type": "array", "items": _POINT2}, "outline_color": _COLOR,
        "outline_colors": {"type": "array", "items": _COLOR}, "fill_color": _COLOR,
        "thickness": {"type": "number"}})},
    "texts": {"type": "array", "items": {"type": "object"}}})

FRAME_TRANSFORMS = _obj("foxglove.FrameTransforms", {
    "transforms": {"type": "array", "items": _obj("foxglove.FrameTransform", {
        "timestamp": _TIME, "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"}, "translation": _VEC3, "rotation": _QUAT})}})

POSE_IN_FRAME = _obj("foxglove.PoseInFrame", {
    "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE})

JOINT_STATE = _obj("handsfree.JointState", {
    "timestamp": _TIME, "name": {"type": "array", "items": {"type": "string"}},
    "position": {"type": "array", "items": {"type": "number"},
                 "description": "measured joints [rad], then the gripper (0 open, 1 closed)"},
    "command": {"type": "array", "items": {"type": "number"},
                "description": "the joint command sent to the bridge [rad], then the gripper"}})

HUD_STATE = _obj("handsfree.HudState", {
    "seq": {"type": "integer"}, "gesture": {"type": "string"}, "status": {"type": "string"}})
"""The HUD as ``StateSnapshot.to_json`` writes it (only a few fields are pinned here)."""

CHANNELS: dict[str, dict] = {
    "/camera/image": COMPRESSED_IMAGE,
    "/camera/hand": IMAGE_ANNOTATIONS,
    "/robot/joint_states": JOINT_STATE,
    "/tf": FRAME_TRANSFORMS,
    "/robot/tool_pose": POSE_IN_FRAME,
    "/robot/target_pose": POSE_IN_FRAME,
    "/hud": HUD_STATE,
}
"""Topic → schema of every channel we write."""

ROBOT_FRAME = "robot_base"
"""frame_id of R, the robot base frame (poses and transforms are in it, [m])."""
CAMERA_FRAME = "camera"
