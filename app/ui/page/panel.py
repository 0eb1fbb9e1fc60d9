"""The one protocol of the page's parts: built for a viewer, refreshed from one snapshot.

Every part of the page is a :class:`Panel`: the safety bar, the camera view with its HUD,
the controls, the Record and Scene folders, the 3-D scene and the Calibration tab's veil.
``OperatorPage.panels`` lists them in page order; :class:`app.ui.page.viewers.Viewers`
builds each panel's :class:`ViewerPart` for every viewer that connects, and the UI thread
(``app.ui.teleop_app``) refreshes them all from one :class:`PageSnapshot` a tick: every
panel's shared state first, in page order, then every viewer's parts, in the same order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import viser

from app.seam.snapshot import StateSnapshot
from app.sources import FrameSource


@dataclass(frozen=True)
class PageSnapshot:
    """What one UI tick shows.

    snap: the newest snapshot (with the physics, as the physics has it).
    source: the running frame source; source_spec: its spec as the source dropdown names it.
    new: ``snap`` is another snapshot than the last tick's (the camera and the image on W
        are drawn only then).
    now_s: the tick's monotonic time [s].
    """

    snap: StateSnapshot
    source: FrameSource
    source_spec: str
    new: bool
    now_s: float


class ViewerPart(Protocol):
    """One viewer's widgets of a panel."""

    def refresh(self, page: PageSnapshot) -> None:
        """Show ``page`` and the state in force for this viewer; send only changes."""


class Panel(Protocol):
    """One part of the page (its shared widgets are built by its constructor)."""

    def build(self, client: viser.ClientHandle) -> ViewerPart | None:
        """Build viewer ``client``'s own widgets (viser's per-client GUI), or None when
        the panel has none."""

    def refresh(self, page: PageSnapshot) -> None:
        """Update the shared widgets and state from ``page`` (before the viewers' parts)."""
