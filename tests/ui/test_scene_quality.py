"""``--scene-quality auto|full|light``: what the shared scene is lit with, what a viewer's
report makes the server send that viewer, the reports' parsing as untrusted input and the
rule that picks (``app.ui.page.scene_quality``). The page's frame rate in Chromium is
measured in ``test_page_speed.py``."""

from __future__ import annotations

import json
import time

import pytest
from apphelpers import RawViewer, make_app, wait_until

from app.config import ServerConfig
from app.errors import ConfigError
from app.ui.page.quality_panel import FRAME_MARGIN
from app.ui.page.scene_quality import (
    LIGHT_IMAGE_PERIOD_S,
    SLOW_FPS,
    SLOW_REPORTS,
    RenderReport,
    ViewerQuality,
    decide,
    initial_choice,
    is_software,
    probe_html,
)
from app.ui.serve import build_parser, config_from_args

SWIFTSHADER = ("ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device (Subzero) (0x0000C0DE)), "
               "SwiftShader driver)")
GPU = "ANGLE (NVIDIA, NVIDIA GeForce RTX 3060 Direct3D11 vs_5_0 ps_5_0, D3D11)"


def _report(renderer: str, fps: float | None, seq: int = 1) -> RenderReport:
    return RenderReport(renderer, fps, seq)


def _lighting(messages: list[dict]) -> dict[str, dict]:
    return {m["type"]: m for m in messages
            if m.get("type") in ("EnableLightsMessage", "EnvironmentMapMessage")}


@pytest.mark.parametrize("quality", ["auto", "light", "full"])
def test_the_shared_scene_is_lit_for_the_chosen_quality(quality) -> None:
    app = make_app(robot_shapes=True, scene_quality=quality)
    viewer = RawViewer(app, timeout_s=60.0)
    try:
        sent = _lighting(viewer.received_until_marker(app))
    finally:
        viewer.close()
        app.stop()
    if quality == "full":
        assert sent == {}, "full quality keeps viser's own lights, shadows and environment"
    else:  # auto starts every viewer light, until its page reports
        assert sent["EnableLightsMessage"]["enabled"] is True
        assert sent["EnableLightsMessage"]["cast_shadow"] is False
        assert sent["EnvironmentMapMessage"]["hdri_data"] is None


def test_the_option_reaches_the_server_config_and_a_bad_one_is_named() -> None:
    args = build_parser().parse_args(["--scene-quality", "light"])
    assert config_from_args(args).server.scene_quality == "light"
    assert config_from_args(build_parser().parse_args([])).server.scene_quality == "auto"
    with pytest.raises(ConfigError, match="--scene-quality 'low'.*auto, full, light"):
        ServerConfig(scene_quality="low")


def test_a_report_is_parsed_as_untrusted_input() -> None:
    good = json.dumps({"renderer": SWIFTSHADER, "fps": 3.5, "seq": 2})
    assert RenderReport.parse(good) == RenderReport(SWIFTSHADER, 3.5, 2)
    assert RenderReport.parse(json.dumps({"renderer": GPU, "fps": None, "seq": 1})).fps is None
    assert RenderReport.parse(json.dumps({"renderer": "x" * 200, "fps": 1, "seq": 1}))
    long_name = json.dumps({"renderer": "x" * 201, "fps": 1, "seq": 1})
    assert RenderReport.parse(long_name) is None, "longer than any name the page sends"
    for bad in ("", "not json", "[1, 2]", '"text"', "{}",
                '{"renderer": 5, "fps": 1, "seq": 1}',
                '{"renderer": "a\\u0007b", "fps": 1, "seq": 1}',
                '{"renderer": "gpu", "fps": NaN, "seq": 1}',
                '{"renderer": "gpu", "fps": 1e9, "seq": 1}',
                '{"renderer": "gpu", "fps": -1, "seq": 1}',
                '{"renderer": "gpu", "fps": true, "seq": 1}',
                '{"renderer": "gpu", "fps": 30, "seq": 0}',
                '{"renderer": "gpu", "fps": 30, "seq": 1.5}',
                '{"renderer": "gpu", "fps": 30, "seq": true}',
                "{" * 100000):
        assert RenderReport.parse(bad) is None, bad


