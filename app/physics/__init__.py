"""app.physics: the MuJoCo pick-and-place scene on W (``--bridge mujoco``).

MuJoCo picks its OpenGL for offscreen rendering (the scene camera) from ``MUJOCO_GL`` when it
is first imported; without a display only EGL or OSMesa work, so EGL is the default here
(Mesa's, in software when there is no GPU).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
