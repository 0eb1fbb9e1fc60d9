"""The teleop loop: frame → hands → command → target in R → robot, and its snapshots.

Read ``loop.py`` top-down to follow one frame; it leaves this package only into the stage
packages (``app.perception``, ``app.gestures``, ``app.geometry``, ``app.robot``).
``snapshot.py`` holds what the loop publishes, ``ports.py`` what it needs of each stage,
``stages.py`` and ``robot_port.py`` the real stages (the robot side with the deadman and the
latency timing), ``operator.py`` what the operator's commands act on.
"""

from app.seam.snapshot import STAGES, GestureReport, IkReport, RobotView, StateSnapshot
from app.teleop.loop import Pipeline

__all__ = ["STAGES", "GestureReport", "IkReport", "Pipeline", "RobotView", "StateSnapshot"]
