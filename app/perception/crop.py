"""Affine crops of rotated regions into model inputs, and the way back.

Both models look at an image region warped to a fixed size: the palm detector at the whole
frame letterboxed to 192×192 (zero border), the landmark model at a rotated square around
the hand warped to 224×224 (border pixels repeated). As in MediaPipe's OpenCV
``ImageToTensorCalculator``, the corners of the region map onto the corners of the output
(pixel centres at integer coordinates) and interpolation is bilinear on the 8-bit image.

Coordinates: image (u, v) in [px], u right, v down; crop (x, y) in [px] of the output.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from app.types import Roi


@dataclass(frozen=True)
class Crop:
    """An affine map between the input image and a model input.

    M_crop_image: (2, 3) float64, maps image (u, v, 1) into crop (x, y) in [px].
    M_image_crop: (2, 3) float64, the inverse: crop (x, y, 1) into image (u, v).
    size_px: (width, height) of the crop in [px].
    """

    M_crop_image: np.ndarray
    M_image_crop: np.ndarray
    size_px: tuple[int, int]

    def to_image(self, points_crop: np.ndarray) -> np.ndarray:
        """points_crop: (N, 2) in [px] of the crop. Returns (N, 2) float64 in [px] of the image."""
        pts = np.asarray(points_crop, dtype=np.float64)
        return pts @ self.M_image_crop[:, :2].T + self.M_image_crop[:, 2]


def crop_for_roi(roi: Roi, size_px: tuple[int, int]) -> Crop:
    """The affine map that sends ``roi`` onto a ``size_px`` (width, height) crop.

    A point at (lx, ly) in the ROI's own frame (origin at its centre, axes rotated by
    ``roi.rotation_rad``) sits at ``center + R(rotation) @ (lx, ly)`` in the image and at
    ``((lx + w/2) · out_w / w, (ly + h/2) · out_h / h)`` in the crop.
    """
    out_w, out_h = size_px
    w, h = (float(s) for s in roi.size_px)
    c, s = math.cos(roi.rotation_rad), math.sin(roi.rotation_rad)
    sx, sy = w / out_w, h / out_h
    cu, cv = (float(x) for x in roi.center_px)
    # linear = R(rotation) @ diag(sx, sy); its inverse diag(1/sx, 1/sy) @ R(rotation)^T.
    ou = cu - (c * w / 2 - s * h / 2)
    ov = cv - (s * w / 2 + c * h / 2)
    M_image_crop = np.array([[c * sx, -s * sy, ou], [s * sx, c * sy, ov]])
    M_crop_image = np.array([[c / sx, s / sx, -(c * ou + s * ov) / sx],
                             [-s / sy, c / sy, (s * ou - c * ov) / sy]])
    return Crop(M_crop_image, M_image_crop, (int(out_w), int(out_h)))


def letterbox_roi(image_hw: tuple[int, int]) -> Roi:
    """The square region that letterboxes a whole image: same centre, side = longer side.

    image_hw: (height, width) of the image in [px].
    """
    height, width = image_hw
    side = float(max(height, width))
    return Roi(np.array([width / 2.0, height / 2.0]), np.array([side, side]), 0.0)


def warp(image: np.ndarray, crop: Crop, replicate_border: bool) -> np.ndarray:
    """Cut ``crop`` out of ``image``.

    image: (H, W, C) uint8.
    replicate_border: repeat edge pixels outside the image (else fill with zeros).
    Returns (out_h, out_w, C) uint8.
    """
    border = cv2.BORDER_REPLICATE if replicate_border else cv2.BORDER_CONSTANT
    return cv2.warpAffine(image, crop.M_crop_image, crop.size_px, flags=cv2.INTER_LINEAR,
                          borderMode=border, borderValue=0)


def to_model_input(crops_bgr: list[np.ndarray]) -> np.ndarray:
    """Stack BGR uint8 crops into the models' input batch.

    crops_bgr: each (h, w, 3) uint8 BGR, all the same size.
    Returns (B, h, w, 3) float32 RGB in [0, 1], C-contiguous.
    """
    # OpenCV swaps the channels on the 8-bit crop and casts and scales it into the batch in
    # one pass (bit-identical to casting, then multiplying by float32(1/255); a reversed-
    # stride view ``[..., ::-1].astype`` is several times slower).
    h, w, channels = crops_bgr[0].shape
    batch = np.empty((len(crops_bgr), h, w, channels), np.float32)
    for crop, out in zip(crops_bgr, batch):
        rgb = cv2.cvtColor(crop, cv2.COLOR_BGR2RGB).reshape(h, w * channels)
        cv2.multiply(rgb, 1.0, out.reshape(h, w * channels), scale=1.0 / 255.0,
                     dtype=cv2.CV_32F)
    return batch
