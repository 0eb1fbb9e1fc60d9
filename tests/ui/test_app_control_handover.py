"""Control passes between two viewers, each speaking viser's protocol to the real server:
a release is never undone by a second press (Take control and Release control were one
toggle, so a hurried double press on "Release control" took control straight back and the
other viewer saw "viewer #N has control" with Take control disabled until the
controller's page was reloaded); the other viewer's bar offers Take control at once; a
viewer can ask for control and the controller sees who asks. Run 50 times."""

from __future__ import annotations

import pytest
from apphelpers import PANEL_APP, RawViewer, make_app
from conftest import wait_until

ROUNDS = 50


@pytest.fixture(scope="module")
def app():
    app = make_app(**PANEL_APP)
    yield app
    app.stop()


def _holds(app, viewer: RawViewer) -> bool:
    return app.arbiter.is_viewer_controller(viewer.bar.client_id)


def _offers_take(viewer: RawViewer) -> bool:
    """The viewer's bar, as sent to its page, offers Take control (control is free)."""
    bar = viewer.bar
    return (bar.take.visible and not bar.take.disabled and bar.take.label == "Take control"
            and not bar.release.visible and "Nobody in control" in bar.control.content)


@pytest.mark.slow
def test_a_release_hands_over_every_time(app) -> None:
    a, b = RawViewer(app), RawViewer(app)
    asker = f"viewer #{b.bar.client_id} asks for it"
    try:
        for round_ in range(ROUNDS):
            what = f"round {round_ + 1} of {ROUNDS}"
            a.set(a.bar.take, True)
            wait_until(lambda: _holds(app, a), timeout_s=5, what=f"{what}: A in control")
            wait_until(lambda: a.bar.release.visible and not a.bar.take.visible, timeout_s=5,
                       what=f"{what}: A's bar offers Release control")
            # B asks; A's bar says who asks, B's that it asked
            b.set(b.bar.take, True)
            wait_until(lambda: app.arbiter.request is not None, timeout_s=5,
                       what=f"{what}: B's request recorded")
            assert _holds(app, a), f"{what}: a request took control from the controller"
            wait_until(lambda: asker in a.bar.control.content, timeout_s=5,
                       what=f"{what}: the controller sees the request")
            wait_until(lambda: "you asked for it" in b.bar.control.content
                       and b.bar.take.label == "Request control", timeout_s=5,
                       what=f"{what}: the asker sees it asked")
            a.set(a.bar.release, True)  # a hurried double press
            a.set(a.bar.release, True)
            wait_until(lambda: app.arbiter.holder is None, timeout_s=5,
                       what=f"{what}: control released")
            wait_until(lambda: _offers_take(b), timeout_s=5,
                       what=f"{what}: B offered Take control after the release")
            assert app.arbiter.holder is None, f"{what}: the second press took control back"
            assert app.arbiter.request is None, f"{what}: the request outlived the release"
            b.set(b.bar.take, True)
            wait_until(lambda: _holds(app, b), timeout_s=5, what=f"{what}: B took control")
            b.set(b.bar.release, True)
            wait_until(lambda: _offers_take(a) and _offers_take(b), timeout_s=5,
                       what=f"{what}: both offered Take control")
    finally:
        a.close()
        b.close()
