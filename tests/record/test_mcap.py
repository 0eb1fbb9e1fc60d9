"""The MCAP recording, read with the ``mcap`` reader; and played back through the live
pipeline (``replay:FILE.mcap``), which finds the same gestures."""

from __future__ import annotations

import base64
import json
import time
from collections import defaultdict

import cv2
import numpy as np
import pytest
from conftest import free_port, wait_until
from mcap.reader import make_reader

from app.record.mcap_schemas import CHANNELS
from app.security.page_text import md_text


def _app(source_spec, mcap=None, tracker=None, loop=True, every_frame=False):
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    cfg = AppConfig(server=ServerConfig(port=free_port(), api_port=free_port(), estop_port=0),
                    source=SourceConfig(spec=source_spec, loop=loop, every_frame=every_frame),
                    mcap=mcap)
    return TeleopApp(cfg, tracker=tracker)


def _canvas(image, width=640, height=480):
    """``image`` scaled into a black 640x480 canvas (one frame size for the whole run)."""
    s = min(width / image.shape[1], height / image.shape[0])
    small = cv2.resize(image, (int(image.shape[1] * s), int(image.shape[0] * s)))
    out = np.zeros((height, width, 3), np.uint8)
    y, x = (height - small.shape[0]) // 2, (width - small.shape[1]) // 2
    out[y:y + small.shape[0], x:x + small.shape[1]] = small
    return out


def _read(path):
    out = defaultdict(list)
    schemas = {}
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages():
            schemas[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
            out[channel.topic].append((message.log_time, json.loads(message.data)))
    return out, schemas, summary


@pytest.mark.slow
def test_demo_session_is_written_with_foxglove_schemas(tmp_path):
    path = tmp_path / "session.mcap"
    app = _app("demo", mcap=path)
    app.start()
    try:
        seen = []  # frames processed, and one with a target picked by the demo hand
        app.pipeline.add_listener(lambda snap: seen.append(snap.target_R is not None))
        wait_until(lambda: len(seen) >= 15 and any(seen), 20.0, "frames with a target")
        view = app.record_panel.view  # what every viewer's Record folder shows
        assert f"Session → {md_text(path)}" in view.text and not view.buttons  # no buttons
    finally:
        app.stop()
    messages, schemas, summary = _read(path)
    assert summary is not None and summary.statistics.message_count == sum(
        len(v) for v in messages.values())
    assert schemas["/camera/image"] == ("foxglove.CompressedImage", "jsonschema", "json")
    assert schemas["/camera/hand"][0] == "foxglove.ImageAnnotations"
    assert schemas["/tf"][0] == "foxglove.FrameTransforms"
    assert schemas["/robot/tool_pose"][0] == "foxglove.PoseInFrame"
    assert {c.topic for c in summary.channels.values()} == set(CHANNELS)
    n = len(messages["/camera/image"])
    assert n >= 10  # of the 15 frames processed before the stop
    for topic in ("/camera/hand", "/robot/joint_states", "/tf", "/robot/tool_pose", "/hud"):
        assert len(messages[topic]) == n, topic
    assert 0 < len(messages["/robot/target_pose"]) <= n  # the demo hand picks targets
    for topic, items in messages.items():
        times = [t for t, _ in items]
        assert all(b > a for a, b in zip(times, times[1:])), topic
        assert abs(times[0] / 1e9 - time.time()) < 60  # wall-clock times
    t, img = messages["/camera/image"][0]
    image = cv2.imdecode(np.frombuffer(base64.b64decode(img["data"]), np.uint8), cv2.IMREAD_COLOR)
    assert image.shape == (480, 640, 3) and img["format"] == "jpeg"
    assert img["timestamp"]["sec"] * 10**9 + img["timestamp"]["nsec"] == t
    joints = messages["/robot/joint_states"][-1][1]
    assert len(joints["name"]) == len(joints["position"]) == len(joints["command"]) == 8
    bones = [a for _, m in messages["/camera/hand"] for a in m["points"] if a["type"] == 4]
    assert bones and len(bones[0]["points"]) == 42  # 21 bones, two ends each
    tf = messages["/tf"][-1][1]["transforms"]
    assert tf[0]["parent_frame_id"] == "robot_base" and tf[0]["child_frame_id"] == "tool"


@pytest.mark.slow
def test_replaying_the_mcap_through_the_pipeline_gives_the_same_gestures(
        tmp_path, testdata, hand_tracker):
    photos = sorted((testdata / "hands").glob("four_*.jpg"))[:2] + \
        sorted((testdata / "hands").glob("call_*.jpg"))[:2]
    folder = tmp_path / "photos"
    folder.mkdir()
    photos = [p for p in photos for _ in range(3)]  # each held for a few frames (debounce)
    for i, p in enumerate(photos):
        cv2.imwrite(str(folder / f"{i:02d}.png"), _canvas(cv2.imread(str(p))))
    path = tmp_path / "session.mcap"

    def run(spec, mcap=None):
        gestures: dict[int, str] = {}
        hands: dict[int, np.ndarray] = {}
        # every frame, as fast as the worker takes them: a paced source keeps only the
        # newest frame, so a worker slower than it would skip photos and the two runs
        # would not pair up.
        app = _app(spec, mcap=mcap, tracker=hand_tracker(1), loop=False, every_frame=True)
        app.pipeline.add_listener(lambda s: s.frame is not None and not s.errors and
                                  (gestures.setdefault(s.frame.index, s.gesture.gesture.value),
                                   hands.setdefault(s.frame.index, np.array(
                                       [h.keypoints_px for h in s.hands]).reshape(-1, 21, 2))))
        app.start()
        try:
            wait_until(lambda: len(gestures) >= len(photos), 40.0, "every photo's gesture")
        finally:
            app.stop()
        return gestures, hands

    recorded, hands_recorded = run(f"folder:{folder}", mcap=path)
    assert len(recorded) == len(photos)
    messages, _, _ = _read(path)
    assert len(messages["/camera/image"]) == len(photos)
    hud = [m["gesture"] for _, m in messages["/hud"]]
    assert hud == [recorded[i] for i in sorted(recorded)]
    replayed, hands_replayed = run(f"replay:{path}")
    assert [replayed[i] for i in sorted(replayed)] == hud
    found = [i for i in sorted(hands_recorded) if len(hands_recorded[i])]
    assert len(found) >= 2  # the comparison covers frames with real hands
    for i in sorted(hands_recorded):
        assert hands_replayed[i].shape == hands_recorded[i].shape
        if len(hands_recorded[i]):  # the MCAP's JPEG moves keypoints by a pixel or so
            assert np.abs(hands_replayed[i] - hands_recorded[i]).mean() < 1.5
