"""The scene camera: MuJoCo renders the physics scene offscreen, in its own worker.

The ``scene`` camera of :mod:`app.physics.scene` looks at W from above and beside. The
worker renders the bridge's newest :class:`~app.physics.world.PhysicsState` into its own
``MjData`` at ``rate_hz`` and keeps the last image; the recorder takes the newest one for
each dataset frame (so between renders a frame repeats; :attr:`SceneCamera.renders` counts
them). It draws the collision shapes (the arm's capsules and cylinders, the gripper's pads,
the table, the bin and the objects) without shadows: software OpenGL draws Rethink's
meshes at well under a frame a second on a loaded CPU.

Without an offscreen OpenGL (EGL or OSMesa) the camera is off: :attr:`SceneCamera.note`
says why in one line, and :meth:`latest` returns None.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import mujoco
import numpy as np

from app.physics.world import PhysicsState
from app.worker import Worker

_NO_GL = ("scene camera off: no offscreen OpenGL for MuJoCo ({}); install Debian's libegl1 "
          "and libgl1-mesa-dri (MUJOCO_GL=egl) or libosmesa6 (MUJOCO_GL=osmesa), set before "
          "mujoco is first imported")


class SceneCamera:
    """Renders the scene at ``rate_hz`` [Hz] into ``width`` × ``height`` [px] RGB images.

    scene: the compiled :class:`app.physics.scene.Scene`. state: returns the newest
    physics state (called on the camera's thread).
    """

    def __init__(self, scene, state: Callable[[], PhysicsState], width: int = 320,
                 height: int = 240, rate_hz: float = 15.0) -> None:
        self.scene = scene
        self.size = (height, width)
        self._state = state
        self._lock = threading.Lock()
        self._image: np.ndarray | None = None
        self._renderer = None
        self._renderer_thread: threading.Thread | None = None
        self._data = mujoco.MjData(scene.model)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = [1, 0, 0, 0, 0, 0]
        self.note: str | None = None
        """Why the camera is off, or None."""
        self.renders = 0
        """Images rendered so far."""
        self.render_s: list[float] = []
        """Wall time of recent renders [s] (the benchmark reads them)."""
        self._worker = Worker("scene-camera", self._render, period_s=1.0 / rate_hz,
                              on_error=self._failed, on_exit=self.close)

    def start(self) -> None:
        """Start rendering (the OpenGL context is made on the camera's own thread)."""
        self._worker.start()

    def stop(self) -> None:
        """Stop rendering and free the OpenGL context (the worker frees its own on its
        thread as it ends: an EGL context current on one thread cannot be freed from another)."""
        self._worker.stop()
        if self._renderer_thread is threading.current_thread():
            self.close()                       # rendered with render_now on this thread

    def close(self) -> None:
        """Free the OpenGL context, on the thread that made it (rendering again makes a new
        one); from any other thread it is left to that thread."""
        if self._renderer_thread is not threading.current_thread():
            return
        renderer, self._renderer = self._renderer, None
        self._renderer_thread = None
        if renderer is not None:
            renderer.close()

    def latest(self) -> np.ndarray | None:
        """(height, width, 3) uint8 RGB, read-only: the newest image, or None."""
        with self._lock:
            return self._image

    def render_now(self, state: PhysicsState) -> np.ndarray | None:
        """Render ``state`` on the caller's thread (when the worker is not started)."""
        if self._renderer is None and self.note is None:
            self._open()
        return None if self._renderer is None else self._draw(state)

    def _open(self) -> None:
        h, w = self.size
        try:
            self._renderer = mujoco.Renderer(self.scene.model, h, w)
            self._renderer_thread = threading.current_thread()
        except Exception as exc:  # noqa: BLE001 - any GL failure turns the camera off
            self.note = _NO_GL.format(f"{type(exc).__name__}: {exc}")
            self._worker.request_stop()

    def _render(self) -> None:
        if self._renderer is None:
            self._open()
            if self._renderer is None:
                return
        self._draw(self._state())

    def _draw(self, state: PhysicsState) -> np.ndarray:
        t0 = time.perf_counter()
        if state.scene is not self.scene:            # the table was rebuilt on a new W
            self._use(state.scene)
        model, data, renderer = self.scene.model, self._data, self._renderer
        assert renderer is not None
        data.qpos[:] = state.qpos
        data.mocap_pos[:] = state.mocap_pos
        mujoco.mj_kinematics(model, data)
        renderer.update_scene(data, camera="scene", scene_option=self._option)
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            renderer.scene.flags[flag] = 0
        image = renderer.render().copy()
        image.setflags(write=False)
        with self._lock:
            self._image = image
        self.renders += 1
        self.render_s = (self.render_s + [time.perf_counter() - t0])[-64:]
        return image

    def _use(self, scene) -> None:
        """Render ``scene`` from now on (on the thread that owns the renderer)."""
        h, w = self.size
        if self._renderer is not None:
            self._renderer.close()
        self.scene = scene
        self._data = mujoco.MjData(scene.model)
        self._renderer = mujoco.Renderer(scene.model, h, w)

    def _failed(self, exc: Exception) -> None:
        self.note = f"scene camera stopped: {type(exc).__name__}: {exc}"
        self._worker.request_stop()
