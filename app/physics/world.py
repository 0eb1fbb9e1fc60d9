"""The physics of one scene: reset from a seed, servo targets, steps, and what happened.

:class:`PhysicsWorld` owns the ``MjData``; one thread steps it (the MuJoCo bridge's
worker). Everything other threads read is an immutable :class:`PhysicsState` made after
each batch of steps. After a fault (non-finite state, deep penetration, an object off the
table) the world stops stepping and keeps the fault until :meth:`reset`: the robot holds
where it was and the episode ends with that reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from app.errors import InvalidInputError
from app.physics.scene import FINGER_CLOSED_M, FINGER_OPEN_M, Scene

PENETRATION_LIMIT_M = 0.02
"""A contact deeper than this [m] means the simulation is unstable."""
RESTING_M_S = 0.02
"""An object slower than this [m/s] rests (the success test waits for it)."""
OFF_TABLE_M = 0.05
_BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
              mujoco.mjtWarning.mjWARN_BADQACC)
"""An object this far below W's plane [m] has fallen off the table."""


@dataclass(frozen=True)
class ObjectPose:
    """name; p_R: (3,) centre in R [m]; quat_R: (4,) orientation (w, x, y, z) in R;
    p_W: (3,) centre in W [m]."""

    name: str
    p_R: np.ndarray
    quat_R: np.ndarray
    p_W: np.ndarray


@dataclass(frozen=True)
class PhysicsState:
    """The scene after a batch of steps (an immutable snapshot for other threads).

    time_s: simulated time since the reset [s]. arm_q: (7,) joints [rad].
    finger_q: (2,) finger slides [m] (l, r). tool_R: (3,) the grip site in R [m].
    objects: the objects' poses. bin_R / bin_W: (3,) the bin floor's centre in R / W [m].
    touching: objects a finger pad touches; grasped: the object both fingers touch, or None.
    success: the task's object rests in the bin (slower than ``RESTING_M_S``), released. fault: why the episode ended
    early (the robot holds), or None. episode: resets since the world was made. seed: the
    seed of this episode's poses. qpos / mocap_pos: the whole state's positions (to draw it).
    scene: the compiled scene these are of (a new one after the table is rebuilt on a new
    W, :meth:`PhysicsWorld.replace_scene`).
    """

    time_s: float
    arm_q: np.ndarray
    finger_q: np.ndarray
    tool_R: np.ndarray
    objects: tuple[ObjectPose, ...]
    bin_R: np.ndarray
    bin_W: np.ndarray
    touching: tuple[str, ...]
    grasped: str | None
    gripper_closed: bool
    success: bool
    fault: str | None
    episode: int
    seed: int
    qpos: np.ndarray
    mocap_pos: np.ndarray
    scene: Scene = field(repr=False, compare=False)

    def environment_state(self) -> np.ndarray:
        """(7 × objects,) float32: each object's p_R [m] and quaternion, in scene order
        (LeRobot's ``observation.environment_state``)."""
        return np.concatenate([np.concatenate([o.p_R, o.quat_R]) for o in self.objects]
                              ).astype(np.float32)

    def object(self, name: str) -> ObjectPose:
        """The pose of object ``name``."""
        for o in self.objects:
            if o.name == name:
                return o
        raise InvalidInputError(f"no object {name!r} in the scene")


