"""Fixtures used by the whole suite.

Test data ships in ``tests/data`` (see ``tests/data/NOTICE``). The original rig's chessboard
photos carry no licence to redistribute: their tests read the folder named by
``HANDSFREE_RIG_PHOTOS`` and skip, saying so, when it is unset; synthetic views that ship cover
the same behaviour. When ``CI`` is set, missing data, weights or browser are failures, not
skips: a green CI must have run everything.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
IN_CI = bool(os.environ.get("CI"))


def missing(reason: str) -> None:
    """Skip the test locally; fail it in CI, where everything must be present."""
    if IN_CI:
        pytest.fail(f"{reason} (CI is set, so this is a failure)", pytrace=False)
    pytest.skip(reason)


TESTDATA = REPO_ROOT / "tests" / "data"
RIG_PHOTOS_ENV = "HANDSFREE_RIG_PHOTOS"


@pytest.fixture(scope="session")
def testdata() -> Path:
    """The project's test data ``tests/data`` (``hands/``: 20 photos and their reference)."""
    if not (TESTDATA / "hands" / "mediapipe_reference.json").is_file():
        pytest.fail(f"{TESTDATA / 'hands'} is incomplete; it is part of the repository",
                    pytrace=False)
    return TESTDATA


@pytest.fixture(scope="session")
def rig_photos_dir() -> Path:
    """The folder of the original rig's 10 chessboard photos (9×6 inner corners, 1920×1080),
    named by ``HANDSFREE_RIG_PHOTOS``; not redistributable, so not in the repository."""
    value = os.environ.get(RIG_PHOTOS_ENV)
    if not value:
        missing(f"{RIG_PHOTOS_ENV} is not set: point it at a folder holding the original "
                "Hands-Free rig's chessboard_9x6 photos (Image6.png …) to run this test on them")
    path = Path(value)
    if not sorted(path.glob("Image*.png")):
        missing(f"{RIG_PHOTOS_ENV}={value} holds no Image*.png chessboard photos")
    return path


@pytest.fixture(scope="session")
def hands_reference(testdata) -> dict[str, list[dict]]:
    """What the official MediaPipe 0.10.21 runtime found in ``testdata/hands``: image name →
    hands, each with ``label`` ("Left"/"Right"), ``score`` and ``px`` (21 × [x px, y px, z])."""
    return json.loads((testdata / "hands" / "mediapipe_reference.json").read_text())["images"]


@pytest.fixture(scope="session")
def model_paths() -> dict[str, Path]:
    """Paths of the four verified MediaPipe model files (no download in tests)."""
    from app.errors import ModelError
    from app.perception.weights import MODEL_FILES, model_path

    try:
        return {name: model_path(name, download=False) for name in MODEL_FILES}
    except ModelError as exc:
        missing(f"model weights unavailable, run 'handsfree models fetch': {exc}")
        raise


@pytest.fixture(scope="session")
def sawyer_meshes() -> Path:
    """The cached, verified folder of Rethink's Sawyer description, gripper and pedestal
    meshes (no download in tests)."""
    from app.robot.description import cached_description, how_to_fetch

    folder = cached_description("sawyer")
    if folder is None:
        missing(f"Rethink's Sawyer meshes are not cached: {how_to_fetch('sawyer')}")
    return folder


@pytest.fixture(scope="session")
def chromium_path() -> str:
    """Debian's Chromium, for Playwright's ``executable_path``."""
    path = os.environ.get("HANDSFREE_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    if not Path(path).exists():
        missing("chromium not installed (apt-get install chromium)")
    return path


@pytest.fixture(scope="session")
def hand_tracker(model_paths):
    """``make(max_hands=2, backend="auto")``: a ``HandTracker("full")`` on the CPU (``auto``
    is the runtime measured fastest on this CPU), built once per session and set, reset (no
    tracked hands), on every call."""
    from app.perception import HandTracker

    cache = {}

    def make(max_hands: int = 2, backend: str = "auto"):
        key = (max_hands, backend)
        if key not in cache:
            cache[key] = HandTracker("full", device="cpu", max_hands=max_hands, backend=backend)
        cache[key].reset()
        return cache[key]

    return make


CHROMIUM_ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
]
"""Flags for Chromium on this closed network (no background connections)."""


@pytest.fixture(scope="session")
def playwright():
    """Playwright's sync API, started once per session (a second ``sync_playwright()`` on
    this thread while it runs fails: take ``browser`` or this fixture instead)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        yield p


@pytest.fixture(scope="session")
def browser(playwright, chromium_path, tmp_path_factory):
    """One headless Chromium (``CHROMIUM_ARGS``) for the whole session; each
    ``browser.new_page()`` is a fresh context (own cookies, storage and viewport). One
    process keeps ANGLE's compiled shaders, so only the first page pays SwiftShader's
    compile of the page's 3-D view (tens of seconds on a busy 2-core machine). It runs at
    the tests' priority (``at_test_priority``)."""
    executable = at_test_priority(chromium_path, tmp_path_factory.mktemp("chromium"))
    b = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
    yield b
    b.close()


