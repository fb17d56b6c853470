"""Camera streams for datasets: the scene's cameras rendered offscreen at each recorded frame.

Dataset camera names are the scene's camera names (``front``, ``overview``, ``behind``, ``side``)
and the robot's (``wrist``, the camera on the hand: ``panda/wrist`` in the model); LeRobot's feature
keys cannot hold a '/'.

    rig = CameraRig(sim, {"front": (240, 320), "wrist": (240, 320)})
    recorder = Recorder.open(root, state_names(), cameras=rig.spec)   # or, appending: CameraRig(sim, recorder.cameras)
    recorder.add_frame(state, action, images=rig.capture())            # captured at the state of that frame
"""

from __future__ import annotations

import numpy as np

from lilac.world.render import DeskRenderer
from lilac.world.sim import DeskSim

ROBOT_PREFIX = "panda/"


def model_camera(sim: DeskSim, name: str) -> str:
    """The model's name for dataset camera ``name``; a clear error listing the choices otherwise."""
    names = [sim.model.camera(i).name for i in range(sim.model.ncam)]
    for candidate in (name, ROBOT_PREFIX + name):
        if candidate in names and "/" not in name:
            return candidate
    choices = ", ".join(n.removeprefix(ROBOT_PREFIX) for n in names)
    raise ValueError(f"no camera {name!r} in the scene; choose from {choices}")


def check_cameras(sim: DeskSim, spec: dict[str, tuple[int, int]]) -> dict[str, str]:
    """Dataset camera name -> model camera name, after checking names and frame sizes (no rendering)."""
    for name, (height, width) in spec.items():
        if height % 2 or width % 2 or height < 16 or width < 16:
            raise ValueError(f"camera {name!r}: frames need even sides of at least 16 pixels, got {height}x{width}")
    return {name: model_camera(sim, name) for name in spec}


class CameraRig:
    """One offscreen renderer per camera of one sim; ``spec``: name -> (height, width), as
    ``Recorder.open(cameras=...)`` takes it and ``Recorder.cameras`` gives it back."""

    def __init__(self, sim: DeskSim, spec: dict[str, tuple[int, int]]):
        self.sim, self.spec = sim, {name: (int(h), int(w)) for name, (h, w) in spec.items()}
        resolved = check_cameras(sim, self.spec)
        self._renderers = {
            name: DeskRenderer(sim, self.spec[name][1], self.spec[name][0], camera) for name, camera in resolved.items()
        }

    def capture(self, data=None) -> dict[str, np.ndarray]:
        """An RGB frame per camera of the sim's current state, or of ``data`` (an ``MjData`` of the
        same model, e.g. a copy taken in a control loop to render elsewhere)."""
        return {name: renderer.frame(data) for name, renderer in self._renderers.items()}

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