class PhysicsWorld:
    """The scene's ``MjData`` and its control inputs.

    scene: the compiled scene. home_q: (7,) joints [rad] the arm starts each episode at.
    """

    def __init__(self, scene: Scene, home_q: np.ndarray) -> None:
        self.home_q = np.asarray(home_q, dtype=np.float64).copy()
        self._episode = -1
        self._closed = False
        self._fault: str | None = None
        self.state = self.replace_scene(scene, scene.config.seed)

    def replace_scene(self, scene: Scene, seed: int) -> PhysicsState:
        """Step ``scene`` from now on (the table rebuilt on a new W: same robot, objects
        and settings): a new episode drawn from ``seed``, arm at home, gripper open."""
        self.scene = scene
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        self._seed = int(seed)
        adr = np.array(scene.object_qpos)
        self._object_pos = adr[:, None] + np.arange(3)
        self._object_quat = adr[:, None] + np.arange(3, 7)
        m = self.model
        self._task_dof = int(m.jnt_dofadr[m.body_jntadr[scene.object_bodies[0]]])
        self._geom_object = dict(zip(scene.object_geoms, scene.object_names))
        self._pad_side = {g: ("l" if "l_finger" in m.body(int(m.geom_bodyid[g])).name else "r")
                          for g in scene.pad_geoms}
        self.state = self.reset(seed)
        return self.state

    # -- inputs ----------------------------------------------------------------------------
    def set_arm_target(self, q: np.ndarray) -> None:
        """Servo targets (7,) [rad]; clipped to the joint ranges by MuJoCo."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise InvalidInputError(f"arm target must be 7 finite joint angles [rad], got {q}")
        self.data.ctrl[self.scene.arm_actuators] = q

    def set_gripper(self, closed: bool) -> None:
        """Close (True) or open the fingers (position servos, force-limited to 20 N)."""
        self._closed = bool(closed)
        self.data.ctrl[self.scene.finger_actuators] = FINGER_CLOSED_M if closed else FINGER_OPEN_M

    # -- episodes --------------------------------------------------------------------------
    def reset(self, seed: int) -> PhysicsState:
        """New episode: arm at home, gripper open, objects and bin drawn from ``seed``."""
        m, d, sc = self.model, self.data, self.scene
        mujoco.mj_resetData(m, d)
        self._episode += 1
        self._seed = int(seed)
        self._fault = None
        d.qpos[sc.arm_qpos] = self.home_q
        self.set_arm_target(self.home_q)
        self.set_gripper(False)
        d.qpos[sc.finger_qpos] = FINGER_OPEN_M
        bin_W, placed = draw_layout(sc, self._seed)
        ws = sc.workspace
        d.mocap_pos[m.body_mocapid[sc.bin_body]] = ws.to_robot(np.array([*bin_W, 0.0]))
        for adr, (p_W, yaw) in zip(sc.object_qpos, placed):
            d.qpos[adr:adr + 3] = ws.to_robot(p_W)
            d.qpos[adr + 3:adr + 7] = _quat_W_yaw(ws.T_robot_workspace[:3, :3], yaw)
        mujoco.mj_forward(m, d)
        self.state = self._snapshot()
        return self.state

    def step(self, n: int) -> PhysicsState:
        """Advance ``n`` physics steps (none after a fault); the new state."""
        if self._fault is None:
            for _ in range(n):
                mujoco.mj_step(self.model, self.data)
            self._fault = self._check()
        self.state = self._snapshot()
        return self.state

    @property
    def faulted(self) -> str | None:
        """Why the episode ended early, or None."""
        return self._fault

    # -- what happened ---------------------------------------------------------------------
    def _objects_W(self) -> tuple[np.ndarray, np.ndarray]:
        """(k, 3) the objects' centres in R and in W [m] (one matrix product)."""
        p_R = self.data.qpos[self._object_pos]
        T = self.scene.workspace.T_workspace_robot
        return p_R, p_R @ T[:3, :3].T + T[:3, 3]

    def _check(self) -> str | None:
        d, sc = self.data, self.scene
        bad = sum(int(d.warning[w].number) for w in _BAD_STATE)
        if bad or not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            # MuJoCo resets a non-finite state to the model's defaults and warns
            return "the simulation went unstable (non-finite state); press New episode"
        if d.ncon:
            deepest = float(np.min(d.contact.dist[:d.ncon]))
            if deepest < -PENETRATION_LIMIT_M:
                return (f"the simulation went unstable (penetration of {-deepest * 1e3:.0f} "
                        "mm); press New episode")
        low = np.flatnonzero(self._objects_W()[1][:, 2] < -OFF_TABLE_M)
        if low.size:
            name = sc.object_names[int(low[0])].replace("_", " ")
            return f"the {name} fell off the table; press New episode"
        return None

    def _contacts(self) -> tuple[set[str], set[str]]:
        """(objects touched by any finger, objects touched by both fingers)."""
        d = self.data
        if not d.ncon:
            return set(), set()
        g = np.stack([d.contact.geom1[:d.ncon], d.contact.geom2[:d.ncon]], axis=1)
        side: dict[str, set[str]] = {}
        for pad_col in (0, 1):
            pads, others = g[:, pad_col], g[:, 1 - pad_col]
            for pad, other in zip(pads.tolist(), others.tolist()):
                finger = self._pad_side.get(pad)
                obj = self._geom_object.get(other)
                if finger is not None and obj is not None:
                    side.setdefault(obj, set()).add(finger)
        return set(side), {o for o, s in side.items() if len(s) == 2}

    def _snapshot(self) -> PhysicsState:
        m, d, sc = self.model, self.data, self.scene
        p_R, p_W = self._objects_W()
        quats = d.qpos[self._object_quat]
        objects = tuple(ObjectPose(name, p_R[i], quats[i], p_W[i])
                        for i, name in enumerate(sc.object_names))
        bin_R = d.mocap_pos[m.body_mocapid[sc.bin_body]].copy()
        bin_W = sc.workspace.to_workspace(bin_R)
        touching, grasped = self._contacts()
        task = objects[0]
        inside = np.all(np.abs(task.p_W[:2] - bin_W[:2]) < sc.config.bin_size_m / 2 - 0.005)
        resting = (task.p_W[2] < sc.config.bin_wall_m + sc.config.objects[0].size_m
                   and np.linalg.norm(d.qvel[self._task_dof:self._task_dof + 3]) < RESTING_M_S)
        success = bool(inside and resting and task.name not in touching and self._fault is None)
        return PhysicsState(
            time_s=float(d.time), arm_q=d.qpos[sc.arm_qpos].copy(),
            finger_q=d.qpos[sc.finger_qpos].copy(),
            tool_R=d.site_xpos[sc.tool_site].copy(), objects=objects,
            bin_R=bin_R, bin_W=bin_W, touching=tuple(sorted(touching)),
            grasped=next(iter(sorted(grasped)), None), gripper_closed=self._closed,
            success=success, fault=self._fault, episode=self._episode, seed=self._seed,
            qpos=d.qpos.copy(), mocap_pos=d.mocap_pos.copy(), scene=sc)