def test_software_renderers_are_known_and_gpus_are_not() -> None:
    for name in (SWIFTSHADER, "llvmpipe (LLVM 15.0.6, 256 bits)", "Mesa softpipe",
                 "Microsoft Basic Render Driver", "Google SwiftShader"):
        assert is_software(name), name
    for name in (GPU, "Apple M2", "Mali-G78", "Adreno (TM) 730",
                 "ANGLE (Intel, Mesa Intel(R) UHD Graphics 620 (KBL GT2), OpenGL 4.6)"):
        assert not is_software(name), name


def test_auto_picks_light_for_software_and_slow_pages_and_full_for_a_fast_gpu() -> None:
    start = initial_choice("auto")
    assert start.quality == "light"
    soft = decide("auto", start, _report(SWIFTSHADER, None))
    assert soft.quality == "light" and "software" in soft.why
    assert decide("auto", soft, _report(SWIFTSHADER, 60.0, 2)).quality == "light"
    gpu = decide("auto", start, _report(GPU, None))
    assert gpu.quality == "full"
    fast = decide("auto", gpu, _report(GPU, 58.0, 2))
    assert fast.quality == "full" and fast.fps == 58.0
    slow = fast
    for seq in range(SLOW_REPORTS):
        assert slow.quality == "full", "one slow report is not enough"
        slow = decide("auto", slow, _report(GPU, SLOW_FPS - 5.0, 3 + seq))
    assert slow.quality == "light" and f"{SLOW_FPS - 5.0:g} frames/s" in slow.why
    assert decide("auto", slow, _report(GPU, 60.0, 9)).quality == "light", \
        "once light for being slow, a viewer stays light (no flip-flopping)"
    # a fast report between slow ones starts the count again
    again = decide("auto", decide("auto", gpu, _report(GPU, 5.0, 2)), _report(GPU, 50.0, 3))
    assert decide("auto", again, _report(GPU, 5.0, 4)).quality == "full"


@pytest.mark.parametrize("setting", ["full", "light"])
def test_a_forced_quality_is_kept_whatever_the_page_reports(setting) -> None:
    choice = initial_choice(setting)
    for report in (_report(SWIFTSHADER, 1.0), _report(GPU, 60.0), _report(GPU, 2.0)):
        choice = decide(setting, choice, report)
        assert choice.quality == setting
    assert choice.fps == 2.0 and choice.renderer == GPU, "the reports are still read"


def _nodes(messages: list[dict], kind: str, owner: str | None = None) -> set[str]:
    """The nodes named in ``messages`` of ``kind`` for ``owner``'s scene (viser stamps the
    shared scene's with the owner ""; None: any one viewer's own)."""
    return {m["name"] for m in messages if m.get("type") == kind
            and (m.get("owner") == owner if owner is not None else m.get("owner"))}


def _until(viewer: RawViewer, done, timeout_s: float = 60.0) -> list[dict]:
    """What ``viewer`` receives until ``done(all so far)`` (AssertionError after
    ``timeout_s`` [s])."""
    got: list[dict] = []
    deadline = time.monotonic() + timeout_s
    while not done(got):
        assert time.monotonic() < deadline, "the viewer's scene messages did not come"
        got += viewer.received(for_s=0.5)
    return got + viewer.received(for_s=0.3)


def _quality_part(app, before: set[int]) -> ViewerQuality:
    viewer_id = max(set(app.server.get_clients()) - before)

    def part():
        built = app.page.viewers.get(viewer_id)
        return None if built is None else built.part(ViewerQuality)
    return wait_until(part, timeout_s=60.0, what="the viewer's scene-quality part")


