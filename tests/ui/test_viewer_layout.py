"""Which camera image a page is sent, from its 3-D view's size as Chromium reported it
(device px, measured at the named window sizes and pixel ratios)."""

from __future__ import annotations

import pytest

from app.ui.page.viewer_layout import Layout, layout_of


@pytest.mark.parametrize("canvas_px,window", [
    ((390, 844), "phone 390x844 at ratio 1"), ((780, 1688), "phone 390x844 at ratio 3"),
    ((360, 800), "phone 360x800 (the canvas is the page)")])
def test_an_upright_phone_page_is_a_phone(canvas_px, window) -> None:
    assert layout_of(*canvas_px) is Layout.PHONE, window


@pytest.mark.parametrize("canvas_px,window", [
    ((1076, 1000), "desktop 1600x1000"), ((756, 720), "desktop 1280x720"),
    ((1512, 1440), "desktop 1280x720 at ratio 2"), ((640, 780), "phone on its side 844x390")])
def test_a_landscape_page_is_a_desktop(canvas_px, window) -> None:
    assert layout_of(*canvas_px) is Layout.DESKTOP, window


@pytest.mark.parametrize("canvas_px", [(0, 0), (560, 800), (700, 1000), (-5, 10), (10, 0)])
def test_in_doubt_or_before_a_report_both_images_go(canvas_px) -> None:
    assert layout_of(*canvas_px) is Layout.UNKNOWN
