"""Hands-Free: browser-based AR robot teleoperation from a bare hand in front of a camera.

The package is kept light to import; each stage lives in its own sub-package:
``app.perception`` (hand keypoints), ``app.gestures`` (gesture logic and teleoperation
modes), ``app.geometry`` (calibration and frame mapping), ``app.robot`` (URDF, IK,
limits, safety, bridges), ``app.sources`` (frame sources), ``app.ui`` (viser app) and
``app.teleop`` (the loop that takes a frame through them to the robot, and the session
that assembles the app), ``app.seam`` (the typed values between them).

Importing :mod:`app` sets ``OMP_WAIT_POLICY=PASSIVE`` unless the environment already sets
it, so that it is in place before any sub-package loads torch. With the default policy
torch's idle OpenMP threads spin; on a busy machine with few cores they take the cores
from the thread with work to do and the landmark model became many times slower (the
perception section of docs/performance.md has the figures, as measured).

It also sets ``MUJOCO_GL=egl`` unless given: MuJoCo picks its offscreen OpenGL (the
physics scene camera, ``app.physics.scene_camera``) when it is first imported, and without
a display only EGL or OSMesa work.
"""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
