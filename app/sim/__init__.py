"""Simulation: what stands in for the operator, the camera's scene and the robot's tool.

``demo_source.py`` (the simulated operator: a scripted hand drawn on a rendered table,
``--source demo``), ``demo_rig.py`` (its pinhole camera over the table), ``demo_hand.py``
(its 21-point hand), ``demo_profile.py`` (``calibration/default.yaml``, the demo rig's
calibration), ``board_render.py`` / ``board_poses.py`` (calibration boards imaged at known
poses), ``synthetic_hand.py`` (parametric hands for labelled gesture tests) and
``tool.py`` (``SimTool``: the calibration wizard's simulated tool).
"""

from app.sim.demo_rig import DemoRig
from app.sim.demo_source import DemoPhase, DemoSource, default_script

__all__ = ["DemoPhase", "DemoRig", "DemoSource", "default_script"]
