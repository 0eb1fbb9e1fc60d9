"""Each viewer's scene quality: ``--scene-quality auto`` picks light or full per viewer.

A browser that draws WebGL in software (no GPU, a VM, a remote desktop) ran the full scene
(shadows, environment lighting, 146k triangles of robot) at about one frame a second, and
a click took seconds to show. So every viewer starts on the light scene (the shared one
under ``auto``) and its page reports what it can do: a few lines of script in a hidden
HTML element (:func:`probe_html`) read the WebGL renderer's name (the boot script's,
``app.ui.page.boot_script``, when it ran) and count the page's
animation frames, and write them, every ``REPORT_PERIOD_S``, into a hidden text field of
that viewer's own (viser's only way from a page to the server); a period in which the
page was hidden (another tab: no animation frames) is not reported. :class:`ViewerQuality`
parses each report as untrusted input (:meth:`RenderReport.parse`) and :func:`decide`
picks: a software renderer keeps the light scene; any other gets the full scene (its own
variants of the robot's mesh nodes and its own lights) until ``SLOW_REPORTS`` reports in a
row say its page runs under ``SLOW_FPS``, when it goes back to light for good (no
flip-flopping). ``--scene-quality full`` or ``light`` forces one for every viewer; the
reports are then only read. The choice changes what one viewer draws, never the robot, so
every viewer may send its reports (the gate's ``VIEW``).
"""

from __future__ import annotations

import html
import json
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import viser

from app.security.gate import VIEW
from app.ui.page.light_robot import MeshNode
from app.ui.page.panel import PageSnapshot

SOFTWARE_RENDERERS = ("swiftshader", "llvmpipe", "softpipe", "software", "basic render")
"""Words in a WebGL renderer's name that mean it draws on the CPU (viser's own list, and
Windows' *Microsoft Basic Render Driver*)."""
SLOW_FPS = 20.0
"""A page drawing fewer animation frames a second than this is slow [frames/s]."""
SLOW_REPORTS = 2
"""Slow reports in a row that move a viewer to the light scene."""
REPORT_PERIOD_S = 2.0
"""How often a page reports [s]."""
MAX_RENDERER_CHARS = 200
"""Longest renderer name a page sends (its script cuts it) [characters]."""
MAX_REPORT_CHARS = 400
"""Longest report a page sends [characters]."""
LIGHT_IMAGE_PERIOD_S = 0.1
"""Least time between two camera images to a viewer on the light scene [s]: a page that
draws in software spends a frame's time on each image it decodes and paints."""
REPORT_LABEL = "hf-render-report"
"""The hidden report field's label (its ``<label>`` names it in the page)."""

_PROBE_JS = """(function (uuid, periodMs) {
  var old = window.__hfRenderProbe;
  if (old && old.uuid === uuid) return;
  if (old) clearInterval(old.timer);
  var probe = window.__hfRenderProbe = {uuid: uuid, seq: 0, frames: 0, since: performance.now()};
  var boot = window.__hfBoot;
  var renderer = boot ? boot.renderer : 'unknown';
  if (!boot) try {
    var gl = document.createElement('canvas').getContext('webgl');
    if (!gl) { renderer = 'none'; } else {
      var info = gl.getExtension('WEBGL_debug_renderer_info');
      renderer = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
      var lose = gl.getExtension('WEBGL_lose_context');
      if (lose) lose.loseContext();
    }
  } catch (e) { renderer = 'unknown'; }
  var tick = function () {
    if (window.__hfRenderProbe !== probe) return;
    probe.frames += 1;
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
  document.addEventListener('visibilitychange', function () {
    if (document.hidden) probe.hidden = true;
  });
  var field = function () {
    var el = document.querySelector('label[for="' + uuid + '"]');
    while (el && !el.querySelector('input')) el = el.parentElement;
    return el ? el.querySelector('input') : null;
  };
  var report = function (first) {
    var now = performance.now(), input = field();
    var fps = first ? null : Math.round(probe.frames * 10000 / (now - probe.since)) / 10;
    var hidden = probe.hidden || document.hidden;
    probe.frames = 0;
    probe.since = now;
    probe.hidden = false;
    if (!input || (hidden && !first)) return;
    probe.seq += 1;
    var text = JSON.stringify({renderer: renderer.slice(0, 200), fps: fps, seq: probe.seq});
    Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set.call(input, text);
    input.dispatchEvent(new Event('input', {bubbles: true}));
  };
  setTimeout(function () { report(true); }, 200);
  probe.timer = setInterval(function () { report(false); }, periodMs);
})(%s, %d);"""
_PIXEL = "data:image/gif;base64,R0lGODlhAQABAAAAACH5BAEKAAEALAAAAAABAAEAAAICTAEAOw=="


def probe_html(field_uuid: str, period_s: float = REPORT_PERIOD_S) -> str:
    """The hidden element whose script reports the page's renderer and frame rate into the
    text field ``field_uuid`` (viser's element id), and the rule that hides that field.
    viser sets HTML with ``innerHTML``, which runs no ``<script>``; an image's ``onload``
    runs."""
    script = _PROBE_JS % (json.dumps(field_uuid), int(period_s * 1000))
    label = json.dumps(field_uuid)
    return (f"<style>div:has(> div > div > p > label[for={label}])"
            "{display:none !important;}</style>"
            f'<img alt="" width="1" height="1" style="display:none" src="{_PIXEL}" '
            f'onload="{html.escape(script, quote=True)}">')


