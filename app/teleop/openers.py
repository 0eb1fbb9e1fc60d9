"""The registries the app is assembled from: source kinds and robot bridges by name.

``app.sources`` opens what it implements (cameras, URLs, files, folders, ``--record``
replays, the browser); the kinds built above it register here: ``demo`` (the simulated
operator, ``app.sim``) and ``replay:FILE.mcap`` (``app.record``). Robot bridges the same
way: ``--bridge NAME`` picks one of :data:`BRIDGE_OPENERS` (``app.config.BRIDGES`` lists
the same names); a new bridge is one more entry.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from types import MappingProxyType

from app.config import AppConfig, SourceConfig
from app.robot import RobotConfig
from app.robot.bridges.base import RobotBridge
from app.sources import FrameSource, SourceOpeners, SourceSpec, open_source


def _demo(spec: SourceSpec, config: SourceConfig) -> FrameSource:
    from app.sim.demo_source import DemoSource

    return DemoSource(config)


def _mcap_replay(spec: SourceSpec, config: SourceConfig) -> FrameSource:
    from app.record.mcap_replay import McapReplaySource

    return McapReplaySource(Path(str(spec.target)), config)


SOURCE_OPENERS = SourceOpeners(MappingProxyType({"demo": _demo, "replay:.mcap": _mcap_replay}))
"""The source kinds the app adds to ``app.sources``' own."""


def open_app_source(spec: SourceSpec | str, config: SourceConfig) -> FrameSource:
    """:func:`app.sources.open_source` with the app's registered kinds (``demo``,
    ``replay:FILE.mcap``); raises :class:`app.errors.SourceError` when it cannot open."""
    return open_source(spec, config, SOURCE_OPENERS)


BridgeOpener = Callable[[AppConfig, RobotConfig], RobotBridge]
"""Makes the (not opened) bridge of ``--bridge`` for the robot described."""


def _sim_bridge(config: AppConfig, robot: RobotConfig) -> RobotBridge:
    from app.robot.bridges.sim import SimBridge

    return SimBridge()


def _ros_bridge(config: AppConfig, robot: RobotConfig) -> RobotBridge:
    from app.robot.bridges.ros import RosBridge, RosBridgeConfig

    return RosBridge(robot.joint_names, RosBridgeConfig.from_url(config.rosbridge_url))


def _mujoco_bridge(config: AppConfig, robot: RobotConfig) -> RobotBridge:
    from app.physics.bridge import open_mujoco_bridge
    from app.robot import Workspace

    return open_mujoco_bridge(robot, Workspace(robot.workspace))


BRIDGE_OPENERS: Mapping[str, BridgeOpener] = MappingProxyType({"sim": _sim_bridge,
                                                              "ros": _ros_bridge,
                                                              "mujoco": _mujoco_bridge})
"""``--bridge`` name → opener, in the order of ``app.config.BRIDGES``."""


def open_bridge(config: AppConfig, robot: RobotConfig) -> RobotBridge:
    """The bridge ``config.bridge`` names (``AppConfig`` has refused unknown names)."""
    return BRIDGE_OPENERS[config.bridge](config, robot)
