"""A parametric hand skeleton: joint flexion angles → 21 keypoints, world and image.

Used to build labelled gesture sets (every rotation, both hands, noise) and keypoint
sequences that drive the commander in tests and in the demo. The hand model is a simple
kinematic chain per finger with adult proportions; it is a generator of plausible poses,
not an anatomical model.

Hand frame (metres): origin at the wrist (keypoint 0), +y from the wrist towards the middle
knuckle, +x towards the index side for a right hand, +z out of the palm (the side fingers
flex towards). A left hand is the mirror image (x → -x).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial.transform import Rotation

from app.errors import InvalidInputError, choices_message
from app.types import NUM_KEYPOINTS, Gesture, Hand, Roi

_KNUCKLES_M = {
    "index": (0.024, 0.086),
    "middle": (0.004, 0.090),
    "ring": (-0.014, 0.085),
    "pinky": (-0.031, 0.076),
}
"""(x, y) in [m] of the four knuckles (MCP joints) in the hand frame of a right hand."""

_PHALANGES_M = {
    "index": (0.040, 0.024, 0.020),
    "middle": (0.045, 0.028, 0.021),
    "ring": (0.042, 0.026, 0.020),
    "pinky": (0.033, 0.019, 0.018),
}
"""(proximal, middle, distal) phalanx lengths in [m]."""

_THUMB_CMC_M = np.array([0.020, 0.022, 0.004])
_THUMB_BONES_M = (0.042, 0.032, 0.027)
"""Thumb: carpometacarpal joint (keypoint 1) in [m], then metacarpal, proximal, distal lengths."""

_FINGER_ORDER = ("index", "middle", "ring", "pinky")


@dataclass(frozen=True)
class FingerPose:
    """Flexion of one long finger, in [rad] (0 = straight, positive towards the palm).

    mcp, pip, dip: flexion at the knuckle and the two finger joints in [rad].
    spread: abduction at the knuckle in [rad], positive towards the thumb side.
    """

    mcp: float = 0.0
    pip: float = 0.0
    dip: float = 0.0
    spread: float = 0.0


@dataclass(frozen=True)
class ThumbPose:
    """Pose of the thumb, angles in [rad].

    yaw: angle of the metacarpal from +y towards +x (away from the fingers) in [rad].
    pitch: elevation of the metacarpal out of the palm plane (+z) in [rad].
    mcp, ip: flexion of the two thumb joints towards the palm in [rad].
    tip_target_m: (3,) if set, the thumb tip is placed there (hand frame, [m]) by solving
        the two distal bones, as in a pinch; mcp/ip are then ignored.
    """

    yaw: float = np.deg2rad(55.0)
    pitch: float = np.deg2rad(15.0)
    mcp: float = 0.0
    ip: float = 0.0
    tip_target_m: np.ndarray | None = None


@dataclass(frozen=True)
class HandPose:
    """Flexion of the whole hand: the thumb and the four long fingers."""

    thumb: ThumbPose = field(default_factory=ThumbPose)
    index: FingerPose = field(default_factory=FingerPose)
    middle: FingerPose = field(default_factory=FingerPose)
    ring: FingerPose = field(default_factory=FingerPose)
    pinky: FingerPose = field(default_factory=FingerPose)


def _rotate_towards(d: np.ndarray, n: np.ndarray, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotate the orthonormal pair (d, n) by ``angle`` [rad] about d × n."""
    c, s = np.cos(angle), np.sin(angle)
    return c * d + s * n, c * n - s * d


def skeleton_hand_frame(pose: HandPose) -> np.ndarray:
    """The 21 keypoints of a right hand in the hand frame.

    Returns: (21, 3) float64 in [m], MediaPipe's keypoint order.
    """
    pts = np.zeros((NUM_KEYPOINTS, 3))
    z = np.array([0.0, 0.0, 1.0])
    for i, name in enumerate(_FINGER_ORDER):
        finger: FingerPose = getattr(pose, name)
        base = 5 + 4 * i
        knuckle = np.array([*_KNUCKLES_M[name], 0.0])
        pts[base] = knuckle
        d = knuckle / np.linalg.norm(knuckle)
        lateral = np.cross(d, z)
        d = np.cos(finger.spread) * d - np.sin(finger.spread) * lateral
        n = z.copy()
        p = knuckle
        for j, (angle, length) in enumerate(zip((finger.mcp, finger.pip, finger.dip),
                                                _PHALANGES_M[name])):
            d, n = _rotate_towards(d, n, angle)
            p = p + length * d
            pts[base + 1 + j] = p
    t = pose.thumb
    pts[1] = _THUMB_CMC_M
    d = np.array([np.sin(t.yaw) * np.cos(t.pitch), np.cos(t.yaw) * np.cos(t.pitch),
                  np.sin(t.pitch)])
    pts[2] = pts[1] + _THUMB_BONES_M[0] * d
    # The thumb flexes across the palm: towards -x, and out of the palm plane.
    towards = np.array([-1.0, 0.0, 0.6])
    n = towards - towards.dot(d) * d
    n /= np.linalg.norm(n)
    if t.tip_target_m is None:
        p = pts[2]
        for j, (angle, length) in enumerate(zip((t.mcp, t.ip), _THUMB_BONES_M[1:])):
            d, n = _rotate_towards(d, n, angle)
            p = p + length * d
            pts[3 + j] = p
    else:
        pts[3], pts[4] = _two_bone(pts[2], np.asarray(t.tip_target_m, float), n,
                                   *_THUMB_BONES_M[1:])
    return pts


