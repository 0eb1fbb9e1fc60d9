"""Helpers of the app tests: a running app on free ports, HTTP requests, hand-photo frames.

(A plain module, not a conftest: this folder is no package, so a conftest here would
shadow the suite-wide ``conftest`` module.)
"""

from __future__ import annotations

import json
import re
import time
import urllib.error
import urllib.request
from pathlib import Path

import cv2
import msgspec
import numpy as np
import viser
import zstandard
from conftest import free_port, new_page, wait_until, without_robot_meshes  # noqa: F401 (tests/conftest.py)
from fake_clock import FakeClock  # noqa: F401 (tests/fake_clock.py)
from websockets.sync.client import connect

from app.seam.snapshot import IkReport, RobotView


def http(method: str, url: str, body: object = None, token: str | None = None,
         raw: bytes | None = None, timeout: float = 10.0) -> tuple[int, dict]:
    """One HTTP request; returns (status, JSON body)."""
    data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
    req = urllib.request.Request(url, data=data, method=method)
    if raw is not None:
        req.add_header("Content-Type", "image/jpeg")
    elif body is not None:
        req.add_header("Content-Type", "application/json")
    if token is not None:
        req.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(req, timeout=timeout) as resp:
            return resp.status, json.loads(resp.read() or b"{}")
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read() or b"{}")


def letterbox(image: np.ndarray, width: int = 640, height: int = 480) -> np.ndarray:
    """``image`` scaled into a black ``width`` x ``height`` [px] canvas, aspect kept."""
    h, w = image.shape[:2]
    s = min(width / w, height / h)
    small = cv2.resize(image, (int(w * s), int(h * s)), interpolation=cv2.INTER_AREA)
    out = np.zeros((height, width, 3), np.uint8)
    y, x = (height - small.shape[0]) // 2, (width - small.shape[1]) // 2
    out[y:y + small.shape[0], x:x + small.shape[1]] = small
    return out


def hand_frames(testdata: Path) -> list[np.ndarray]:
    """640x480 frames of the test data's "four" photos (an open hand in each)."""
    paths = sorted((testdata / "hands").glob("four_*.jpg"))
    return [letterbox(cv2.imread(str(p))) for p in paths]


PANEL_APP = {"robot_shapes": True, "scene_quality": "light"}
"""``make_app`` keywords for tests of the panel, not of the 3-D view's look: the robot's
simple shapes and the light scene cost headless Chromium's software WebGL least."""


def make_app(source=None, tracker=None, robot_shapes: bool = False, *,
             fps: float | None = None, profile=None, bridge: str | None = None, **server):
    """A started TeleopApp on free ports (demo source unless given).

    robot_shapes: draw the robot's simple shapes, not Rethink's meshes
        (``conftest.without_robot_meshes``: for tests of the panel).
    fps: the demo's frame rate in [Hz] (SourceConfig's default if None).
    profile: the calibration profile's path (the default profile if None).
    bridge: the robot bridge (``--bridge``, e.g. ``mujoco``; AppConfig's default if None).
    """
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    port = free_port()
    fps_kw = {} if fps is None else {"fps": fps}
    app_kw = {key: value for key, value in (("profile", profile), ("bridge", bridge))
              if value is not None}
    cfg = AppConfig(server=ServerConfig(port=port, api_port=free_port(), **{"estop_port": 0, **server}),
                    source=SourceConfig(spec="demo", **fps_kw), **app_kw)
    with without_robot_meshes(robot_shapes):
        app = TeleopApp(cfg, source=source, tracker=tracker)
        app.start()
    return app


class PixelMapper:
    """A fake calibration chain: W = pixels / 1000 [m]; R = W lifted to z = 0 (or the given
    offset along the normal)."""

    def snapshot(self):
        return self

    def pixel_to_workspace(self, uv_px):
        return np.asarray(uv_px, float).reshape(-1, 2) / 1000.0

    def workspace_to_robot(self, xy_w):
        xy = np.asarray(xy_w, float)
        return xy if xy.shape[1] == 3 else np.column_stack([xy, np.zeros(len(xy))])

    def robot_to_workspace(self, p_r):
        return np.asarray(p_r, float)[:, :2]


class RecordingRobot:
    """A fake robot port that accepts every target and records why it was told to hold."""

    def __init__(self) -> None:
        self.holds: list[str] = []

    def set_target(self, p_R, timestamp_s):
        return IkReport(q=np.zeros(7), error_m=0.0)

    def hold(self, reason):
        self.holds.append(reason)

    def view(self):
        return RobotView()


