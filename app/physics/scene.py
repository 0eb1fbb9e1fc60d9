"""The MuJoCo scene, composed with ``mujoco.MjSpec``: robosuite's Sawyer with the Rethink
gripper attached to its flange, a table whose top is the workspace W, objects and a bin.

Frames: MuJoCo's world frame is the robot frame R (robosuite's ``base`` body sits at R's
origin exactly as our URDF's ``base`` link). The table's top face is W's rectangle
(``T_robot_workspace``, ``size_m`` from the calibration profile), so the page's W, the
camera image drawn on W and the physics table coincide. Gravity points along −z_W, into
the table: for a horizontal W that is the ordinary down; for the default vertical pane it
is the same scene as a robot mounted on a wall facing its table. The arm and gripper bodies
are gravity-compensated (``gravcomp``), as Sawyer's own controller does, so the joint
servos only track.

Changes to robosuite's files are made on the spec, never on XML text: the arm's torque
motors are replaced by position servos with the same torque limits; the finger pads get
friction (robosuite sets it in Python); collision bits keep the arm from colliding with
itself; each finger servo gets its own joint's range as ctrlrange (the file swaps the two
fingers' ranges, which clamps the open gripper to half its opening).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from app.errors import RobotError
from app.physics.scene_config import SceneConfig
from app.robot.mjcf_files import ARM_XML, GRIPPER_XML
from app.robot.workspace import Workspace

ARM_JOINTS = tuple(f"right_j{i}" for i in range(7))
TORQUE_LIMITS_NM = (80.0, 80.0, 40.0, 40.0, 9.0, 9.0, 9.0)
"""robot.xml's motor ctrlranges [N·m], kept as the servos' force limits."""
SERVO_KP = (900.0, 900.0, 450.0, 450.0, 90.0, 90.0, 60.0)
"""Position gains of the joint servos [N·m/rad]."""
SERVO_KV = (60.0, 60.0, 25.0, 25.0, 4.0, 4.0, 2.0)
"""Velocity gains of the joint servos [N·m·s/rad]."""
ARMATURE = (0.3, 0.3, 0.15, 0.15, 0.03, 0.03, 0.02)
"""Reflected rotor inertia per joint [kg·m²] (robot.xml gives none)."""
GRIPPER = "gripper/"
FINGER_ACTUATORS = (GRIPPER + "gripper_l_finger_joint", GRIPPER + "gripper_r_finger_joint")
FINGER_OPEN_M = (0.020833, -0.020833)
"""Finger targets [m] of the open gripper (l, r), robot.xml's range ends."""
FINGER_CLOSED_M = (-0.0115, 0.0115)
"""Finger targets [m] of the closed gripper."""
PAD_GEOMS = tuple(GRIPPER + g for g in ("l_fingerpad_g0", "r_fingerpad_g0", "l_fingertip_g0",
                                         "r_fingertip_g0", "l_finger_g0", "r_finger_g0"))
PAD_FRICTION = (1.2, 0.01, 0.0002)
"""Sliding, torsional, rolling friction of the finger pads and the objects."""
TOOL_SITE = GRIPPER + "grip_site"
FLANGE_BODY = "right_hand"
# collision bits: the arm (2) collides with the table and the objects (1) but not itself
_ARM_TYPE, _ARM_AFFINITY = 2, 1
_WORLD_TYPE, _WORLD_AFFINITY = 1, 3


@dataclass(frozen=True)
class Scene:
    """A compiled scene and where its parts live in it.

    model: the compiled ``mujoco.MjModel``. workspace: W. config: the scene settings.
    arm_qpos / arm_dof: (7,) qpos and dof addresses of right_j0 … right_j6.
    arm_actuators: (7,) servo actuator ids; finger_actuators: (2,) ids (l, r).
    finger_qpos: (2,) qpos addresses of the finger slides.
    object_bodies / object_qpos: per object, its body id and free joint's qpos address.
    bin_center_W: (2,) the bin's centre on W [m] in the compiled model (moved on reset).
    tool_site: grip site id (the tool point); flange_body: ``right_hand``'s body id.
    pad_geoms: ids of the finger geoms that touch objects.
    """

    model: mujoco.MjModel
    workspace: Workspace
    config: SceneConfig
    arm_qpos: np.ndarray
    arm_dof: np.ndarray
    arm_actuators: np.ndarray
    finger_actuators: np.ndarray
    finger_qpos: np.ndarray
    object_bodies: tuple[int, ...]
    object_qpos: tuple[int, ...]
    object_geoms: tuple[int, ...]
    bin_body: int
    table_geom: int
    tool_site: int
    flange_body: int
    pad_geoms: frozenset[int]

    @property
    def object_names(self) -> tuple[str, ...]:
        """Names of the objects, in ``config.objects`` order."""
        return tuple(o.name for o in self.config.objects)


