"""The physics scene on the page (``--bridge mujoco``): the table, the bin and the objects in
the 3-D view at their live poses, and a *Scene* folder with the task, the pick-and-place
phase, what the gripper holds, the success or the fault, and *New episode*.

The 3-D nodes are drawn from the compiled MuJoCo model's own geoms (boxes and cylinders
of the world, the bin and the objects), so the page shows the scene the physics steps.
*New episode* is a command: only the viewer in control may press it (the control gate
refuses it for others before any callback, and the callback asks again).
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from dataclasses import dataclass

import mujoco
import numpy as np
import viser

from app.physics.world import PhysicsState
from app.security.gate import COMMAND
from app.ui.page.panel import PageSnapshot

_GRASPED_RGB = (40, 200, 80)


def _rgb(rgba) -> tuple[int, int, int]:
    return (int(rgba[0] * 255), int(rgba[1] * 255), int(rgba[2] * 255))


def _wxyz(xmat: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(xmat, dtype=np.float64).ravel())
    return q


@dataclass(frozen=True)
class SceneText:
    """What every viewer's Scene folder shows (Markdown) and whether the task succeeded."""

    text: str
    success: bool


def scene_text(state: PhysicsState, task: str, phase: str) -> SceneText:
    """The Scene folder's text for ``state``, the task in words and the pick-and-place
    phase."""
    if state.grasped:
        holding = f"**holding the {state.grasped.replace('_', ' ')}** (both fingers touch it)"
    elif state.touching:
        holding = "touching the " + ", ".join(t.replace("_", " ") for t in state.touching)
    else:
        holding = "nothing in the gripper"
    lines = [f"Task: **{task}** · episode {state.episode} (seed {state.seed})",
             f"Pick-and-place: {phase} · {holding}",
             f"Simulated time {state.time_s:.1f} s"]
    if state.fault:
        lines.append(f"**Episode ended: {state.fault}**")
    elif state.success:
        lines.append("**✓ Success: the task is done.** Press *New episode* for another.")
    return SceneText("\n\n".join(lines), state.success)


class PhysicsSceneView:
    """The scene's objects in the 3-D view (scene frame = R = MuJoCo's world).

    server: the viser server; scene: the compiled :class:`app.physics.scene.Scene`.
    """

    def __init__(self, server: viser.ViserServer, scene) -> None:
        self._server = server
        self.nodes: dict[str, viser.BoxHandle | viser.CylinderHandle] = {}
        """The scene's nodes by name (``/physics/<geom>``)."""
        self._build(scene)

    def _build(self, scene) -> None:
        """Draw ``scene``'s table, bin and objects (again, after the table was rebuilt)."""
        for old in self.nodes.values():
            old.remove()
        self._scene = scene
        model = scene.model
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        self._objects: dict[int, viser.BoxHandle | viser.CylinderHandle] = {}
        self._colors: dict[int, tuple[int, int, int]] = {}
        self._bin_nodes: dict[int, viser.BoxHandle | viser.CylinderHandle] = {}
        self.nodes = {}
        shown = {0, scene.bin_body, *scene.object_bodies}
        for g in range(model.ngeom):
            body = int(model.geom_bodyid[g])
            if body not in shown:
                continue
            kind, size = int(model.geom_type[g]), model.geom_size[g]
            name = f"/physics/{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or g}"
            color = _rgb(model.geom_rgba[g])
            pose = dict(position=data.geom_xpos[g].copy(), wxyz=_wxyz(data.geom_xmat[g]))
            node: viser.BoxHandle | viser.CylinderHandle
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                node = self._server.scene.add_box(name, color=color,
                                                  dimensions=tuple(2 * size[:3]), **pose)
            elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
                node = self._server.scene.add_cylinder(name, radius=float(size[0]),
                                                       height=float(2 * size[1]), color=color,
                                                       **pose)
            else:
                continue
            self.nodes[name] = node
            if body in scene.object_bodies:
                self._objects[body] = node
                self._colors[body] = color
            elif body == scene.bin_body:
                self._bin_nodes[g] = node
        self._bin_at: np.ndarray | None = None
        self._shown: dict[int, np.ndarray] = {}
        self._grasped: str | None = None

    def update(self, state: PhysicsState) -> None:
        """Move the objects (and the bin after a reset) to ``state``; the grasped object
        turns green. A state of a rebuilt scene (the table on a new W) redraws it all."""
        if state.scene is not self._scene:
            self._build(state.scene)
        for body, pose in zip(self._scene.object_bodies, state.objects):
            node = self._objects.get(body)
            shown = self._shown.get(body)
            if node is None or (shown is not None and np.allclose(shown, pose.p_R, atol=1e-4)
                                and np.allclose(node.wxyz, pose.quat_R, atol=1e-4)):
                continue                       # at rest: nothing sent to the viewers
            node.position = pose.p_R
            node.wxyz = pose.quat_R
            self._shown[body] = pose.p_R
        if state.grasped != self._grasped:
            for body, pose in zip(self._scene.object_bodies, state.objects):
                node = self._objects.get(body)
                if node is not None:
                    node.color = _GRASPED_RGB if pose.name == state.grasped \
                        else self._colors[body]
            self._grasped = state.grasped
        if self._bin_at is None or not np.allclose(self._bin_at, state.bin_R):
            self._move_bin(state.bin_R)

    def _move_bin(self, bin_R: np.ndarray) -> None:
        model = self._scene.model
        data = mujoco.MjData(model)
        data.mocap_pos[model.body_mocapid[self._scene.bin_body]] = bin_R
        mujoco.mj_kinematics(model, data)
        for g, node in self._bin_nodes.items():
            node.position = data.geom_xpos[g].copy()
        self._bin_at = np.array(bin_R, dtype=float)


