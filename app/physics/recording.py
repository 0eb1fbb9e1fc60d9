"""What the physics adds to each recorded frame: object poses, the task's success, and the
scene camera's newest image (:class:`~app.record.sample.SceneSample`)."""

from __future__ import annotations

import sys
import time

import numpy as np

from app.physics.scene_camera import SceneCamera
from app.record.sample import SceneSample


class SceneRecording:
    """The scene camera and the per-frame scene sample of one ``--dataset`` session.

    bridge: the :class:`app.physics.bridge.MujocoBridge`. camera: record the scene
    camera's video (off: the poses and rewards only).
    """

    def __init__(self, bridge, camera: bool = True, first_image_timeout_s: float = 10.0) -> None:
        self._bridge = bridge
        scene = bridge.world.scene
        self._names = scene.object_names
        self.camera = SceneCamera(scene, bridge.state) if camera else None
        if self.camera is not None:
            self.camera.start()
            deadline = time.monotonic() + first_image_timeout_s
            while self.camera.latest() is None and self.camera.note is None \
                    and time.monotonic() < deadline:
                time.sleep(0.02)
            if self.camera.note is not None:
                print(f"note: {self.camera.note}", file=sys.stderr)
                self.camera.stop()
                self.camera = None

    def sample(self) -> SceneSample:
        """This moment's scene part of a frame (cheap: reads immutable snapshots)."""
        state = self._bridge.state()
        image = None
        if self.camera is not None:
            image = self.camera.latest()
            if image is None:
                image = np.zeros((*self.camera.size, 3), np.uint8)
        return SceneSample(self._names, state.environment_state(), bool(state.success), image)

    def stop(self) -> None:
        """Stop the scene camera."""
        if self.camera is not None:
            self.camera.stop()