@dataclass(frozen=True)
class RenderReport:
    """What one page said about itself: its WebGL ``renderer``'s name, its animation
    frames per second over the last period (``fps``, None in the first report) and the
    report's number ``seq``."""

    renderer: str
    fps: float | None
    seq: int

    @classmethod
    def parse(cls, text: str) -> RenderReport | None:
        """The report in ``text`` (a page's JSON, untrusted), or None when it is not one."""
        if not isinstance(text, str) or len(text) > MAX_REPORT_CHARS:
            return None
        try:
            data = json.loads(text)
        except ValueError:
            return None
        if not isinstance(data, dict):
            return None
        renderer, fps, seq = data.get("renderer"), data.get("fps"), data.get("seq")
        if not isinstance(renderer, str) or len(renderer) > MAX_RENDERER_CHARS \
                or not renderer.isprintable():
            return None
        if fps is not None and (isinstance(fps, bool) or not isinstance(fps, (int, float))
                                or not math.isfinite(fps) or not 0.0 <= fps <= 1000.0):
            return None
        if isinstance(seq, bool) or not isinstance(seq, int) or seq < 1:
            return None
        return cls(renderer, None if fps is None else float(fps), seq)


def is_software(renderer: str) -> bool:
    """Whether the WebGL renderer named ``renderer`` draws on the CPU."""
    name = renderer.lower()
    return any(word in name for word in SOFTWARE_RENDERERS)


@dataclass(frozen=True)
class QualityChoice:
    """The scene one viewer draws: ``quality`` (``full`` or ``light``), ``why`` in words,
    its page's last report (``renderer``, ``fps`` [frames/s]) and how many slow reports
    came in a row."""

    quality: str
    why: str
    renderer: str | None = None
    fps: float | None = None
    slow_in_row: int = 0


def initial_choice(setting: str) -> QualityChoice:
    """A new viewer's scene for ``setting`` (``--scene-quality``), before it reports."""
    if setting == "auto":
        return QualityChoice("light", "light until the page reports its renderer")
    return QualityChoice(setting, f"--scene-quality {setting}")


def decide(setting: str, choice: QualityChoice, report: RenderReport) -> QualityChoice:
    """The viewer's next choice after ``report`` (``setting``: ``--scene-quality``)."""
    slow = report.fps is not None and report.fps < SLOW_FPS
    in_row = choice.slow_in_row + 1 if slow else 0

    def made(quality: str, why: str) -> QualityChoice:
        return QualityChoice(quality, why, report.renderer, report.fps, in_row)
    if setting != "auto":
        return made(choice.quality, choice.why)
    if is_software(report.renderer):
        return made("light", f"software WebGL ({report.renderer})")
    if choice.quality == "light" and choice.renderer is not None:
        return made("light", choice.why)  # once light, light for good
    if in_row >= SLOW_REPORTS:
        return made("light", f"the page ran at {report.fps:g} frames/s (under {SLOW_FPS:g})")
    return made("full", f"WebGL on {report.renderer}")


def configure_lighting(scene: viser.SceneApi, quality: str) -> None:
    """Light ``scene`` (the shared scene or one viewer's) for ``quality``: ``full``,
    viser's lights with shadows and its environment map; ``light``, the lights without
    shadows, no environment map."""
    if quality == "light":
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.configure_environment_map(hdri=None)
    else:
        scene.configure_default_lights(enabled=True, cast_shadow=True)
        scene.configure_environment_map()


class ViewerQuality:
    """One viewer's report field, probe and scene choice (its part of
    ``app.ui.page.quality_panel.QualityPanel``, built inside the container in force).

    client: the viewer; setting: ``--scene-quality``;
    full_robot: the robot's full mesh nodes, drawn as this viewer's own variants while it
        draws the full scene over a light shared one (empty: nothing to swap);
    let: ``let(handle, action)`` of the control gate, or None.
    """

    def __init__(self, client: viser.ClientHandle, setting: str,
                 full_robot: tuple[MeshNode, ...],
                 let: Callable[[object, str], None] | None = None) -> None:
        self._client = client
        self._setting = setting
        self._full_robot = full_robot
        self._lock = threading.Lock()
        self.choice = initial_choice(setting)
        self._robot_nodes: list[viser.SceneNodeHandle] = []
        self.field = client.gui.add_text(REPORT_LABEL, initial_value="")
        if let is not None:
            let(self.field, VIEW)
        self.field.on_update(lambda _e: self._report(self.field.value))
        self.probe = client.gui.add_html(probe_html(self.field._impl.uuid))  # viser's id

    @property
    def client_id(self) -> int:
        """The viewer's viser client id."""
        return self._client.client_id

    def _report(self, text: str) -> None:
        report = RenderReport.parse(text)
        if report is None:
            return
        with self._lock:
            choice = decide(self._setting, self.choice, report)
            if choice.quality != self.choice.quality:
                self._draw(choice.quality)
            self.choice = choice  # once in force

    def _draw(self, quality: str) -> None:
        """This viewer's own lights and robot for ``quality`` (over the light shared scene
        of ``auto``)."""
        scene = self._client.scene
        configure_lighting(scene, quality)
        if quality == "full" and not self._robot_nodes:
            self._robot_nodes = [scene.add_mesh_trimesh(node.name, node.mesh)
                                 for node in self._full_robot]
        elif quality == "light":
            for handle in self._robot_nodes:
                handle.remove()
            self._robot_nodes = []

    def refresh(self, page: PageSnapshot) -> None:
        """Nothing to follow each tick: the page's reports drive the choice."""