class SceneControls:
    """One viewer's Scene folder: the status and *New episode*."""

    def __init__(self, gui, client_id: int, panel: PhysicsPanel) -> None:
        self.client_id = client_id
        self._panel = panel
        self.status = gui.add_markdown(panel.view.text)
        self.new_episode = gui.add_button("New episode", icon=viser.Icon.REFRESH,
                                          disabled=True)
        self.new_episode.on_click(panel.new_episode)
        self._shown = panel.view.text
        self._enabled = False

    def refresh(self, page: PageSnapshot) -> None:
        """Show the panel's text; enable *New episode* for the viewer in control."""
        view = self._panel.view
        if view.text != self._shown:
            self.status.content = view.text
            self._shown = view.text
        enabled = self._panel.gate.viewer_may(self.client_id, COMMAND)
        if enabled != self._enabled:
            self.new_episode.disabled = not enabled
            self._enabled = enabled


class PhysicsPanel:
    """The page's Scene folder panel: the logic shared by every viewer's
    :class:`SceneControls`, built in ``container``.

    session: the :class:`app.teleop.session.TeleopSession` (its ``physics``,
    ``pick_place`` and ``gate``: who may start a new episode).
    container: where each viewer's widgets go (the shared *Scene* folder).
    """

    def __init__(self, session, container: AbstractContextManager) -> None:
        self._session = session
        self._container = container
        self.gate = session.gate
        self.task = session.physics.world.scene.config.task
        self.view = self._view()

    def build(self, client: viser.ClientHandle) -> SceneControls:
        """Viewer ``client``'s widgets, in the Scene folder."""
        with self._container:
            return SceneControls(client.gui, client.client_id, self)

    def new_episode(self, event: viser.GuiEvent) -> None:
        """Reset the scene for the viewer in control."""
        if not self.gate.viewer_may(event.client_id, COMMAND):
            if event.client is not None:
                event.client.add_notification("View only", "Take control to reset the scene.",
                                              auto_close_seconds=4.0, color="red")
            return
        self._session.new_episode()

    def refresh(self, page: PageSnapshot) -> None:
        """Read the physics state into :attr:`view` (the UI loop, before the viewers)."""
        self.view = self._view()

    def _view(self) -> SceneText:
        s = self._session
        view = scene_text(s.physics.state(), self.task, s.pick_place.state().phase)
        if s.scene_note:
            return SceneText(f"{view.text}\n\n**{s.scene_note}**", view.success)
        return view