def _quat_of(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return q


def _look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> tuple[float, ...]:
    """A camera's ``xyaxes`` looking from ``eye`` at ``target`` (both in R, [m])."""
    forward = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(forward, up)
    x /= np.linalg.norm(x)
    return tuple(np.concatenate([x, np.cross(x, forward)]))


def _load(path: Path) -> mujoco.MjSpec:
    if not path.is_file():
        raise RobotError(f"MJCF file {path} is missing: run 'handsfree robots fetch sawyer'")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise RobotError(f"cannot read MJCF {path}: {exc}; run 'handsfree robots fetch "
                         "sawyer --force'") from None


def _arm_spec(mjcf_dir: Path) -> mujoco.MjSpec:
    arm = _load(mjcf_dir / ARM_XML)
    gripper = _load(mjcf_dir / GRIPPER_XML)
    for actuator in list(arm.actuators):
        arm.delete(actuator)
    arm.body(FLANGE_BODY).add_frame().attach_body(gripper.body("gripper_base"), GRIPPER, "")
    for geom in arm.geoms:
        if geom.contype or geom.conaffinity:
            if geom.name.startswith(GRIPPER):
                continue
            geom.contype, geom.conaffinity = _ARM_TYPE, _ARM_AFFINITY
    for body in arm.bodies:
        body.gravcomp = 1.0
    for name in PAD_GEOMS:
        arm.geom(name).friction = PAD_FRICTION
        arm.geom(name).condim = 4
    for name in FINGER_ACTUATORS:
        finger = arm.actuator(name)
        finger.ctrlrange = tuple(arm.joint(finger.target).range)
    for i, joint in enumerate(ARM_JOINTS):
        arm.joint(joint).armature = ARMATURE[i]
        servo = arm.add_actuator(name=f"servo_{joint}", target=joint,
                                 trntype=mujoco.mjtTrn.mjTRN_JOINT)
        servo.set_to_position(kp=SERVO_KP[i], kv=SERVO_KV[i])
        servo.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        servo.forcerange = (-TORQUE_LIMITS_NM[i], TORQUE_LIMITS_NM[i])
        jr = arm.joint(joint).range
        servo.ctrlrange = (jr[0], jr[1])
    return arm


def build_spec(mjcf_dir: Path, workspace: Workspace, config: SceneConfig) -> mujoco.MjSpec:
    """The scene's spec (not compiled): the robot, the table on W, the objects, the bin.

    Object and bin poses here are placeholders; :class:`app.physics.world.PhysicsWorld`
    draws them from the seed on every reset.
    """
    spec = _arm_spec(mjcf_dir)
    spec.modelname = "handsfree_pick_and_place"
    T = workspace.T_robot_workspace
    R_W, z_W = T[:3, :3], T[:3, 2]
    q_W = _quat_of(R_W)
    spec.option.timestep = config.timestep_s
    spec.option.gravity = tuple(-9.81 * z_W)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    w, h = workspace.size_m
    world = spec.worldbody
    world.add_light(pos=tuple(T[:3, 3] + 1.5 * z_W), dir=tuple(-z_W), diffuse=(0.8, 0.8, 0.8))
    t = config.table_thickness_m
    world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=(w / 2, h / 2, t / 2),
                   pos=tuple(workspace.to_robot(np.array([w / 2, h / 2, -t / 2]))),
                   quat=tuple(q_W), rgba=(0.72, 0.62, 0.50, 1.0), friction=(0.8, 0.005, 0.0001),
                   contype=_WORLD_TYPE, conaffinity=_WORLD_AFFINITY)
    _add_bin(world, workspace, config, q_W)
    for obj in config.objects:
        body = world.add_body(name=obj.name, pos=tuple(workspace.center_R), quat=tuple(q_W))
        body.add_freejoint(name=f"{obj.name}_free")
        half = obj.size_m / 2
        if obj.shape == "box":
            geom_type, size = mujoco.mjtGeom.mjGEOM_BOX, (half, half, half)
        else:
            geom_type, size = mujoco.mjtGeom.mjGEOM_CYLINDER, (half, half, 0.0)
        body.add_geom(name=f"{obj.name}_geom", type=geom_type, size=size, rgba=obj.rgba,
                      mass=obj.mass_kg, friction=PAD_FRICTION, condim=4,
                      contype=_WORLD_TYPE, conaffinity=_WORLD_AFFINITY)
    eye = workspace.center_R + 0.75 * z_W - 0.55 * T[:3, 1] + 0.2 * T[:3, 0]
    world.add_camera(name="scene", pos=tuple(eye),
                     xyaxes=_look_at(eye, workspace.center_R, up=z_W), fovy=55.0)
    return spec


