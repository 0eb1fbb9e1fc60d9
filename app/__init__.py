"""Hands-Free: browser-based AR robot teleoperation from a bare hand in front of a camera.

The package is kept light to import; each stage lives in its own sub-package:
``app.perception`` (hand keypoints), ``app.gestures`` (gesture logic and teleoperation
modes), ``app.geometry`` (calibration and frame mapping), ``app.robot`` (URDF, IK,
limits, safety, bridges), ``app.sources`` (frame sources), ``app.ui`` (viser app) and
``app.pipeline`` (the threads that wire them together).
"""

__version__ = "0.1.0"