@pytest.mark.slow  # two viewers' image rates, each watched over a second or two
def test_a_viewer_without_control_reports_and_only_its_own_scene_changes() -> None:
    app = make_app()  # auto, Rethink's meshes: the shared robot is the light one
    try:
        before = set(app.server.get_clients())
        soft = RawViewer(app, timeout_s=60.0)
        soft_part = _quality_part(app, before)
        before = set(app.server.get_clients())
        gpu = RawViewer(app, timeout_s=60.0)
        gpu_part = _quality_part(app, before)
        shared = {h.name for h in app.scene.handles.urdf._meshes}
        for viewer in (soft, gpu):  # the shared scene first, as every viewer gets it
            _until(viewer, lambda got: shared <= _nodes(got, "GlbMessage", owner=""))
        assert app.arbiter.holder is None, "neither viewer has control"
        soft.set(soft_part.field, json.dumps({"renderer": SWIFTSHADER, "fps": None, "seq": 1}))
        gpu.set(gpu_part.field, json.dumps({"renderer": GPU, "fps": None, "seq": 1}))
        wait_until(lambda: gpu_part.choice.renderer == GPU
                   and soft_part.choice.renderer == SWIFTSHADER, what="both reports read")
        assert soft_part.choice.quality == "light" and gpu_part.choice.quality == "full"
        # the light viewer is sent fewer camera images, the full one every frame
        camera = {part: app.page.viewers.get(part.client_id).camera
                  for part in (soft_part, gpu_part)}
        wait_until(lambda: camera[soft_part].image_period_s == LIGHT_IMAGE_PERIOD_S
                   and camera[gpu_part].image_period_s == 0.0,
                   what="each camera view following its viewer's choice (the next UI tick)")
        # ... and no more than its page draws frames (with a margin), once it says so
        soft.set(soft_part.field, json.dumps({"renderer": SWIFTSHADER, "fps": 4.0, "seq": 2}))
        drawn_period_s = 1.0 / (FRAME_MARGIN * 4.0)
        wait_until(lambda: camera[soft_part].image_period_s == pytest.approx(drawn_period_s),
                   what="the light viewer's images at its page's frame rate")
        sent, start_s = dict(camera[soft_part].sent_images), time.monotonic()
        time.sleep(2.0)
        now, elapsed_s = camera[soft_part].sent_images, time.monotonic() - start_s
        assert now["docked"] - sent["docked"] <= elapsed_s / drawn_period_s + 1
        assert now["docked"] - sent["docked"] >= 0.5 * elapsed_s / drawn_period_s, \
            "the light viewer's camera stalled"
        assert app.page.scene.image_period_s() == 0.0, "a full viewer: every frame on W"
        names = {node.name for node in app.scene.full_robot}
        assert names == shared, "the full meshes take the shared light robot's node names"
        to_gpu = _until(gpu, lambda got: names <= _nodes(got, "GlbMessage"))
        lights = _lighting(to_gpu)
        assert lights["EnableLightsMessage"]["cast_shadow"] is True
        assert lights["EnvironmentMapMessage"]["hdri_data"] is not None
        to_soft = soft.received(for_s=1.0)
        assert _lighting(to_soft) == {} and not _nodes(to_soft, "GlbMessage"), \
            "the other viewer is untouched"
        # two slow reports: the GPU viewer goes back to the shared light scene
        for seq in (2, 3):
            gpu.set(gpu_part.field, json.dumps({"renderer": GPU, "fps": 4.0, "seq": seq}))
        wait_until(lambda: gpu_part.choice.quality == "light", what="slow viewer made light")
        wait_until(lambda: camera[gpu_part].image_period_s == pytest.approx(drawn_period_s),
                   what="the slow viewer's camera images at its page's rate, now light")
        # no viewer on the full scene: the shared image on W at the fastest page's rate
        # (both draw 4 frames/s), never above the light scene's
        assert app.page.scene.image_period_s() == pytest.approx(drawn_period_s)
        assert drawn_period_s > LIGHT_IMAGE_PERIOD_S
        shown, start_s = app.page.scene_image.frames_shown, time.monotonic()
        time.sleep(1.5)
        elapsed_s = time.monotonic() - start_s
        assert app.page.scene_image.frames_shown - shown <= elapsed_s / drawn_period_s + 1
        back = _until(gpu, lambda got: names <= _nodes(got, "RemoveSceneNodeMessage"))
        assert _lighting(back)["EnableLightsMessage"]["cast_shadow"] is False
        # a report that is not one changes nothing
        gpu.set(gpu_part.field, '{"renderer": "gpu", "fps": 1e9, "seq": 4}')
        gpu.received(for_s=0.5)
        assert gpu_part.choice.fps == 4.0
        soft.close()
        gpu.close()
    finally:
        app.stop()


def test_the_probe_is_one_hidden_image_whose_onload_is_the_script() -> None:
    from html.parser import HTMLParser

    uuid = 'a1"b<c'  # viser's ids are plain; the markup must hold whatever it gets
    found: list[dict] = []

    class Images(HTMLParser):
        def handle_starttag(self, tag, attrs):
            if tag == "img":
                found.append(dict(attrs))

    Images().feed(probe_html(uuid))
    (img,) = found
    assert "display:none" in img["style"]
    script = img["onload"]
    assert json.dumps(uuid) in script and "WEBGL_debug_renderer_info" in script
    assert "requestAnimationFrame" in script and "document.hidden" in script