def _add_bin(world, workspace: Workspace, config: SceneConfig, q_W: np.ndarray) -> None:
    """A square tray on W: a thin floor and four walls (a mocap body, moved on reset)."""
    s, wall, th = config.bin_size_m, config.bin_wall_m, 0.006
    body = world.add_body(name="bin", pos=tuple(workspace.center_R), quat=tuple(q_W), mocap=True)
    rgba = (0.35, 0.35, 0.38, 1.0)
    body.add_geom(name="bin_floor", type=mujoco.mjtGeom.mjGEOM_BOX,
                  size=(s / 2, s / 2, th / 2), pos=(0, 0, th / 2), rgba=(0.25, 0.45, 0.30, 1),
                  contype=_WORLD_TYPE, conaffinity=_WORLD_AFFINITY)
    for k, (dx, dy) in enumerate(((1, 0), (-1, 0), (0, 1), (0, -1))):
        size = (th / 2, s / 2 + th, wall / 2) if dx else (s / 2 + th, th / 2, wall / 2)
        body.add_geom(name=f"bin_wall{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=size,
                      pos=(dx * (s / 2 + th / 2), dy * (s / 2 + th / 2), wall / 2), rgba=rgba,
                      contype=_WORLD_TYPE, conaffinity=_WORLD_AFFINITY)


def build_scene(mjcf_dir: Path, workspace: Workspace, config: SceneConfig | None = None) -> Scene:
    """Compose and compile the scene; RobotError when the MJCF is missing or does not load."""
    config = config or SceneConfig()
    spec = build_spec(mjcf_dir, workspace, config)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise RobotError(f"the MuJoCo scene does not compile: {exc}") from None

    def jid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def aid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    def gid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)

    def bid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

    arm = [jid(j) for j in ARM_JOINTS]
    fingers = [jid(GRIPPER + j) for j in ("l_finger_joint", "r_finger_joint")]
    objects = [o.name for o in config.objects]
    pads = {gid(g) for g in PAD_GEOMS}
    pads |= {g for g in range(model.ngeom)
             if model.geom_bodyid[g] in (bid(GRIPPER + "l_finger_tip"), bid(GRIPPER + "r_finger_tip"),
                                         bid(GRIPPER + "l_finger"), bid(GRIPPER + "r_finger"))
             and model.geom_conaffinity[g]}
    return Scene(
        model=model, workspace=workspace, config=config,
        arm_qpos=np.array([model.jnt_qposadr[j] for j in arm]),
        arm_dof=np.array([model.jnt_dofadr[j] for j in arm]),
        arm_actuators=np.array([aid(f"servo_{j}") for j in ARM_JOINTS]),
        finger_actuators=np.array([aid(a) for a in FINGER_ACTUATORS]),
        finger_qpos=np.array([model.jnt_qposadr[j] for j in fingers]),
        object_bodies=tuple(bid(n) for n in objects),
        object_qpos=tuple(int(model.jnt_qposadr[jid(f"{n}_free")]) for n in objects),
        object_geoms=tuple(gid(f"{n}_geom") for n in objects),
        bin_body=bid("bin"), table_geom=gid("table"),
        tool_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE),
        flange_body=bid(FLANGE_BODY), pad_geoms=frozenset(pads))
