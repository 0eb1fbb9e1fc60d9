"""Which of its two camera images a viewer's page shows, judged from the size of its 3-D
view as the browser reports it (viser's ``client.camera.image_width`` / ``image_height``).

viser's browser sends that size with every camera message, and again on every resize of
the 3-D canvas (a ``ResizeObserver``): in device pixels, i.e. CSS pixels times the page's
effective pixel ratio (its ``devicePixelRatio``, lowered while frames are slow). Below
viser's phone breakpoint (36 em) the canvas is the whole page; above it the canvas is
the page less the docked panel and the control panel. The pixel ratio is not reported,
so only the canvas' *aspect* says something certain:

- a canvas wider than ``DESKTOP_MIN_ASPECT`` of its height is a desktop page (a phone's
  page is portrait; a page under 576 CSS px *and* landscape, a tiny window or a small
  phone on its side, is misjudged);
- a canvas narrower than ``PHONE_MAX_ASPECT`` is a phone held upright, or a desktop
  window a little wider than a phone (the canvas then is the page less the panels);
- anything between, and a page that has not reported yet, gets both images every frame
  (the page's own CSS shows the right one).

A judgement can be wrong, so the image a page is judged not to show still reaches it, at
most once per ``HIDDEN_IMAGE_PERIOD_S``: a misjudged page shows a slow camera, never a
blank one.
"""

from __future__ import annotations

import enum

DESKTOP_MIN_ASPECT = 0.8
"""Canvas width / height [1] at and above which the page is judged a desktop."""
PHONE_MAX_ASPECT = 0.65
"""Canvas width / height [1] at and below which the page is judged a phone held upright."""
HIDDEN_IMAGE_PERIOD_S = 1.0
"""Least time between two images sent for the view a page is judged not to show [s]."""


class Layout(enum.Enum):
    """What a viewer's page is judged to show."""

    UNKNOWN = "unknown"
    """Both images (not reported yet, or in doubt)."""
    DESKTOP = "desktop"
    """The docked image; the phone copy only now and then."""
    PHONE = "phone"
    """The phone copy; the docked image behind its folded bar only now and then."""


def layout_of(canvas_width_px: int, canvas_height_px: int) -> Layout:
    """The layout of a page whose 3-D canvas is ``canvas_width_px`` x ``canvas_height_px``
    [device px] (0 x 0 before the browser reports; anything not positive is in doubt)."""
    if canvas_width_px <= 0 or canvas_height_px <= 0:
        return Layout.UNKNOWN
    aspect = canvas_width_px / canvas_height_px
    if aspect >= DESKTOP_MIN_ASPECT:
        return Layout.DESKTOP
    if aspect <= PHONE_MAX_ASPECT:
        return Layout.PHONE
    return Layout.UNKNOWN