def _two_bone(root: np.ndarray, target: np.ndarray, bend: np.ndarray, l1: float,
              l2: float) -> tuple[np.ndarray, np.ndarray]:
    """Middle joint and tip of a two-bone chain from ``root`` reaching for ``target``.

    The elbow bends away from ``bend`` (knuckle out); an unreachable target is approached
    along the straight line. All (3,) in [m].
    """
    v = target - root
    dist = float(np.linalg.norm(v))
    u = v / dist
    dist = min(dist, l1 + l2 - 1e-6)
    a = (l1**2 - l2**2 + dist**2) / (2 * dist)
    h = np.sqrt(max(l1**2 - a**2, 0.0))
    side = -(bend - bend.dot(u) * u)
    side /= np.linalg.norm(side)
    mid = root + a * u + h * side
    tip = root + dist * u
    return mid, tip


def _deg(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.deg2rad(rng.uniform(lo, hi)))


def extended_finger(rng: np.random.Generator) -> FingerPose:
    """A straight finger: small flexion at every joint, random spread."""
    return FingerPose(_deg(rng, -10, 20), _deg(rng, 0, 20), _deg(rng, 0, 15), _deg(rng, -8, 8))


def curled_finger(rng: np.random.Generator) -> FingerPose:
    """A finger curled into the palm."""
    return FingerPose(_deg(rng, 60, 95), _deg(rng, 80, 110), _deg(rng, 30, 70), _deg(rng, -5, 5))


def open_thumb(rng: np.random.Generator) -> ThumbPose:
    """A thumb held away from the palm."""
    return ThumbPose(_deg(rng, 45, 70), _deg(rng, 0, 25), _deg(rng, 0, 20), _deg(rng, 0, 20))


def folded_thumb(rng: np.random.Generator) -> ThumbPose:
    """A thumb folded across the palm or against the curled fingers."""
    return ThumbPose(_deg(rng, 5, 25), _deg(rng, 40, 60), _deg(rng, 30, 50), _deg(rng, 30, 60))


NEGATIVE_SHAPES: dict[str, tuple[bool, tuple[bool, bool, bool, bool]]] = {
    "call": (True, (False, False, False, True)),
    "four": (False, (True, True, True, True)),
    "peace": (False, (True, True, False, False)),
    "three": (True, (True, True, False, False)),
    "rock": (False, (True, False, False, True)),
    "thumbs_up": (True, (False, False, False, False)),
    "L": (True, (True, False, False, False)),
}
"""Shapes that are none of our gestures: (thumb open, (index, middle, ring, pinky) extended)."""