def _quat_W_yaw(R_W: np.ndarray, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    R = R_W @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.ravel())
    return q


def draw_layout(scene: Scene, seed: int) -> tuple[np.ndarray, list[tuple[np.ndarray, float]]]:
    """The bin's centre (2,) on W [m] and each object's (centre (3,) in W [m], yaw [rad]),
    drawn from ``seed``: inside W by the edge margin, apart by the minimum gap."""
    cfg = scene.config
    w, h = scene.workspace.size_m
    rng = np.random.default_rng(seed)
    lo = np.array([cfg.edge_margin_m, cfg.edge_margin_m])
    hi = np.array([w, h]) - lo
    bin_half = cfg.bin_size_m / 2 + 0.006
    for _ in range(200):
        bin_W = rng.uniform(lo + bin_half - cfg.edge_margin_m / 2,
                            hi - bin_half + cfg.edge_margin_m / 2)
        placed: list[tuple[np.ndarray, float]] = []
        for obj in cfg.objects:
            for _ in range(200):
                xy = rng.uniform(lo, hi)
                clear_bin = np.max(np.abs(xy - bin_W)) > bin_half + cfg.min_gap_m / 2
                clear = all(np.linalg.norm(xy - p[:2]) > cfg.min_gap_m for p, _ in placed)
                if clear_bin and clear:
                    yaw = float(rng.uniform(-cfg.max_yaw_rad, cfg.max_yaw_rad))
                    placed.append((np.array([*xy, obj.size_m / 2 + 0.001]), yaw))
                    break
        if len(placed) == len(cfg.objects):
            return bin_W, placed
    raise InvalidInputError(f"cannot place {len(cfg.objects)} objects and the bin on W "
                            f"({w:.2f} × {h:.2f} m) with gap {cfg.min_gap_m} m; use fewer or "
                            "smaller objects")
