"""``handsfree bench page``: the operator's page in headless Chromium, which draws WebGL in
software (SwiftShader), at 1280x720: its frame rate and the time from a click to its
visible effect, for each ``--scene-quality`` asked (default: ``full``, then ``auto``).

For each quality one demo app (Rethink's meshes when cached) runs in this process and one
page opens it. A measuring script in the page (:data:`MEASURE_JS`, the bench's own, not
the app's) counts its animation frames (*page frames/s*) and the frames in which the 3-D
view drew (*3-D frames/s*, any WebGL draw call in that frame) over ``--seconds``; then the
page's E-STOP is clicked ``--clicks`` times: *click → chip* is from the click (this
process's clock) to the first frame after the chip reads E-STOP LATCHED (the page's
clock, the same machine's), *click → 3-D* to the 3-D view's next frame after that. The
e-stop is reset between clicks. *CPU per 3-D frame* is Chromium's processes' CPU time over
the window over its 3-D frames (Linux), what a frame costs whatever the load.
"""

from __future__ import annotations

import argparse
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.bench.stats import load_line, markdown_table, quiet_verdict

VIEWPORT = {"width": 1280, "height": 720}
"""The page's size [CSS px]."""
CHROMIUM_FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--disable-dev-shm-usage")
"""Headless Chromium without a GPU: WebGL in software."""

MEASURE_JS = """(() => {
  const m = window.__hfMeasure = {ticks: 0, glFrames: 0, draws: 0, pending: 0,
                                  chipAt: null, glAt: null};
  const proto = WebGL2RenderingContext.prototype;
  for (const name of ["drawElements", "drawArrays", "drawElementsInstanced",
                      "drawArraysInstanced", "drawRangeElements"]) {
    const draw = proto[name];
    if (draw) proto[name] = function (...args) { m.pending += 1; return draw.apply(this, args); };
  }
  const frame = () => {
    m.ticks += 1;
    if (m.pending) { m.glFrames += 1; m.draws += m.pending; m.pending = 0; }
    requestAnimationFrame(frame);
  };
  requestAnimationFrame(frame);
})();"""
"""The bench's own measuring script, added to the page before it loads."""

_WATCH_CHIP_JS = """() => {
  const m = window.__hfMeasure;
  m.chipAt = null; m.glAt = null;
  const latched = () => {
    const chip = document.querySelector('[data-testid=hf-chip]');
    return chip !== null && chip.textContent.includes('E-STOP');
  };
  const watch = new MutationObserver(() => {
    if (!latched() || m.chipAt !== null) return;
    watch.disconnect();
    requestAnimationFrame(() => {
      m.chipAt = Date.now();
      const seen = m.glFrames;
      const next = () => { if (m.glFrames > seen) m.glAt = Date.now();
                           else requestAnimationFrame(next); };
      requestAnimationFrame(next);
    });
  });
  watch.observe(document.body, {subtree: true, childList: true, characterData: true});
}"""


_ESTOP_BOX_JS = """() => {
  const icon = document.querySelector('button svg.icon-tabler-alert-octagon-filled');
  const r = icon === null ? null : icon.closest('button').getBoundingClientRect();
  return r === null || r.width === 0 ? null
      : {x: r.x, y: r.y, width: r.width, height: r.height};
}"""


@dataclass(frozen=True)
class PageFigures:
    """One page's figures: ``quality`` asked, ``chosen`` (the scene the viewer drew at the
    end), ``load_s`` (goto → the 3-D view's first frames) [s], ``fps`` (page frames/s),
    ``gl_fps`` (3-D frames/s), ``draws`` (WebGL draw calls a 3-D frame), ``click_chip_ms``
    and ``click_3d_ms`` (each click) [ms], ``cpu_ms_per_frame`` (Chromium's CPU per 3-D
    frame [ms], None off Linux) and the 1-minute ``load`` during the window."""

    quality: str
    chosen: str
    load_s: float
    fps: float
    gl_fps: float
    draws: float
    click_chip_ms: tuple[float, ...]
    click_3d_ms: tuple[float, ...]
    cpu_ms_per_frame: float | None
    load: float


def _descendants_cpu_s() -> float | None:
    """CPU time [s] of this process's descendants that are Chromium (Linux /proc)."""
    proc = Path("/proc")
    if not (proc / "self" / "stat").exists():
        return None
    parent, cpu, names = {}, {}, {}
    tick = os.sysconf("SC_CLK_TCK")
    for entry in proc.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        name, rest = stat[stat.index("(") + 1:stat.rindex(")")], stat[stat.rindex(")") + 2:]
        fields = rest.split()
        pid = int(entry.name)
        parent[pid], names[pid] = int(fields[1]), name
        cpu[pid] = (int(fields[11]) + int(fields[12])) / tick
    me, total = os.getpid(), 0.0
    for pid in cpu:
        up = pid
        while up in parent and up not in (0, 1, me):
            up = parent[up]
        if up == me and "chrom" in names[pid]:
            total += cpu[pid]
    return total


def _counts(page) -> tuple[int, int, int]:
    return tuple(page.evaluate("[window.__hfMeasure.ticks, window.__hfMeasure.glFrames, "
                               "window.__hfMeasure.draws]"))


def _wait(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f"{what} not within {timeout_s:g} s")
        time.sleep(0.1)


