"""Palm detector outputs → palm detections: decode against the anchors, weighted NMS.

The model emits, for each of its 2016 anchors, 18 raw values (box centre offset x, y, box
width, height, then 7 keypoints as x, y; all in [px] of the 192×192 input) and one score
logit. Decoding and suppression follow MediaPipe's ``palm_detection_cpu.pbtxt``: sigmoid
of the logit clipped to ±100, a score threshold, then *weighted* non-maximum suppression:
each surviving detection's box and keypoints are the score-weighted mean of all the boxes
that overlap it by IoU above the threshold, its score the best one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NUM_PALM_KEYPOINTS = 7
"""Palm keypoints: 0 wrist centre, 1 index MCP, 2 middle MCP, 3 ring MCP, 4 pinky MCP,
5 thumb CMC, 6 thumb MCP (MediaPipe's order)."""

PALM_WRIST = 0
PALM_MIDDLE_MCP = 2


@dataclass(frozen=True)
class PalmDecodeConfig:
    """Options of the decoder and the suppression.

    input_size_px: side of the square model input in [px] (raw values are divided by it).
    score_clip: logits are clipped to [-score_clip, score_clip] before the sigmoid.
    min_score: detections scoring below this probability are dropped.
    nms_iou: boxes overlapping a better one by more than this IoU are merged into it.
    """

    input_size_px: float = 192.0
    score_clip: float = 100.0
    min_score: float = 0.5
    nms_iou: float = 0.3


@dataclass(frozen=True)
class PalmDetection:
    """One palm, in the coordinates the caller chose (normalised model input, or [px]).

    box: (4,) float64 ``(xmin, ymin, xmax, ymax)``.
    keypoints: (7, 2) float64 (x, y), layout of :data:`NUM_PALM_KEYPOINTS`.
    score: detection probability in [0, 1].
    """

    box: np.ndarray
    keypoints: np.ndarray
    score: float


def decode_palms(raw_boxes: np.ndarray, raw_scores: np.ndarray, anchors: np.ndarray,
                 config: PalmDecodeConfig = PalmDecodeConfig()) -> list[PalmDetection]:
    """Decode one image's raw outputs and suppress overlaps.

    raw_boxes: (N, 18) float32, the model's regressors for N anchors.
    raw_scores: (N,) or (N, 1) float32 score logits.
    anchors: (N, 2) float32 anchor centres normalised to [0, 1] (see ``ssd_anchors``).
    Returns the detections, best first, with boxes and keypoints normalised to [0, 1] of the
    model input.
    """
    logits = np.clip(np.asarray(raw_scores, dtype=np.float64).reshape(-1),
                     -config.score_clip, config.score_clip)
    scores = 1.0 / (1.0 + np.exp(-logits))
    keep = np.flatnonzero(scores >= config.min_score)
    if keep.size == 0:
        return []
    raw = np.asarray(raw_boxes, dtype=np.float64)[keep] / config.input_size_px
    anchor = anchors[keep].astype(np.float64)
    centre = raw[:, 0:2] + anchor
    half = raw[:, 2:4] / 2.0
    boxes = np.concatenate([centre - half, centre + half], axis=1)
    keypoints = raw[:, 4:4 + 2 * NUM_PALM_KEYPOINTS].reshape(-1, NUM_PALM_KEYPOINTS, 2)
    keypoints = keypoints + anchor[:, None, :]
    return weighted_nms(boxes, keypoints, scores[keep], config.nms_iou)


def box_iou(box: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """IoU of one box with many.

    box: (4,) ``(xmin, ymin, xmax, ymax)``; boxes: (M, 4) likewise, same units.
    Returns (M,) float64 in [0, 1]; 0 where the union is empty.
    """
    ix = np.clip(np.minimum(box[2], boxes[:, 2]) - np.maximum(box[0], boxes[:, 0]), 0, None)
    iy = np.clip(np.minimum(box[3], boxes[:, 3]) - np.maximum(box[1], boxes[:, 1]), 0, None)
    inter = ix * iy
    area = (box[2] - box[0]) * (box[3] - box[1])
    areas = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    union = area + areas - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def weighted_nms(boxes: np.ndarray, keypoints: np.ndarray, scores: np.ndarray,
                 iou_threshold: float) -> list[PalmDetection]:
    """Weighted non-maximum suppression (MediaPipe's ``WEIGHTED`` algorithm).

    boxes: (M, 4) ``(xmin, ymin, xmax, ymax)``; keypoints: (M, K, 2); scores: (M,).
    iou_threshold: candidates overlapping the current best by more than this are merged.
    Returns merged detections, best score first.
    """
    order = np.argsort(-scores, kind="stable")
    remaining = order
    out: list[PalmDetection] = []
    while remaining.size:
        best = remaining[0]
        overlap = box_iou(boxes[best], boxes[remaining]) > iou_threshold
        overlap[0] = True
        members = remaining[overlap]
        weights = scores[members]
        total = weights.sum()
        box = (boxes[members] * weights[:, None]).sum(axis=0) / total
        kps = (keypoints[members] * weights[:, None, None]).sum(axis=0) / total
        out.append(PalmDetection(box, kps, float(scores[best])))
        remaining = remaining[~overlap]
    return out
