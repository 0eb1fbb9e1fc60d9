"""The web app: viser page (camera panel, HUD, scene, controls), HTTP API, control token.

``TeleopApp`` wires the pipeline, the robot and the page; ``handsfree serve`` runs it.
"""

from app.ui._app import AppTabs, TeleopApp, scene_geometry
from app.ui._commands import COMMAND_KEYS, MODES, apply_command
from app.ui._control import ControlArbiter, Controller

__all__ = ["COMMAND_KEYS", "MODES", "AppTabs", "ControlArbiter", "Controller", "TeleopApp",
           "apply_command", "scene_geometry"]