class RawViewer:
    """A page speaking viser's protocol over its websocket, with ``origin`` (the page's own
    by default). ``controls`` and ``bar`` are the widgets the app built for this viewer (one
    set per viewer). A refused ``origin`` raises websockets' ``InvalidStatus``."""

    def __init__(self, app, origin: str | None = None, timeout_s: float = 10.0) -> None:
        port = app.server.get_port()
        before = set(app.server.get_clients())
        self.ws = connect(f"ws://127.0.0.1:{port}", origin=origin or f"http://127.0.0.1:{port}",
                          subprotocols=[f"viser-v{viser.__version__}"], open_timeout=5,
                          max_size=None, max_queue=None)  # takes in all the app sends, as a
        # page does: a full queue would stall the server's sends, and the closing handshake
        # behind them would wait out the 10 s close timeout
        self.ws.send(msgspec.msgpack.encode({  # viser counts a client connected from this one
            "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0],
            "position": [0.0, 0.0, 2.0], "fov": 1.0, "near": 0.01, "far": 100.0,
            "image_height": 480, "image_width": 640, "look_at": [0.0, 0.0, 0.0],
            "up_direction": [0.0, 0.0, 1.0]}))
        viewers = app.page.viewers

        def built():
            """This viewer's widgets, once the app has built all of its panel's parts."""
            new = set(app.server.get_clients()) - before
            return viewers.get(max(new)) if new else None  # stored once all are built
        try:
            parts = wait_until(built, timeout_s, "the page's widgets built for the viewer")
        except AssertionError:
            self.ws.close()
            raise
        self.client_id = max(set(app.server.get_clients()) - before)
        self.controls, self.bar = parts.controls.handles, parts.bar

    def set(self, handle, value) -> None:
        """What a page sends when its user changes ``handle`` to ``value``."""
        self.ws.send(msgspec.msgpack.encode({"type": "GuiUpdateMessage",
                                             "uuid": handle._impl.uuid,
                                             "updates": {"value": value}}))

    def received(self, for_s: float = 1.0) -> list[dict]:
        """The messages viser sends this page over ``for_s`` [s] (for tests about what
        arrives over a stretch of time; :meth:`received_until` waits for something)."""
        messages: list[dict] = []
        deadline = time.monotonic() + for_s
        while (left := deadline - time.monotonic()) > 0 and self._receive(messages, left):
            pass
        return messages

    def received_until(self, done, timeout_s: float = 15.0,
                       what: str = "the messages awaited") -> list[dict]:
        """The messages viser sends this page until ``done(messages)`` holds (checked on
        all received so far); AssertionError naming ``what`` after ``timeout_s`` [s]."""
        messages: list[dict] = []
        deadline = time.monotonic() + timeout_s
        while not done(messages):
            left = deadline - time.monotonic()
            if left <= 0 or not self._receive(messages, left):
                raise AssertionError(f"{what} not received within {timeout_s} s")
        return messages

    def received_until_marker(self, app, timeout_s: float = 15.0) -> list[dict]:
        """Everything the app had sent this page (to all viewers or to this one) when
        called: received up to a marker the test sends behind it on both of viser's
        streams (the marker nodes are removed again)."""
        client = app.server.get_clients()[self.client_id]
        marks = (f"/test_marker_{id(self)}_all", f"/test_marker_{id(self)}_own")
        nodes = [scene.add_frame(mark, show_axes=False, visible=False)
                 for scene, mark in zip((app.server.scene, client.scene), marks)]
        messages = self.received_until(
            lambda ms: {m.get("name") for m in ms} >= set(marks), timeout_s,
            "the markers behind the app's messages")
        for node in nodes:
            node.remove()
        return [m for m in messages if m.get("name") not in marks]

    def _receive(self, messages: list[dict], timeout_s: float) -> bool:
        """One websocket frame's messages appended to ``messages`` (decoded from viser's
        wire format: two 8-byte sizes, zstd-compressed msgpack, then the binary buffers);
        False when none came within ``timeout_s`` [s]."""
        try:
            frame = self.ws.recv(timeout=timeout_s)
        except TimeoutError:
            return False
        if not isinstance(frame, str):
            size = int.from_bytes(frame[8:16], "little")
            inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + size])
            messages.extend(msgspec.msgpack.decode(inner)["messages"])
        return True

    def close(self) -> None:
        self.ws.close()


def write_y4m(path: Path, frames: list[np.ndarray], repeats: int, fps: int = 30) -> None:
    """A Y4M (4:2:0) video at ``fps`` of ``frames``, each shown ``repeats`` times, for
    Chromium's fake camera (``--use-file-for-fake-video-capture``)."""
    h, w = frames[0].shape[:2]
    with path.open("wb") as f:
        f.write(f"YUV4MPEG2 W{w} H{h} F{fps}:1 Ip A1:1 C420jpeg\n".encode())
        for image in frames:
            yuv = cv2.cvtColor(image, cv2.COLOR_BGR2YUV_I420).tobytes()
            for _ in range(repeats):
                f.write(b"FRAME\n" + yuv)


