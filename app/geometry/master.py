"""The workspace master: a printed sheet of ArUco markers at known table positions.

It plays the part of the paper's Fig. 3 master (13 markers on a 450 × 700 mm grid): lying on
the table it defines H (origin at marker 0's centre in the sheet's bottom-left, x to the
right and y up the sheet as printed, so z points up out of the table), and its marker
corners give :meth:`WorkspacePlane.from_points` its correspondences.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from app.checks import Bound, check_ranges
from app.errors import ConfigError, choices_message
from app.geometry.board import ARUCO_DICTIONARIES, to_gray

PAPER_POINTS_M = np.array([
    [0.0, 0.0], [225.0, 0.0], [450.0, 0.0], [112.5, 175.0], [337.5, 175.0], [0.0, 350.0],
    [225.0, 350.0], [450.0, 350.0], [112.5, 525.0], [337.5, 525.0], [0.0, 700.0],
    [225.0, 700.0], [450.0, 700.0]]) / 1e3
"""(13, 2) the paper's calibration points P0…P12 (its Table I) in [m]."""


@dataclass(frozen=True)
class WorkspaceMaster:
    """Markers printed at known positions.

    points_m: (N, 2) marker centres in H in [m].
    ids: (N,) ArUco ids, one per point.
    marker_m: side of each marker in [m].
    dictionary: OpenCV dictionary name.
    """

    points_m: np.ndarray
    ids: np.ndarray
    marker_m: float = 0.04
    dictionary: str = "DICT_4X4_50"

    def __post_init__(self) -> None:
        pts = np.asarray(self.points_m, dtype=np.float64)
        ids = np.asarray(self.ids, dtype=int).ravel()
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) != len(ids) or len(pts) < 4:
            raise ConfigError(f"a master needs ≥ 4 points (N, 2) in [m] and one id each, got "
                              f"points {pts.shape} and {len(ids)} ids")
        if len(set(ids.tolist())) != len(ids):
            raise ConfigError("master marker ids must be unique")
        if self.dictionary not in ARUCO_DICTIONARIES:
            raise ConfigError(choices_message("ArUco dictionary", self.dictionary,
                                              ARUCO_DICTIONARIES))
        check_ranges(self, {"marker_m": Bound(0.0, low_open=True, unit="m")})
        object.__setattr__(self, "points_m", pts)
        object.__setattr__(self, "ids", ids)

    @classmethod
    def paper(cls, marker_m: float = 0.04, dictionary: str = "DICT_4X4_50") -> WorkspaceMaster:
        """The paper's 13 points (450 × 700 mm), markers 0…12."""
        return cls(PAPER_POINTS_M.copy(), np.arange(len(PAPER_POINTS_M)), marker_m, dictionary)

    def aruco_dictionary(self) -> cv2.aruco.Dictionary:
        """The OpenCV dictionary object."""
        return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))

    def marker_corners_m(self) -> np.ndarray:
        """(N, 4, 2) corners of each marker in H [m]: top-left, top-right, bottom-right,
        bottom-left as printed (OpenCV's order; "top" is +y)."""
        h = self.marker_m / 2
        offsets = np.array([[-h, h], [h, h], [h, -h], [-h, -h]])
        return self.points_m[:, None, :] + offsets[None]

    def correspondences(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Find the markers; return (uv_px (M, 2), xy_m (M, 2), found ids (K,)).

        Each found marker contributes its 4 corners (sub-pixel); empty arrays when none is
        found. image: (H, W, 3) BGR or (H, W) gray uint8.
        """
        gray = to_gray(image)
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        detector = cv2.aruco.ArucoDetector(self.aruco_dictionary(), params)
        corners, ids, _ = detector.detectMarkers(gray)
        if ids is None:
            return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=int)
        index = {int(i): k for k, i in enumerate(self.ids)}
        uv, xy, found = [], [], []
        table = self.marker_corners_m()
        for c, i in zip(corners, np.asarray(ids).ravel()):
            if int(i) not in index or int(i) in found:
                continue
            found.append(int(i))
            uv.append(np.asarray(c, dtype=np.float64).reshape(4, 2))
            xy.append(table[index[int(i)]])
        if not found:
            return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=int)
        return np.concatenate(uv), np.concatenate(xy), np.array(found)

    def centres_px(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Find the markers; return (found ids (K,), centre pixels (K, 2) [px]).

        A centre is where the marker's diagonals cross, which perspective preserves (the
        mean of the corners does not).
        """
        uv, _, ids = self.correspondences(image)
        centres = [_diagonal_crossing(q) for q in uv.reshape(-1, 4, 2)]
        return ids, np.array(centres).reshape(-1, 2)

    def points_for(self, ids: np.ndarray) -> np.ndarray:
        """(K, 2) table positions in [m] of the markers with these ids."""
        index = {int(i): k for k, i in enumerate(self.ids)}
        return self.points_m[[index[int(i)] for i in np.asarray(ids).ravel()]]

    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the marker centres in [m]."""
        lo, hi = self.points_m.min(axis=0), self.points_m.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def _diagonal_crossing(quad: np.ndarray) -> np.ndarray:
    """(4, 2) corners in order → (2,) intersection of the diagonals 0–2 and 1–3."""
    h = [np.cross(np.append(quad[a], 1.0), np.append(quad[b], 1.0)) for a, b in ((0, 2), (1, 3))]
    x = np.cross(h[0], h[1])
    return x[:2] / x[2]