def random_pose(gesture: Gesture | str, rng: np.random.Generator) -> HandPose:
    """A random hand pose of one gesture or of one of :data:`NEGATIVE_SHAPES`.

    gesture: a :class:`Gesture` (OPEN, INDEX, FIST, PINCH) or a negative shape's name.
    """
    if isinstance(gesture, str):
        if gesture not in NEGATIVE_SHAPES:
            raise InvalidInputError(choices_message("hand shape", gesture, NEGATIVE_SHAPES))
        thumb_open, fingers = NEGATIVE_SHAPES[gesture]
        return HandPose(open_thumb(rng) if thumb_open else folded_thumb(rng),
                        *(extended_finger(rng) if e else curled_finger(rng) for e in fingers))
    if gesture is Gesture.OPEN:
        return HandPose(open_thumb(rng), *(extended_finger(rng) for _ in range(4)))
    if gesture is Gesture.INDEX:
        return HandPose(folded_thumb(rng), extended_finger(rng),
                        *(curled_finger(rng) for _ in range(3)))
    if gesture is Gesture.FIST:
        return HandPose(folded_thumb(rng), *(curled_finger(rng) for _ in range(4)))
    if gesture is Gesture.PINCH:
        others = [extended_finger(rng) if rng.random() < 0.5 else curled_finger(rng)
                  for _ in range(3)]
        while True:
            index = FingerPose(_deg(rng, 30, 60), _deg(rng, 40, 70), _deg(rng, 10, 30), 0.0)
            tip = skeleton_hand_frame(HandPose(index=index))[8]
            target = tip + rng.normal(0.0, 0.002, 3) + np.array([0.0, 0.0, 0.006])
            to_target = target - _THUMB_CMC_M
            if np.linalg.norm(to_target) < sum(_THUMB_BONES_M) - 0.01:
                break
        yaw = float(np.arctan2(to_target[0], to_target[1])) + _deg(rng, 5, 25)
        pitch = float(np.arcsin(to_target[2] / np.linalg.norm(to_target))) + _deg(rng, -5, 10)
        thumb = ThumbPose(yaw, pitch, tip_target_m=target)
        return HandPose(thumb, index, *others)
    raise InvalidInputError(f"no random pose for gesture {gesture!r}; valid choices: "
                            "OPEN, INDEX, FIST, PINCH or a negative shape")


@dataclass(frozen=True)
class SyntheticCamera:
    """A pinhole camera for synthetic hands.

    K: (3, 3) intrinsics, fx fy cx cy in [px].
    size_px: (width, height) of the image in [px].
    """

    K: np.ndarray = field(default_factory=lambda: np.array(
        [[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]]))
    size_px: tuple[int, int] = (640, 480)

    def project(self, points_c: np.ndarray) -> np.ndarray:
        """Project (N, 3) camera-frame points in [m] to (N, 2) pixels [px]."""
        uvw = points_c @ self.K.T
        return uvw[:, :2] / uvw[:, 2:3]


def make_hand(pose: HandPose, *, rotation: Rotation | None = None,
              center_c_m: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.6),
              left: bool = False, camera: SyntheticCamera | None = None,
              px_noise: float = 0.0, world_noise_m: float = 0.0,
              rng: np.random.Generator | None = None, presence: float = 0.99,
              with_world: bool = True) -> Hand:
    """A :class:`app.types.Hand` as the tracker would report it for this pose.

    rotation: hand frame → camera frame; default: palm facing the camera, fingers up.
    center_c_m: (3,) position in [m] of the hand's centre in the camera frame (z = depth).
    left: mirror the hand (a left hand).
    px_noise: std of Gaussian noise added to the image keypoints, in [px].
    world_noise_m: std of Gaussian noise added to the world landmarks, in [m].
    with_world: False gives world landmarks of NaN (a source with image keypoints only).
    """
    camera = camera or SyntheticCamera()
    rng = rng or np.random.default_rng(0)
    if rotation is None:
        # Fingers up in the image (-v), palm towards the camera (-z of the camera).
        rotation = Rotation.from_matrix(np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]]))
    pts = skeleton_hand_frame(pose)
    if left:
        pts = pts * np.array([-1.0, 1.0, 1.0])
    centred = pts - pts[[0, 5, 9, 13, 17]].mean(axis=0)
    world = rotation.apply(centred)
    px = camera.project(world + np.asarray(center_c_m, float))
    px = px + rng.normal(0.0, px_noise, px.shape) if px_noise else px
    world_noisy = world + rng.normal(0.0, world_noise_m, world.shape) if world_noise_m else world
    rel_z = (world[:, 2] - world[0, 2]) * camera.K[0, 0] / np.asarray(center_c_m)[2]
    center = px.mean(axis=0)
    size = float(np.ptp(px, axis=0).max()) * 2.0
    return Hand(
        keypoints_px=px.astype(np.float32),
        keypoints_z=(rel_z / camera.size_px[0]).astype(np.float32),
        world_m=(world_noisy if with_world else np.full_like(world, np.nan)).astype(np.float32),
        score=0.95, presence=presence,
        # MediaPipe labels for a mirrored image: a real right hand seen unmirrored reads "Left".
        handedness="Right" if left else "Left",
        roi=Roi(center_px=center, size_px=np.array([size, size]), rotation_rad=0.0),
    )


def moved(hand: Hand, offset_px: np.ndarray | tuple[float, float]) -> Hand:
    """The same hand shifted in the image by ``offset_px`` (2,) in [px]."""
    return replace(hand, keypoints_px=(hand.keypoints_px + np.asarray(offset_px, np.float32)))