PAGE_FRAME_HZ = 5.0
"""Animation frames a test page draws per second at most (see :func:`new_page`)."""
_FRAMES_AT_MOST = """(periodMs => {
    const draw = window.requestAnimationFrame.bind(window);
    let last = 0;
    window.requestAnimationFrame = callback => setTimeout(
        () => draw(t => { last = performance.now(); callback(t); }),
        Math.max(0, last + periodMs - performance.now()));
    window.cancelAnimationFrame = id => clearTimeout(id);
})(%r)"""


def new_page(browser, frame_hz: float = PAGE_FRAME_HZ, **options):
    """A fresh page (its own context; ``options`` as Playwright's ``browser.new_page``)
    whose animation frames, and with them the 3-D view's redraws, come at most ``frame_hz``
    times a second: a slow display. Headless Chromium draws WebGL in software
    (SwiftShader), and a page redrawing as fast as it can takes a core from the app under
    test; the page's widgets, websockets and timers run as they always do."""
    page = browser.new_page(**options)
    page.add_init_script(_FRAMES_AT_MOST % (1000.0 / frame_hz))
    return page


def new_context(browser, frame_hz: float = PAGE_FRAME_HZ, **options):
    """A browser context whose pages draw as :func:`new_page`'s do."""
    context = browser.new_context(**options)
    context.add_init_script(_FRAMES_AT_MOST % (1000.0 / frame_hz))
    return context


@pytest.fixture(scope="module")
def demo_app(request):
    """The app on the demo source, one per test module: ``apphelpers.make_app(**kwargs)``
    with the module's ``DEMO_APP_KWARGS`` (e.g. ``{"robot_shapes": True}``; none: as a
    user runs it). Tests that change its settings (mode, Enable, e-stop) put them back."""
    from apphelpers import make_app  # tests/apphelpers.py

    app = make_app(**getattr(request.module, "DEMO_APP_KWARGS", {}))
    yield app
    app.stop()


@pytest.fixture(scope="module")
def one_page(browser, demo_app):
    """The module's ``apphelpers.OnePage`` of its ``demo_app``: one page open at a time."""
    from apphelpers import OnePage  # tests/apphelpers.py

    pages = OnePage(browser, demo_app)
    yield pages
    pages.close()


@pytest.fixture
def pages(one_page):
    """The module's ``OnePage``, its page put back as opened after the test."""
    yield one_page
    one_page.done()


