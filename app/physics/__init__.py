"""app.physics: the MuJoCo pick-and-place scene on W (``--bridge mujoco``).

Two process-wide MuJoCo settings are made here, before MuJoCo is first used:
``MUJOCO_GL`` (its offscreen OpenGL for the scene camera, read when ``mujoco`` is first
imported; without a display only EGL or OSMesa work, so EGL is the default: Mesa's, in
software when there is no GPU), and MuJoCo's warnings go to Python's logging instead of a
``MUJOCO_LOG.TXT`` in the working folder (the world reports them as faults).
"""

import logging
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

mujoco.set_mju_user_warning(logging.getLogger("mujoco").warning)
