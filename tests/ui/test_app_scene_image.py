"""The camera image laid onto W in the 3-D scene: what the page sends is the table as the
camera sees it, warped through the calibrated chain."""

from __future__ import annotations

import cv2
import numpy as np
from apphelpers import RawViewer, make_app, wait_until

from app.config import DEFAULT_PROFILE
from app.geometry.mapper import HandMapper
from app.geometry.profile import CalibrationProfile


def _sent_texture(handle) -> np.ndarray:
    """The image bytes viser sends to the client for ``handle``, decoded (RGB)."""
    data = np.frombuffer(handle._data, np.uint8)
    return cv2.imdecode(data, cv2.IMREAD_COLOR)[:, :, ::-1]


def _expected(mapper, size_m, image_bgr, shape) -> np.ndarray:
    """Each texel's colour looked up directly: texel → point on W → pixel (nearest)."""
    rows, cols = shape
    w, h = size_m
    rr, cc = np.mgrid[0:rows, 0:cols]
    xy = np.stack([(cc.ravel() + 0.5) * w / cols, h - (rr.ravel() + 0.5) * h / rows], 1)
    uv = np.round(mapper.workspace_to_pixel(xy)).astype(int)
    ih, iw = image_bgr.shape[:2]
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < iw) & (uv[:, 1] >= 0) & (uv[:, 1] < ih)
    out = np.full((rows * cols, 3), 40, np.uint8)
    out[inside] = image_bgr[uv[inside, 1], uv[inside, 0], ::-1]
    return out.reshape(rows, cols, 3)


def test_the_w_texture_sent_to_the_page_is_the_warped_camera_image() -> None:
    app = make_app(robot_shapes=True)  # the W image is under test, not the meshes
    viewer = None
    try:
        image = app.page.scene_image
        source = app.pipeline.source
        # with nobody watching, the frames are not warped nor encoded for W
        assert source.wait_newer(source.latest().index + 10, 5.0) is not None
        assert image.frames_shown == 0
        viewer = RawViewer(app)
        wait_until(lambda: image.frames_shown >= 3, 20.0, "camera frames on the W image")
        # stop the operator so the frame and the texture are the same picture, and put a
        # red disc on the table where W's point (0.10, 0.55) m lies (top left of W)
        mark_w = np.array([[0.10, 0.55]])
        mark_px = app.mapper.workspace_to_pixel(mark_w)[0]
        app.pipeline.source.add_overlay(lambda img, _rig: cv2.circle(
            img, tuple(int(round(c)) for c in mark_px), 14, (0, 0, 255), -1))
        source.show_hand = False
        # the frame after the next one is drawn without the hand, whenever the flag is read
        assert source.wait_newer(source.latest().index + 1, 5.0) is not None
        shown = image.frames_shown
        wait_until(lambda: image.frames_shown >= shown + 2, 10.0, "the new frames on W")
        frame = source.latest().image_bgr
        sent = _sent_texture(image.handle).astype(int)
        size_m = app.robot_model.config.workspace.size_m
        expected = _expected(app.mapper, size_m, frame, sent.shape[:2]).astype(int)
        assert sent.std() > 15, "the W texture is blank"
        # the table seen by the camera, texel by texel (JPEG and interpolation aside)
        assert np.median(np.abs(sent - expected)) < 12
        # the red disc is on W where it is on the table, not mirrored or shifted
        rows, cols = sent.shape[:2]
        r, c = int((1 - 0.55 / size_m[1]) * rows), int(0.10 / size_m[0] * cols)
        red = sent[:, :, 0] - sent[:, :, 1:].max(axis=2)
        assert red[r - 2:r + 3, c - 2:c + 3].min() > 120
        assert red[rows - 1 - r, c] < 40 and red[r, cols - 1 - c] < 40
        assert np.abs(sent - expected).mean() < 0.5 * np.abs(sent - np.roll(expected, 25, 1)).mean()
        # the node lies on W: its centre is W's centre in R
        centre = app.mapper.workspace_to_robot(np.array([[size_m[0] / 2, size_m[1] / 2]]))[0]
        assert np.linalg.norm(np.asarray(image.handle.position) - centre) < 0.01
    finally:
        if viewer is not None:
            viewer.close()
        app.stop()


def test_a_texture_follows_its_profile() -> None:
    """Texels map through the profile: the pixel each looks up projects back to its point."""
    from app.ui.page.scene_image import WorkspaceTexture

    mapper = HandMapper(CalibrationProfile.load(DEFAULT_PROFILE))
    tex = WorkspaceTexture.build(mapper, (0.45, 0.70), width_px=64)
    rows, cols = tex.map_u.shape
    assert cols == 64 and abs(rows - round(64 * 0.70 / 0.45)) <= 1
    # the texel at the top-left corner looks at W's (0, h) corner, bottom-right at (w, 0)
    uv = mapper.workspace_to_pixel(np.array([[0.0, 0.70], [0.45, 0.0]]))
    assert np.linalg.norm(uv[0] - [tex.map_u[0, 0], tex.map_v[0, 0]]) < 8
    assert np.linalg.norm(uv[1] - [tex.map_u[-1, -1], tex.map_v[-1, -1]]) < 8