_HELD_STILL = """(e, [stillMs, waitMs]) => new Promise((resolve) => {
    const start = performance.now();
    let last = null, since = start;
    const sample = () => {
        if (!e.isConnected) return resolve(null);
        const r = e.getBoundingClientRect(), now = performance.now();
        const box = r.width > 0 && r.height > 0
            ? {x: r.x, y: r.y, width: r.width, height: r.height} : null;
        if (box === null || last === null || box.x !== last.x || box.y !== last.y
                || box.width !== last.width || box.height !== last.height) {
            last = box;
            since = now;
        } else if (now - since >= stillMs) return resolve(box);
        if (now - start >= waitMs) return resolve(null);
        setTimeout(sample, 50);
    };
    sample();
})"""


def settled_in_page(locator, still_s: float = 0.5, timeout_s: float = 20.0) -> dict:
    """The box [CSS px] of the element ``locator`` finds once it has held still for
    ``still_s`` [s], sampled every 50 ms in the page: ``conftest.settled_box``'s answer in
    one round trip, where that takes one each ``still_s`` (a second or more each on a busy
    machine). An element replaced meanwhile (viser re-mounts the panel when the page
    crosses the phone breakpoint) is found again; AssertionError after ``timeout_s`` [s]."""
    deadline = time.monotonic() + timeout_s
    while (left_s := deadline - time.monotonic()) > 0:
        box = locator.evaluate(_HELD_STILL, [still_s * 1000.0, left_s * 1000.0],
                               timeout=left_s * 1000.0)
        if box is not None:
            return box
    raise AssertionError(f"a box that holds still for {still_s} s not met within "
                         f"{timeout_s} s")


_SCROLLED_TO_TOP = """() => { const areas = document.querySelectorAll(
        '[data-scrollarea-viewport], .mantine-ScrollArea-viewport');
    for (const a of areas) a.scrollTop = 0;
    window.scrollTo(0, 0);
    if (document.activeElement) document.activeElement.blur(); }"""


def back_to_start(page, app) -> None:
    """Put ``page``, reused across a module's tests, back as a fresh page of ``app`` shows
    it: nobody in control, the e-stop released, the Teleop tab open with its *Show* folder
    folded, every scrolling area at its top, no element focused, the mouse off the panel.
    The app's own settings (mode, Enable) are the tests' to put back."""
    holder = app.arbiter.holder
    if holder is not None and holder.kind == "viser":
        app.arbiter.release_viewer(int(holder.ident), "test over")
    if app.controller.state.estop:
        app.teleop.reset()
    teleop = page.get_by_role("tab", name="Teleop")
    if teleop.get_attribute("aria-selected") != "true":
        teleop.click()
    wait_until(lambda: teleop.get_attribute("aria-selected") == "true", 10.0, "the Teleop tab")
    outline = page.get_by_role("checkbox", name="Workspace outline (W)")
    if outline.is_visible():
        page.get_by_text("Show", exact=True).click()
        outline.wait_for(state="hidden", timeout=10000)
    page.mouse.move(0, 0)
    page.evaluate(_SCROLLED_TO_TOP)
    wait_until(lambda: page.get_by_role("button", name="Take control").is_enabled(), 10.0,
               "Take control offered again")


ESTOP = re.compile(r"^E-STOP")
"""The E-STOP button's accessible name (its label goes on with the key hint)."""

PHONE = {"width": 390, "height": 844}
"""A phone's viewport [CSS px]."""


def open_page(browser, app, viewport: dict, touch: bool):
    """A page of ``app`` at ``viewport`` (a phone with touch when ``touch``), built."""
    options = {"viewport": viewport}
    if touch:
        options.update(is_mobile=True, has_touch=True)
    page = new_page(browser, **options)
    page.goto(app.url)
    estop = page.get_by_role("button", name=ESTOP)
    estop.wait_for(timeout=90000)  # the session's first page compiles the 3-D view's
    page.get_by_test_id("hf-chip").wait_for(timeout=90000)  # shaders in software first
    settled_in_page(estop)
    return page


class OnePage:
    """A module's pages of ``app``, one open at a time: :meth:`get` reuses the open page,
    resized, where it is of the kind asked for (touch or not: a touch phone needs a context
    of its own), else closes it and opens one (:func:`open_page`); :meth:`done` puts it
    back as opened after a test."""

    def __init__(self, browser, app) -> None:
        self._browser, self._app = browser, app
        self._page, self._touch = None, False

    def get(self, viewport: dict, touch: bool):
        """The page at ``viewport``, a phone with touch when ``touch``, once built."""
        if self._page is not None and self._touch != touch:
            self.close()
        if self._page is None:
            self._page, self._touch = open_page(self._browser, self._app, viewport, touch), touch
        elif self._page.viewport_size != viewport:
            self._page.set_viewport_size(viewport)
            settled_in_page(self._page.get_by_role("button", name=ESTOP))
        return self._page

    def done(self) -> None:
        """The open page back as opened (see ``apphelpers.back_to_start``)."""
        if self._page is not None:
            back_to_start(self._page, self._app)

    def close(self) -> None:
        if self._page is not None:
            self._page.close()
            self._page = None
