"""app.robot.bridges: where joint commands go — ``sim`` (in the app) or ``ros`` (rosbridge)."""

from __future__ import annotations

from app.robot.bridges.base import BridgeStatus, RobotBridge
from app.robot.bridges.sim import SimBridge, SimBridgeConfig

__all__ = ["BridgeStatus", "RobotBridge", "SimBridge", "SimBridgeConfig",
           "RosBridge", "RosBridgeConfig"]


def __getattr__(name: str):
    # roslibpy (and its event loop) is imported only when the ROS bridge is asked for.
    if name in ("RosBridge", "RosBridgeConfig"):
        from app.robot.bridges import ros

        return getattr(ros, name)
    raise AttributeError(f"module 'app.robot.bridges' has no attribute {name!r}")
