"""The hand tracker: palm detection, landmark stage and tracking between frames.

:meth:`HandTracker.detect` treats its image on its own (MediaPipe's static-image mode): the
palm detector looks at the whole frame, every palm found (best first, at most
``max_hands``) becomes a rotated ROI, and the landmark model reads all ROIs in one batch.

:meth:`HandTracker.process` is for video. The ROI of each hand in the next frame comes from
this frame's landmarks. The palm detector runs on every frame while no hand is tracked, on
every ``search_every_frames``-th frame while some but fewer than ``max_hands`` are, and not
while ``max_hands`` are (MediaPipe searches on every frame until ``max_hands`` are found;
we trade up to two frames' delay in finding a second hand for the palm model's time on
the other frames). A palm whose ROI overlaps a tracked hand's ROI (IoU > ``track_iou``) is
that hand again, not a new one; so is a new hand whose landmarks give an ROI overlapping
an older hand's. A hand whose presence drops to ``min_presence`` or below is no longer
tracked. A change of frame size starts over.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from app.checks import Bound, check_ranges
from app.errors import ConfigError, choices_message
from app.images import check_image
from app.perception.anchors import AnchorConfig, ssd_anchors
from app.perception.backend_choice import BackendChoice, choose_cpu_backend
from app.perception.crop import Crop, crop_for_roi, letterbox_roi, to_model_input, warp
from app.perception.landmarks import LandmarkOutputs, hand_from_output
from app.perception.palm import PalmDecodeConfig, PalmDetection, decode_palms
from app.perception.roi import roi_from_landmarks, roi_from_palm, roi_iou
from app.perception.runtime import ModelRunner, load_runner, resolve_backend, runs_on_cpu
from app.perception.weights import model_file_name
from app.types import Hand, Roi, StageTimes

MODELS = ("full", "lite")

PRELOADED_HANDS = 2
"""The landmark model is made ready at start for batches of 1 up to this many hands (or
``max_hands`` if fewer); a larger batch is prepared on its first frame."""

STAGES = ("preprocess", "palm", "landmark", "postprocess")
"""Keys of :attr:`HandTracker.last_timings` (plus ``"total"``), in [ms]."""


@dataclass(frozen=True)
class TrackerConfig:
    """Thresholds of the tracker (MediaPipe Hands' defaults).

    min_detection_score: palm detections below this probability are ignored.
    min_presence: hands whose landmark-model presence is at or below this are dropped.
    nms_iou: palm boxes overlapping a better one by more than this IoU are merged.
    track_iou: a palm ROI overlapping a tracked hand's ROI by more than this IoU is the
        same hand (and one of two tracked ROIs that overlap this much is dropped).
    search_every_frames: while some but fewer than ``max_hands`` hands are tracked, the
        palm detector looks for more on every this-many-th frame (1: every frame, as
        MediaPipe does); with no hand tracked it runs on every frame.
    """

    min_detection_score: float = 0.5
    min_presence: float = 0.5
    nms_iou: float = 0.3
    track_iou: float = 0.5
    search_every_frames: int = 3

    def __post_init__(self) -> None:
        unit = Bound(0.0, 1.0)
        check_ranges(self, {"min_detection_score": unit, "min_presence": unit,
                            "nms_iou": unit, "track_iou": unit,
                            "search_every_frames": Bound(1, integer=True)})


def _usable(roi: Roi) -> bool:
    """A ROI the landmark crop can be cut from: finite, at least one pixel a side."""
    return bool(np.isfinite(roi.center_px).all() and np.isfinite(roi.rotation_rad)
                and np.isfinite(roi.size_px).all() and min(roi.size_px) >= 1.0)


@dataclass
class _Track:
    """A hand followed from frame to frame: the ROI to look in next, the palm-detection
    score of the detection that started it, and its id (-1 in :meth:`HandTracker.detect`)."""

    roi: Roi
    score: float
    track_id: int


@dataclass
class _Timer:
    ms: dict[str, float] = field(default_factory=dict)
    _t: float = field(default_factory=time.perf_counter)

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.ms[stage] = self.ms.get(stage, 0.0) + (now - self._t) * 1e3
        self._t = now


class HandTracker:
    """Finds up to ``max_hands`` hands and their 21 keypoints in BGR frames.

    model: ``"full"`` or ``"lite"`` (MediaPipe's model complexity 1 or 0).
    device: torch device, ``"auto"`` (CUDA when present, else CPU), ``"cpu"``, ``"cuda"``.
    max_hands: most hands reported per frame (≥ 1).
    backend: ``"auto"`` (torch on CUDA when ``device`` resolves to a GPU, else the CPU
        runtime measured fastest on this machine, :mod:`app.perception.backend_choice`),
        ``"openvino"`` (the port exported to OpenVINO, CPU), ``"torch"``
        (the port itself) or ``"litert"`` (the official interpreter; reference and
        benchmarks); see :mod:`app.perception.runtime`.
    num_threads: CPU threads of the runtime (default: the runtime's own default).
    config: thresholds, see :class:`TrackerConfig`.
    """

    def __init__(self, model: str = "full", device: str = "auto", max_hands: int = 2,
                 backend: str = "auto", config: TrackerConfig = TrackerConfig(),
                 num_threads: int | None = None) -> None:
        if model not in MODELS:
            raise ConfigError(choices_message("model", model, MODELS))
        if isinstance(max_hands, bool) or not isinstance(max_hands, int) or max_hands < 1:
            raise ConfigError(f"max_hands must be an integer >= 1, got {max_hands!r}")
        self.backend_choice: BackendChoice | None = None
        """With ``backend="auto"`` on the CPU, the measurement that chose the runtime."""
        if backend == "auto" and runs_on_cpu(device):
            self.backend_choice = choose_cpu_backend(model, num_threads)
            backend = self.backend_choice.backend
        backend = resolve_backend(backend, device)
        self.model = model
        self.max_hands = max_hands
        self.backend = backend
        """The backend that runs the models (``auto`` resolved)."""
        self.config = config
        self._palm: ModelRunner = load_runner(model_file_name("palm", model), backend, device,
                                              num_threads)
        self._landmark: ModelRunner = load_runner(
            model_file_name("landmark", model), backend, device, num_threads,
            batch_sizes=tuple(range(1, min(max_hands, PRELOADED_HANDS) + 1)))
        self.device = str(getattr(self._landmark, "device", "cpu"))
        """Where the models run ("cpu", "cuda:0"…; LiteRT always on the CPU)."""
        self._anchors = ssd_anchors(AnchorConfig(input_size_px=self._palm.input_hw[0]))
        self._decode = PalmDecodeConfig(input_size_px=float(self._palm.input_hw[0]),
                                        min_score=config.min_detection_score,
                                        nms_iou=config.nms_iou)
        self._letterbox: tuple[tuple[int, int], Crop] | None = None
        """The palm detector's crop of the whole frame, and the frame size it was made for."""
        self._tracks: list[_Track] = []
        self._frame_hw: tuple[int, int] | None = None
        self._next_id = 0
        self._frames_unsearched = 0
        """Frames :meth:`process` ran without the palm detector since it last ran."""
        self.last_timings = StageTimes()
        """Per-stage latency of the last call in [ms]: keys of :data:`STAGES` that ran,
        and ``"total"``."""
        self.last_ran_palm = False
        """Whether the last call ran the palm detector."""

    def detect(self, image_bgr: np.ndarray) -> list[Hand]:
        """Hands in one image, with palm detection on the whole image.

        image_bgr: (H, W, 3) uint8 BGR (see :mod:`app.images`).
        Returns hands best detection score first; ``track_id`` is -1. Tracking state of
        :meth:`process` is left as it is.
        """
        timer = _Timer()
        image = check_image(image_bgr)
        palms = self._detect_palms(image, timer)
        rois = [roi_from_palm(p) for p in palms]
        tracks = [_Track(roi, p.score, -1) for roi, p in zip(rois, palms) if _usable(roi)]
        tracks = tracks[: self.max_hands]
        hands = self._landmarks(image, tracks, timer)
        self._finish(timer, ran_palm=True)
        return hands

    def process(self, frame_bgr: np.ndarray) -> list[Hand]:
        """Hands in the next frame of a video, tracked from the previous call.

        frame_bgr: (H, W, 3) uint8 BGR.
        Returns the tracked hands, oldest track first, each with a stable ``track_id``.
        """
        timer = _Timer()
        image = check_image(frame_bgr, "frame")
        if image.shape[:2] != self._frame_hw:
            self._tracks = []
            self._frame_hw = image.shape[:2]
        tracks = list(self._tracks)
        ran_palm = not tracks or (len(tracks) < self.max_hands and self._frames_unsearched + 1
                                  >= self.config.search_every_frames)
        self._frames_unsearched = 0 if ran_palm else self._frames_unsearched + 1
        if ran_palm:
            for palm in self._detect_palms(image, timer):
                if len(tracks) >= self.max_hands:
                    break
                roi = roi_from_palm(palm)
                if _usable(roi) and all(roi_iou(roi, t.roi) <= self.config.track_iou
                                        for t in tracks):
                    tracks.append(_Track(roi, palm.score, self._next_id))
                    self._next_id += 1
        hands, self._tracks = self._next_tracks(self._landmarks(image, tracks, timer))
        timer.lap("postprocess")
        self._finish(timer, ran_palm)
        return hands

    def reset(self) -> None:
        """Forget the tracked hands: the next :meth:`process` starts with palm detection."""
        self._tracks = []
        self._frame_hw = None

    def _detect_palms(self, image: np.ndarray, timer: _Timer) -> list[PalmDetection]:
        """Palms in the whole image, best first, boxes and keypoints in [px]."""
        crop = self._letterbox_crop(image.shape[:2])
        batch = to_model_input([warp(image, crop, replicate_border=False)])
        timer.lap("preprocess")
        raw_boxes, raw_scores = self._palm(batch)[:2]
        timer.lap("palm")
        size = float(self._palm.input_hw[0])
        palms = []
        for p in decode_palms(raw_boxes[0], raw_scores[0], self._anchors, self._decode):
            corners = crop.to_image(p.box.reshape(2, 2) * size).reshape(4)
            keypoints = crop.to_image(p.keypoints * size)
            palms.append(PalmDetection(corners, keypoints, p.score))
        timer.lap("postprocess")
        return palms

    def _letterbox_crop(self, image_hw: tuple[int, int]) -> Crop:
        """The palm detector's letterbox crop of an (H, W) frame, made once per frame size."""
        if self._letterbox is None or self._letterbox[0] != image_hw:
            crop = crop_for_roi(letterbox_roi(image_hw), self._palm.input_hw[::-1])
            self._letterbox = (image_hw, crop)
        return self._letterbox[1]

    def _landmarks(self, image: np.ndarray, tracks: list[_Track], timer: _Timer) -> list[Hand]:
        """Run the landmark model on every track's ROI in one batch; keep the hands that
        are present and whose outputs are finite (a NaN never leaves the tracker)."""
        if not tracks:
            return []
        size = self._landmark.input_hw[::-1]
        crops = [crop_for_roi(t.roi, size) for t in tracks]
        batch = to_model_input([warp(image, c, replicate_border=True) for c in crops])
        timer.lap("preprocess")
        outputs = LandmarkOutputs.from_runner(self._landmark(batch))
        timer.lap("landmark")
        width = image.shape[1]
        hands = [
            hand_from_output(outputs, i, crop, t.roi, width, t.score, t.track_id)
            for i, (crop, t) in enumerate(zip(crops, tracks))
            if outputs.presence[i, 0] > self.config.min_presence
            and np.isfinite(outputs.landmarks[i]).all() and np.isfinite(outputs.world[i]).all()
        ]
        timer.lap("postprocess")
        return hands

    def _next_tracks(self, hands: list[Hand]) -> tuple[list[Hand], list[_Track]]:
        """Next frame's ROIs from this frame's landmarks. Two hands whose ROIs overlap
        (IoU > ``track_iou``) are one hand seen twice: the older track stays, the other is
        neither reported nor tracked."""
        kept: list[Hand] = []
        tracks: list[_Track] = []
        for hand in hands:
            roi = roi_from_landmarks(hand.keypoints_px)
            if not _usable(roi):
                continue
            if all(roi_iou(roi, t.roi) <= self.config.track_iou for t in tracks):
                kept.append(hand)
                tracks.append(_Track(roi, hand.score, hand.track_id))
        return kept, tracks

    def _finish(self, timer: _Timer, ran_palm: bool) -> None:
        ms = {k: timer.ms[k] for k in STAGES if k in timer.ms}
        ms["total"] = sum(ms.values())
        self.last_timings = StageTimes(ms)
        self.last_ran_palm = ran_palm
