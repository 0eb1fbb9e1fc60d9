"""The teleop loop: frame → hands → command → target in R → robot; the app assembled.

Read ``loop.py`` top-down to follow one frame; it leaves this package only into the stage
packages (``app.perception``, ``app.gestures``, ``app.geometry``, ``app.robot``) and
:mod:`app.seam` (``StateSnapshot``, what the loop publishes). ``ports.py`` is what it needs
of each stage, ``stages.py`` and ``robot_port.py`` the real stages (the robot side with the
deadman and the latency timing). ``session.py`` assembles the app (with ``openers.py``'s
registries of sources and bridges); every operator command enters through
``TeleopSession.apply`` and ``rules.py`` (who may, in which order), acting on
``operator.py``; ``control_arbiter.py`` is who holds control.
"""

from app.seam.snapshot import STAGES, GestureReport, IkReport, RobotView, StateSnapshot
from app.teleop.loop import Pipeline

__all__ = ["STAGES", "GestureReport", "IkReport", "Pipeline", "RobotView", "StateSnapshot"]
