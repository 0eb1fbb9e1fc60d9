"""The calibration profile of the demo rig (``calibration/default.yaml``).

Regenerate the file with ``python -m app.sim.demo_profile`` after changing the rig.
The profile is built with the geometry package's own API from the rig's true camera and
table pose and the robot's default workspace W, so the demo's pixels map exactly.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from app.config import DEFAULT_PROFILE
from app.geometry.profile import CalibrationProfile
from app.geometry.workspace_map import WorkspaceMap
from app.robot import RobotConfig
from app.sim.demo_rig import DemoRig


def demo_profile(rig: DemoRig | None = None, robot: RobotConfig | None = None
                 ) -> CalibrationProfile:
    """The profile of ``rig`` (default :class:`DemoRig`) for ``robot``'s default W (Sawyer).

    K_s is W's width over H's width (2.0 for the defaults), no rotation, H's origin on W's.
    """
    rig = rig or DemoRig()
    robot = robot or RobotConfig.named("sawyer")
    ws = robot.workspace
    k_s = ws.size_m[0] / rig.workspace_m[0]
    w, h = rig.workspace_m
    return CalibrationProfile.synthetic(
        K=rig.K, image_size=rig.image_size, T_camera_plane=rig.T_camera_table,
        T_robot_workspace=np.asarray(ws.T_robot_workspace, dtype=float),
        workspace=WorkspaceMap(scale=k_s, bounds_m=(0.0, 0.0, w * k_s, h * k_s)),
        name="demo")


def main(argv: list[str] | None = None) -> int:
    """Write the demo profile to ``argv[0]`` (default ``calibration/default.yaml``)."""
    args = sys.argv[1:] if argv is None else argv
    path = Path(args[0]) if args else DEFAULT_PROFILE
    demo_profile().save(path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
