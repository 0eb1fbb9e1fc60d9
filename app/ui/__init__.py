"""The web app: viser page (camera panel, HUD, scene, controls), HTTP API, control token.

``TeleopApp`` wires the pipeline, the robot and the page; ``handsfree serve`` runs it.
"""

from app.teleop.control_arbiter import ControlArbiter, Controller
from app.ui.commands import COMMAND_KEYS, commands_from_json
from app.ui.teleop_app import AppTabs, TeleopApp, scene_geometry

__all__ = ["COMMAND_KEYS", "AppTabs", "ControlArbiter", "Controller", "TeleopApp",
           "commands_from_json", "scene_geometry"]