def _click_estop(page, app, box: dict, timeout_s: float) -> tuple[float, float]:
    """One E-STOP click: (click → chip, click → 3-D) [ms]; the e-stop is reset after."""
    page.evaluate(_WATCH_CHIP_JS)
    t0_ms = time.time() * 1000.0
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    seen: list = [None, None]

    def shown() -> bool:
        seen[:] = page.evaluate("[window.__hfMeasure.chipAt, window.__hfMeasure.glAt]")
        return seen[0] is not None and seen[1] is not None
    _wait(shown, timeout_s, "the E-STOP click's effect")
    app.teleop.reset()
    _wait(lambda: not page.evaluate("document.querySelector('[data-testid=hf-chip]')"
                                    ".textContent.includes('E-STOP')"), timeout_s,
          "the chip after the reset")
    return seen[0] - t0_ms, seen[1] - t0_ms


def chosen_quality(app) -> str:
    """The scene quality each viewer of ``app`` draws, joined (``light``, ``full``)."""
    choices = [app.page.quality.quality(client_id) for client_id in app.server.get_clients()
               if app.page.viewers.get(client_id) is not None]
    return ",".join(choices) or "none"


def measure_page(browser, app, seconds: float = 10.0, clicks: int = 3,
                 timeout_s: float = 300.0, screenshot: Path | None = None) -> PageFigures:
    """Open ``app``'s page in ``browser`` (Playwright's Chromium) at :data:`VIEWPORT` and
    measure it (the module's docstring says what each figure is)."""
    page = browser.new_page(viewport=VIEWPORT)
    try:
        page.add_init_script(MEASURE_JS)
        t0 = time.monotonic()
        page.goto(app.url, timeout=timeout_s * 1000)
        _wait(lambda: _counts(page)[1] >= 5, timeout_s, "the 3-D view's first frames")
        load_s = time.monotonic() - t0
        box: list = [None]

        def estop_found() -> bool:  # one query a poll: Playwright's own polling waits on
            box[0] = page.evaluate(_ESTOP_BOX_JS)  # frames, seconds apart in software
            return box[0] is not None
        _wait(estop_found, timeout_s, "the E-STOP button")
        time.sleep(min(5.0, seconds))  # the viewer's report, its choice, their uploads
        cpu0, (ticks0, gl0, draws0), w0 = _descendants_cpu_s(), _counts(page), time.monotonic()
        time.sleep(seconds)
        cpu1, (ticks1, gl1, draws1), w1 = _descendants_cpu_s(), _counts(page), time.monotonic()
        load = os.getloadavg()[0]
        frames = max(gl1 - gl0, 1)
        cpu = None if cpu0 is None or cpu1 is None else (cpu1 - cpu0) * 1000.0 / frames
        timings = [_click_estop(page, app, box[0], timeout_s) for _ in range(clicks)]
        if screenshot is not None:
            page.screenshot(path=str(screenshot), timeout=timeout_s * 1000)
        return PageFigures(app.config.server.scene_quality, chosen_quality(app), load_s,
                           (ticks1 - ticks0) / (w1 - w0), (gl1 - gl0) / (w1 - w0),
                           (draws1 - draws0) / frames, tuple(t[0] for t in timings),
                           tuple(t[1] for t in timings), cpu, load)
    finally:
        page.close()


def figures_row(f: PageFigures) -> list[object]:
    """``f`` as a row of :data:`HEADER`."""
    cpu = "—" if f.cpu_ms_per_frame is None else f"{f.cpu_ms_per_frame:.0f}"
    return [f.quality, f.chosen, f.load_s, f.fps, f.gl_fps, f"{f.draws:.0f}",
            float(np.median(f.click_chip_ms)), float(np.median(f.click_3d_ms)), cpu,
            f.load]


HEADER = ["--scene-quality", "drawn", "load s", "page frames/s", "3-D frames/s",
          "draws/frame", "click → chip ms (median)", "click → 3-D ms (median)",
          "CPU ms / 3-D frame", "load (1 min)"]


def _demo_app(quality: str):
    from app.config import AppConfig, ServerConfig, SourceConfig
    from app.ui import TeleopApp

    app = TeleopApp(AppConfig(server=ServerConfig(port=0, api_port=0, scene_quality=quality),
                              source=SourceConfig(spec="demo")))
    app.start()
    return app


def cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="handsfree bench page", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quality", action="append", choices=("full", "light", "auto"),
                        help="scene qualities to measure (repeatable; default full, auto)")
    parser.add_argument("--seconds", type=float, default=10.0, help="frame-rate window [s]")
    parser.add_argument("--clicks", type=int, default=3, help="E-STOP clicks per page")
    parser.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium",
                        help="the Chromium executable (default: chromium on PATH)")
    parser.add_argument("--screenshots", type=Path, default=None, metavar="DIR",
                        help="save each page's screenshot into DIR")
    args = parser.parse_args(argv)
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("handsfree bench page needs Playwright: pip install playwright (Chromium "
              "itself comes from the system: apt-get install chromium)")
        return 2
    load_before = os.getloadavg()
    print(load_line("before", load_before))
    rows = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=args.chromium, args=list(CHROMIUM_FLAGS))
        try:
            for quality in args.quality or ["full", "auto"]:
                app = _demo_app(quality)
                try:
                    shot = (None if args.screenshots is None
                            else args.screenshots / f"page_{quality}.png")
                    figures = measure_page(browser, app, args.seconds, args.clicks,
                                           screenshot=shot)
                finally:
                    app.stop()
                rows.append(figures_row(figures))
                print(markdown_table(HEADER, rows[-1:]), flush=True)
        finally:
            browser.close()
    load_after = os.getloadavg()
    print(markdown_table(HEADER, rows))
    print(load_line("after", load_after))
    print(quiet_verdict(load_before[0], load_after[0]))
    return 0
