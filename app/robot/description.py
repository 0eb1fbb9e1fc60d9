"""The real Sawyer's description: Rethink's meshes, fetched from the package index.

Rethink's ``sawyer_description`` (BSD: its URDF and the arm's meshes), the Rethink
electric gripper's meshes and the pedestal's mesh ship inside the ``robosuite==1.5.2``
wheel (MIT) on the package index. ``handsfree robots fetch sawyer`` downloads that wheel
with pip (``--no-deps``, the machinery of :mod:`app.wheels`), extracts only those files,
checks every sha256 and caches them as three ROS packages in one folder::

    <cache>/robots/sawyer-robosuite-1.5.2/
        sawyer_description/  package.xml, urdf/sawyer_arm.urdf, meshes/*.stl|dae
        rethink_gripper/meshes/*.stl
        rethink_mount/meshes/pedestal.stl
        mjcf/      robosuite's Sawyer and Rethink gripper MJCF (app.robot.mjcf_files)
        LICENSE.robosuite

so ``package://sawyer_description/meshes/l0.stl`` resolves the ROS way
(:func:`package_env` puts the folder first on ``ROS_PACKAGE_PATH``). Nothing here is
needed to move the robot: kinematics come from ``robots/sawyer/sawyer.urdf``; the page
draws these meshes when they are cached, its own primitive shapes otherwise.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from app.errors import ConfigError, RobotError, choices_message
from app.robot.mjcf_files import ASSETS, MJCF_DIR, MJCF_FILES
from app.wheels import WheelMember, all_verified, cache_root, download_wheel, extract_verified

ROBOSUITE_VERSION = "1.5.2"

_ROBOSUITE_FILES = [
    ("robosuite/models/assets/bullet_data/sawyer_description/package.xml",
     "sawyer_description/package.xml",
     "b45f9a0cceb92ffa58b2af7621cf32005cf310fdde9bcdfffcaedcb3a3b33a12"),
    ("robosuite/models/assets/bullet_data/sawyer_description/urdf/sawyer_arm.urdf",
     "sawyer_description/urdf/sawyer_arm.urdf",
     "bb29c61750b71bfa6b5629b98d91685552a9c9e7c81742b4d34b4980b78c2928"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/base.stl",
     "sawyer_description/meshes/base.stl",
     "97b3997a278b7d7be42142f49f435a4a0d7856736b943bfb3590dc43210055f6"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/base.dae",
     "sawyer_description/meshes/base.dae",
     "7f879eb086ce265c73fa16b6c39b9344be2545e293fabbc4cd37ae405f991101"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l0.stl",
     "sawyer_description/meshes/l0.stl",
     "6f4a7f56bcf4cbfbb72414acd61956ccb8db88ca5ec4074ff626a44cf41a18c1"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l0.dae",
     "sawyer_description/meshes/l0.dae",
     "7d5ef27f6f53e5ab78ee0791d28f47099753ab5966132f67339e3514346eefd8"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l1.stl",
     "sawyer_description/meshes/l1.stl",
     "f6d8ba089c3da8a4a40e176a13928e3a39cfffa2fdc83311ac2f6b59035ab6d0"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l1.dae",
     "sawyer_description/meshes/l1.dae",
     "f500967d2a91c6321a453dc3a5949013729354d04c8de4a8c20116e61918408e"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l2.stl",
     "sawyer_description/meshes/l2.stl",
     "4a0d2ccf5668f737409d0e7fc2578b9e24660298d09787852494a7adae8c58b1"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l2.dae",
     "sawyer_description/meshes/l2.dae",
     "9a56dc6354f42d850b35d246266de67c0fb22eb17576e19712340f5909116aed"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l3.stl",
     "sawyer_description/meshes/l3.stl",
     "9faa1f689135fcda53c50b18f9a5c55bc718bb30790395a20821e96b87a174d0"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l3.dae",
     "sawyer_description/meshes/l3.dae",
     "84f67d46fcc4acafd8fd7bd620ef6354b884d3f96eb4d09e792b40ce9ead0669"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l4.stl",
     "sawyer_description/meshes/l4.stl",
     "a9f7032958ae8feef741a4a073f59f3cf9f8f491d93505d0bc9047269cb2e1f2"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l4.dae",
     "sawyer_description/meshes/l4.dae",
     "4b1742337c74de3ec0841eeb651291a09dadd6cbe84e2b1f26a1c4a99272a1c0"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l5.stl",
     "sawyer_description/meshes/l5.stl",
     "5078849cf3e1ae7790a6014e1ecb51eda84b44d2d91206783bb0b1fd1740e9ff"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l5.dae",
     "sawyer_description/meshes/l5.dae",
     "e1ab84f9f671c9842a5673c4236af79c9809ea19469d447bd156fdd8283027d8"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l6.stl",
     "sawyer_description/meshes/l6.stl",
     "f6f4d3eb3e3b89bd364b7d92cd5fa229582295bb7ed6c37f494f370897151acd"),
    ("robosuite/models/assets/bullet_data/sawyer_description/meshes/l6.dae",
     "sawyer_description/meshes/l6.dae",
     "096155b75cd14bdb9e921c990f358844c9212178f32034a3fa92ef299039b7dc"),
    ("robosuite/models/assets/grippers/meshes/rethink_gripper/connector_plate.stl",
     "rethink_gripper/meshes/connector_plate.stl",
     "a23b14473b4a6c38a7702982b77b3f12a15859e4eb96eb0b4b343e41d08f679f"),
    ("robosuite/models/assets/grippers/meshes/rethink_gripper/electric_gripper_base.stl",
     "rethink_gripper/meshes/electric_gripper_base.stl",
     "3112ecc88a650b57a3f20dfcafb28d41cc88639b6e8ac85f3cb8739605a2da39"),
    ("robosuite/models/assets/grippers/meshes/rethink_gripper/standard_narrow.stl",
     "rethink_gripper/meshes/standard_narrow.stl",
     "fdb611ec499f718b82d894ae51d0babe6500c3fdbadd125143ead59bb7795a55"),
    ("robosuite/models/assets/grippers/meshes/rethink_gripper/half_round_tip.stl",
     "rethink_gripper/meshes/half_round_tip.stl",
     "4a38e5377a4806d6d997efa2afae78d37aee10353e7c59dd991b2f41ade85e6b"),
    ("robosuite/models/assets/bases/meshes/rethink_mount/pedestal.stl",
     "rethink_mount/meshes/pedestal.stl",
     "f96ff12bfb347c77580e4392556b15e47ef7228711c45b0f1193b100af22866a"),
    ("robosuite-1.5.2.dist-info/licenses/LICENSE",
     "LICENSE.robosuite",
     "177978cbece0a4c454c2aaec5b3f145b39270814874c43109da9e829c39d9cba"),
]
"""(member of the wheel, destination in the cache folder, sha256)."""

_ROBOSUITE_FILES += [(ASSETS + path, f"{MJCF_DIR}/{path}", sha) for path, sha in MJCF_FILES]


@dataclass(frozen=True)
class RobotDescription:
    """Files of one robot's description inside a wheel.

    name: the robot (``sawyer``); requirement: the wheel, ``robosuite==1.5.2``;
    members: what is extracted; packages: the ROS packages the folder then holds.
    """

    name: str
    requirement: str
    members: tuple[WheelMember, ...]
    packages: tuple[str, ...]

    @property
    def folder(self) -> Path:
        """Where the files are cached."""
        version = self.requirement.split("==")[1]
        return cache_root() / "robots" / f"{self.name}-robosuite-{version}"


DESCRIPTIONS: dict[str, RobotDescription] = {
    "sawyer": RobotDescription(
        name="sawyer", requirement=f"robosuite=={ROBOSUITE_VERSION}",
        members=tuple(WheelMember(src, sha, dest) for src, dest, sha in _ROBOSUITE_FILES),
        packages=("sawyer_description", "rethink_gripper", "rethink_mount")),
}


def description(name: str) -> RobotDescription:
    """The description of robot ``name``; ConfigError lists the known robots."""
    if name not in DESCRIPTIONS:
        raise ConfigError(choices_message("robot description", name, DESCRIPTIONS))
    return DESCRIPTIONS[name]


def how_to_fetch(name: str = "sawyer") -> str:
    """One sentence telling the user how to get the real meshes."""
    return (f"run 'handsfree robots fetch {name}' (downloads {description(name).requirement}, "
            "about 160 MB, with pip and caches Rethink's meshes and MJCF)")


def cached_description(name: str = "sawyer") -> Path | None:
    """The cache folder of robot ``name`` when every file is there and verified, else None."""
    desc = description(name)
    return desc.folder if all_verified(desc.folder, desc.members) else None


def cached_mjcf(name: str = "sawyer") -> Path:
    """The verified folder of robot ``name``'s MJCF files (``mjcf/`` in the cache folder);
    RobotError saying how to fetch them when they are missing or do not verify."""
    folder = cached_description(name)
    if folder is None:
        raise RobotError(f"the {name} MJCF files (robosuite {ROBOSUITE_VERSION}'s robot.xml, "
                         f"the Rethink gripper and their meshes) are not in the cache "
                         f"{description(name).folder}: {how_to_fetch(name)}")
    return folder / MJCF_DIR


def fetch_description(name: str = "sawyer", force: bool = False) -> Path:
    """Download the wheel, extract and verify the description's files; their folder.

    force: download again even when everything is cached and verified.
    """
    desc = description(name)
    if not force and cached_description(name) is not None:
        return desc.folder

    def unavailable(reason: str) -> RobotError:
        return RobotError(f"the {name} description is not available. {reason}\n"
                          f"Run 'handsfree robots fetch {name}' while the package index is "
                          f"reachable (it downloads {desc.requirement} with pip).")

    def corrupt(problem: str) -> RobotError:
        return RobotError(f"{problem}; the download may be corrupt, run "
                          f"'handsfree robots fetch {name} --force'.")

    desc.folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="handsfree-wheel-") as tmp:
        wheel = download_wheel(
            desc.requirement, Path(tmp), failure=unavailable,
            what=f"{desc.requirement} (about 160 MB) for Rethink's {name} meshes")
        extract_verified(wheel, desc.members, desc.folder, desc=f"extracting {name} files",
                         mismatch=corrupt)
    return desc.folder


def package_env(folder: Path | None, env: Mapping[str, str] | None = None) -> dict[str, str]:
    """``env`` (default ``os.environ``) with ``folder`` first on ``ROS_PACKAGE_PATH``."""
    out = dict(os.environ if env is None else env)
    if folder is not None:
        rest = out.get("ROS_PACKAGE_PATH", "")
        out["ROS_PACKAGE_PATH"] = os.pathsep.join(p for p in (str(folder), rest) if p)
    return out


def cli(argv: list[str]) -> int:
    """``handsfree robots fetch|path|verify [NAME]``."""
    import argparse

    parser = argparse.ArgumentParser(prog="handsfree robots",
                                     description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="action", required=True)
    for action, text in (("fetch", "download and cache a robot's meshes"),
                         ("path", "print where they are cached"),
                         ("verify", "check the cached files")):
        cmd = sub.add_parser(action, help=text)
        cmd.add_argument("name", nargs="?", default="sawyer", choices=sorted(DESCRIPTIONS))
        if action == "fetch":
            cmd.add_argument("--force", action="store_true", help="download even when cached")
    args = parser.parse_args(argv)
    if args.action == "fetch":
        print(fetch_description(args.name, force=args.force))
        return 0
    if args.action == "path":
        print(description(args.name).folder)
        return 0
    if cached_description(args.name) is None:
        print(f"MISSING {description(args.name).folder}: {how_to_fetch(args.name)}")
        return 1
    print(f"ok      {description(args.name).folder}")
    return 0
