"""app.physics: the MuJoCo pick-and-place scene on W (``--bridge mujoco``).

MuJoCo's warnings go to Python's logging here instead of a ``MUJOCO_LOG.TXT`` in the
working folder (the world reports a bad state as a fault). Its offscreen OpenGL is chosen
by ``MUJOCO_GL``, which :mod:`app` sets to ``egl`` unless given.
"""

import logging

import mujoco

mujoco.set_mju_user_warning(logging.getLogger("mujoco").warning)
