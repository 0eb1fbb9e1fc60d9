"""Turning the viewers' 3-D views to what a wizard step asks them to drag.

The control panel floats over the right side of a desktop page's 3-D canvas (at 1280×720
it covers the right 42 % of it) and a phone's bottom sheet over the lower part, so a
point at the canvas' middle can sit behind the panel. Step 3 calls
:func:`bring_into_view` when it opens: each viewer's camera keeps its direction and moves
so the gizmo shows in the uncovered part. The viewers' *initial* camera is the page's
(``app.ui.page.scene``); this moves a camera only when a step opens.
"""

from __future__ import annotations

import numpy as np
import viser

from app.ui.page.viewer_layout import DESKTOP_MIN_ASPECT

GIZMO_AT = (0.3, 0.5)
"""Where a desktop page's canvas shows the point: fractions of its width and height from
the top left (left of the middle, clear of the control panel)."""
GIZMO_AT_PHONE = (0.5, 0.3)
"""The same on a phone (a portrait canvas, the sheet over its lower part)."""
VIEW_DISTANCE_M = (1.0, 1.8)
"""The camera's distance from its look-at point is kept within this range [m]."""


def camera_for(position: np.ndarray, look_at: np.ndarray, up: np.ndarray,
               point: np.ndarray, fov_rad: float, aspect: float,
               at: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(position, look_at) [m] of a camera that looks the way it does now (``position`` →
    ``look_at``, ``up``), from a distance in :data:`VIEW_DISTANCE_M`, and sees ``point``
    (3,) [m] at ``at`` (fractions of its image's width and height from the top left);
    ``fov_rad`` is its vertical field of view [rad], ``aspect`` width / height [1]."""
    forward = np.asarray(look_at, float) - np.asarray(position, float)
    distance = float(np.clip(np.linalg.norm(forward), *VIEW_DISTANCE_M))
    forward = forward / max(float(np.linalg.norm(forward)), 1e-9)
    right = np.cross(forward, np.asarray(up, float))
    if np.linalg.norm(right) < 1e-9:  # looking straight along up: any right will do
        right = np.cross(forward, [1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    upward = np.cross(right, forward)
    half_h = distance * np.tan(fov_rad / 2)  # half the view's height at the point [m]
    ndc_x, ndc_y = 2 * at[0] - 1, 1 - 2 * at[1]  # toward the image's right, its top
    centre = (np.asarray(point, float) - ndc_x * half_h * aspect * right
              - ndc_y * half_h * upward)
    return centre - forward * distance, centre


def bring_into_view(server: viser.ViserServer, point: np.ndarray) -> None:
    """Move every viewer's camera (those whose page has reported one) so ``point`` (3,)
    [m, scene frame] shows at :data:`GIZMO_AT` (:data:`GIZMO_AT_PHONE` on a portrait
    canvas), looking the way it did."""
    for client in server.get_clients().values():
        try:
            camera = client.camera
            pose = (camera.position, camera.look_at, camera.up_direction)
            fov, aspect = float(camera.fov), float(camera.aspect)
        except AssertionError:  # its page has not reported its camera yet
            continue
        at = GIZMO_AT if aspect >= DESKTOP_MIN_ASPECT else GIZMO_AT_PHONE
        position, look_at = camera_for(*pose, point, fov, aspect, at)
        with client.atomic():  # the page moves its look-at point with a new position:
            # the position first, then the point it looks at
            camera.position = (float(position[0]), float(position[1]), float(position[2]))
            camera.look_at = (float(look_at[0]), float(look_at[1]), float(look_at[2]))
