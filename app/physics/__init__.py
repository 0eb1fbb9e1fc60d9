"""app.physics: the MuJoCo pick-and-place scene on W (``--bridge mujoco``)."""
