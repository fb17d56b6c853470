"""Offscreen frames of the desk and videos of them.

``MUJOCO_GL`` defaults to ``egl`` (set in ``lilac/__init__.py`` before MuJoCo loads, and only when
the user has not chosen a backend); without a GPU that is Mesa's software renderer.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from lilac.world.sim import DeskSim


class RenderError(RuntimeError):
    """Offscreen rendering is not available on this machine."""


class DeskRenderer:
    """Offscreen frames of ``sim``: a ``DeskSim``, or anything with a MuJoCo ``model`` (a robot
    backend) when ``frame`` is always given the ``MjData`` to draw."""

    def __init__(self, sim: DeskSim, width: int = 320, height: int = 240, camera: str | mujoco.MjvCamera = "overview"):
        cameras = [sim.model.camera(i).name for i in range(sim.model.ncam)]
        if isinstance(camera, str) and camera not in cameras:
            raise ValueError(f"no camera {camera!r} in the scene; its cameras: {', '.join(cameras)}")
        self.sim, self.camera = sim, camera
        try:
            self._renderer = mujoco.Renderer(sim.model, height=height, width=width)
        except Exception as exc:  # MuJoCo raises FatalError or RuntimeError depending on the backend
            raise RenderError(
                f"cannot create an offscreen OpenGL context ({exc}); install Debian's libegl1 and "
                "libgl1-mesa-dri, or set MUJOCO_GL=osmesa with libosmesa6"
            ) from None
        self._option = mujoco.MjvOption()
        self._option.sitegroup[:] = 0  # hide the model's axis markers and sites

    def frame(self, data: mujoco.MjData | None = None, decorate=None) -> np.ndarray:
        """An RGB frame of ``data`` (default: the sim's own); ``decorate(scene)`` may add geoms."""
        self._renderer.update_scene(self.sim.data if data is None else data, self.camera, self._option)
        if decorate is not None:
            decorate(self._renderer.scene)
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()


def write_video(frames: list[np.ndarray], path: str | Path, fps: float) -> Path:
    """Write frames as .mp4 (H.264 through imageio-ffmpeg) or .gif, chosen by the suffix."""
    import imageio.v2 as imageio

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ValueError(f"video path must end in .mp4 or .gif, got {path.name!r}")
    if not frames:
        raise ValueError("no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        imageio.mimsave(path, frames, duration=1000 / fps, loop=0)
    else:
        imageio.mimsave(path, frames, fps=fps, codec="libx264", macro_block_size=8, quality=7)
    return path