def at_test_priority(chromium: str, folder: Path) -> str:
    """An executable that runs ``chromium`` without CAP_SYS_NICE, or ``chromium`` itself
    where that cannot be dropped (or the tests lack it anyway). Run as root, Chromium
    raises its GPU process to nice -8; its software WebGL then takes the cores from the
    app's server and Playwright (and, on a shared machine, from everyone's niced work)."""
    setpriv = shutil.which("setpriv")
    drop = ["--bounding-set", "-sys_nice", "--inh-caps", "-sys_nice"]
    if os.geteuid() != 0 or setpriv is None:
        return chromium
    try:
        subprocess.run([setpriv, *drop, "true"], check=True, capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return chromium
    wrapper = folder / "chromium-at-test-priority"
    wrapper.write_text(f"#!/bin/sh\nexec {shlex.join([setpriv, *drop, chromium])} \"$@\"\n")
    wrapper.chmod(0o755)
    return str(wrapper)


@contextmanager
def without_robot_meshes(active: bool = True):
    """While active, no robot description resolves (an empty cache, no ROS packages), so an
    app built inside draws the robot's simple shapes; the hand models stay where they are.
    For tests of the panel: Rethink's meshes (146k triangles) cost headless Chromium's
    software WebGL about 1 s of CPU a frame against 0.2 s for the shapes (1280x720,
    measured), which slows every page query; ``test_robot_render.py`` tests the meshes."""
    if not active:
        yield
        return
    from app.errors import ModelError
    from app.perception.weights import MODEL_FILES, model_path

    with tempfile.TemporaryDirectory(prefix="handsfree-no-meshes-") as empty, \
            pytest.MonkeyPatch.context() as mp:
        try:
            mp.setenv("HANDSFREE_MODEL_DIR",
                      str(model_path(next(iter(MODEL_FILES)), download=False).parent))
        except ModelError:
            pass  # no cached models: a test that needs them says so itself
        mp.setenv("HANDSFREE_CACHE_DIR", empty)
        mp.setenv("ROS_PACKAGE_PATH", "")
        yield


def wait_until(predicate, timeout_s: float = 15.0, what: str = "condition",
               poll_s: float = 0.05):
    """``predicate()``'s first truthy value, polled every ``poll_s`` [s]; AssertionError
    naming ``what`` after ``timeout_s`` [s]."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(poll_s)
    raise AssertionError(f"{what} not met within {timeout_s} s")


def settled_box(measure, still_s: float = 0.5, timeout_s: float = 20.0) -> dict:
    """The box ``measure()`` returns (e.g. a locator's ``bounding_box``; None: not there)
    once it has held still for ``still_s`` [s]. viser streams a page's widgets in over its
    first moments (and a phone's bottom sheet slides up), so a box measured before that is
    of a page still being built."""
    boxes: list = [None]

    def still():
        time.sleep(still_s)  # time passing: the box holds still for still_s
        boxes.append(measure())
        return boxes[-1] if boxes[-1] is not None and boxes[-1] == boxes[-2] else None
    return wait_until(still, timeout_s=timeout_s, what="a box that holds still")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_port_pair() -> int:
    """A TCP port on 127.0.0.1 that is free right now and whose next port is free too:
    the API's port for an app that serves its e-stop port on the next one (its default).
    Another process may hold the port after any single free one."""
    for _ in range(100):
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as first, \
                socket.socket(socket.AF_INET, socket.SOCK_STREAM) as second:
            first.bind(("127.0.0.1", 0))
            port = first.getsockname()[1]
            if port >= 65535:
                continue
            try:
                second.bind(("127.0.0.1", port + 1))
            except OSError:
                continue
            return port
    raise RuntimeError("no two adjacent free TCP ports on 127.0.0.1 in 100 tries")


def ctrl_c_reaches_it() -> None:
    """``preexec_fn`` of a child that a test stops with SIGINT (Ctrl-C): SIGINT back at its
    default, as a terminal's foreground command has it. A shell starts a background job
    (``pytest … &``) with SIGINT ignored and every child inherits that; Python then installs
    no KeyboardInterrupt, and the child never hears the test's Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


MYPY_RUN = pytest.StashKey[subprocess.Popen]()
"""The background type check the session started (``tests/typecheck.py``)."""


def pytest_collection_finish(session) -> None:
    """Start the type check now when the session will run it: it then uses the core the
    other tests leave idle, and its test only collects the verdict. Not in a pytest-xdist
    worker: there the controller starts it, once for all workers."""
    from typecheck import TEST_ID, start_mypy

    if hasattr(session.config, "workerinput") or session.config.option.collectonly:
        return
    if any(item.nodeid == TEST_ID for item in session.items):
        session.config.stash[MYPY_RUN] = start_mypy(IN_CI)


XDIST_MAX_WORKERS = 4
"""``-n auto``'s most workers (pyproject's addopts; measured on 2 cores only): each worker
drives its own Chromium, whose software WebGL takes cores of its own, beside the app under
test and a Python holding torch and the hand models."""


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_auto_num_workers(config) -> int:
    """``-n auto``: one worker per core this process may use, at most
    ``XDIST_MAX_WORKERS``; ``PYTEST_XDIST_AUTO_NUM_WORKERS`` (a number) chooses instead."""
    chosen = os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS", "")
    if chosen.isdigit():
        return int(chosen)
    return max(1, min(len(os.sched_getaffinity(0)), XDIST_MAX_WORKERS))


MYPY_FOLDER = pytest.StashKey[Path]()
"""The folder of the xdist controller's type check (``typecheck.start_mypy_into``)."""


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node) -> None:
    """In the xdist controller, before each worker starts: tell it where the type check's
    verdict will be."""
    config = node.config
    if MYPY_FOLDER not in config.stash:
        config.stash[MYPY_FOLDER] = Path(tempfile.mkdtemp(prefix="handsfree-mypy-"))
    from typecheck import WORKER_INPUT_KEY

    node.workerinput[WORKER_INPUT_KEY] = str(config.stash[MYPY_FOLDER])


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_node_collection_finished(node, ids) -> None:
    """In the xdist controller: start the type check once, when the first worker that
    collected its test says so (every worker collects every test)."""
    from typecheck import TEST_ID, start_mypy_into

    config = node.config
    if MYPY_RUN not in config.stash and TEST_ID in ids and not config.option.collectonly:
        config.stash[MYPY_RUN] = start_mypy_into(config.stash[MYPY_FOLDER], IN_CI)


def pytest_unconfigure(config) -> None:
    """Stop a type check still running and remove the controller's verdict folder."""
    if MYPY_RUN in config.stash and config.stash[MYPY_RUN].poll() is None:
        config.stash[MYPY_RUN].kill()
        config.stash[MYPY_RUN].wait()
    if MYPY_FOLDER in config.stash:
        shutil.rmtree(config.stash[MYPY_FOLDER], ignore_errors=True)


def pytest_collection_modifyitems(config, items) -> None:
    """Every browser test is also ``slow``, so ``-m "not slow"`` stays the quick loop; the
    files with browser tests, the longest, run first (each file's tests in their order),
    so xdist's workers do not end on one long file while the other waits."""
    browser_files = set()
    for item in items:
        if item.get_closest_marker("browser") is not None:
            item.add_marker(pytest.mark.slow)
            browser_files.add(item.path)
    items.sort(key=lambda item: item.path not in browser_files)
