"""The session as MCAP (JSON messages, Foxglove schemas; see :mod:`app.record.mcap_schemas`).

Runs in the recorder's writer thread. Log and publish times are the frame's capture time
on the wall clock [ns] (the monotonic capture time shifted by the offset at opening).
"""

from __future__ import annotations

import base64
import json
import time
from pathlib import Path

import cv2
import numpy as np
from mcap.writer import Writer

from app.errors import ConfigError
from app.record import mcap_schemas as M
from app.record.sample import RecordSample
from app.types import HAND_CONNECTIONS

JPEG_QUALITY = 90


class McapSink:
    """Writes every sample it is given to ``path`` (a new file; an existing one is refused)."""

    def __init__(self, path: Path, jpeg_quality: int = JPEG_QUALITY) -> None:
        path = Path(path)
        if path.suffix != ".mcap":
            raise ConfigError(f"{path}: the MCAP file's name must end in .mcap")
        if path.exists():
            raise ConfigError(f"{path} exists; choose a new file (MCAP files are not appended to)")
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.messages = 0
        self._quality = jpeg_quality
        self._wall_offset_s = time.time() - time.monotonic()
        self._file = path.open("wb")
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="handsfree")
        self._channels: dict[str, int] = {}
        for topic, schema in M.CHANNELS.items():
            sid = self._writer.register_schema(name=schema["title"], encoding="jsonschema",
                                               data=json.dumps(schema).encode())
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="json", schema_id=sid)

    def add(self, s: RecordSample) -> None:
        """Write the camera, skeleton, joints, poses and HUD of one frame."""
        t_ns = int((s.t_s + self._wall_offset_s) * 1e9)
        stamp = {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}
        ok, jpeg = cv2.imencode(".jpg", s.image_bgr, [cv2.IMWRITE_JPEG_QUALITY, self._quality])
        if not ok:
            raise ConfigError("the frame could not be JPEG-encoded for MCAP")
        self._put("/camera/image", t_ns, {
            "timestamp": stamp, "frame_id": M.CAMERA_FRAME, "format": "jpeg",
            "data": base64.b64encode(jpeg.tobytes()).decode("ascii")})
        self._put("/camera/hand", t_ns, _skeleton(s.keypoints_px, stamp))
        self._put("/robot/joint_states", t_ns, {
            "timestamp": stamp, "name": [*s.joint_names, "gripper"],
            "position": s.state_q.astype(float).tolist(),
            "command": s.action_q.astype(float).tolist()})
        transforms = [_transform(stamp, "tool", s.tool_R)]
        self._put("/robot/tool_pose", t_ns, _pose(stamp, s.tool_R))
        if np.all(np.isfinite(s.target_R)):
            transforms.append(_transform(stamp, "target", s.target_R))
            self._put("/robot/target_pose", t_ns, _pose(stamp, s.target_R))
        self._put("/tf", t_ns, {"transforms": transforms})
        if s.hud is not None:
            self._put("/hud", t_ns, s.hud)

    def close(self) -> None:
        """Write the summary and close the file (a file cut short by a crash still holds
        its messages; ``mcap recover`` rebuilds its index)."""
        self._writer.finish()
        self._file.close()

    def _put(self, topic: str, t_ns: int, message: dict) -> None:
        self._writer.add_message(channel_id=self._channels[topic], log_time=t_ns,
                                 publish_time=t_ns, data=json.dumps(message).encode())
        self.messages += 1


def _skeleton(kp: np.ndarray, stamp: dict) -> dict:
    """The hand as a LINE_LIST of its bones and POINTS of its keypoints [px]."""
    if not np.all(np.isfinite(kp)):
        return {"circles": [], "points": [], "texts": []}
    pts = [{"x": float(u), "y": float(v)} for u, v in kp]
    bones = [pts[i] for edge in HAND_CONNECTIONS for i in edge]
    green = {"r": 0.1, "g": 0.9, "b": 0.3, "a": 1.0}
    return {"circles": [], "texts": [], "points": [
        {"timestamp": stamp, "type": 4, "points": bones, "outline_color": green,
         "outline_colors": [], "fill_color": green, "thickness": 2.0},
        {"timestamp": stamp, "type": 1, "points": pts, "outline_color": green,
         "outline_colors": [], "fill_color": green, "thickness": 5.0}]}


def _transform(stamp: dict, child: str, p_R: np.ndarray) -> dict:
    return {"timestamp": stamp, "parent_frame_id": M.ROBOT_FRAME, "child_frame_id": child,
            "translation": dict(zip("xyz", map(float, p_R))),
            "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _pose(stamp: dict, p_R: np.ndarray) -> dict:
    return {"timestamp": stamp, "frame_id": M.ROBOT_FRAME,
            "pose": {"position": dict(zip("xyz", map(float, p_R))),
                     "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}
