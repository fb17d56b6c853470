"""The fallback view: offscreen frames of the desk with the control space drawn on it, as JPEG.

Pages draw the desk themselves (WebGL, ``scene``); only a page whose browser has no WebGL asks
for these frames (``frames {on: true}``), and the streamer renders only while at least one page
wants them, so a server with no such page renders nothing. It renders from the operator's view
(``scene.VIEWS``), so "left" is the same screen left as in the 3D view.

The streamer thread copies the robot's configuration and the control space under the session lock
(well under a millisecond: a copy and one pass of the policy's state path), then renders from its
own ``MjData`` outside the lock, so rendering (about 45 ms at 640x480 with software Mesa, with the
GIL released) never delays a control tick. The two stick axes are drawn as arrows at the end
effector: the motion a full deflection held for one second would make (drawn at least
``MIN_ARROW`` long, so a slow axis still shows its direction).
"""

from __future__ import annotations

import io
import math
import threading
import time

import mujoco
import numpy as np
from PIL import Image

from lilac.app.scene import VIEWS, Mirror, View
from lilac.world.render import DeskRenderer

AXIS_COLOURS = ([0.95, 0.25, 0.2, 1.0], [0.2, 0.5, 0.95, 1.0])  # stick x: red, stick y: blue
ARROW_WIDTH = 0.014
MIN_ARROW = 0.08  # metres; a shorter arrow (a slow or mostly rotating axis) is drawn this long to stay visible
IDLE_SECONDS = 0.25  # how often an idle streamer checks whether a page wants frames


def add_arrows(scene: mujoco.MjvScene, origin: np.ndarray, axes: list[list[float]]) -> None:
    """Append one arrow per control axis (its translation part) to ``scene``."""
    for axis, colour in zip(axes, AXIS_COLOURS, strict=False):
        if scene.ngeom >= scene.maxgeom:
            return
        motion = np.asarray(axis[:3], dtype=float)
        length = float(np.linalg.norm(motion))
        if length < 1e-6:
            continue
        tip = origin + motion * max(1.0, MIN_ARROW / length)
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9), np.array(colour))
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, ARROW_WIDTH, origin, tip)
        scene.ngeom += 1


def free_camera(view: View) -> mujoco.MjvCamera:
    """A MuJoCo free camera at ``view``'s eye looking at its target."""
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    offset = np.subtract(view.target, view.position)
    camera.lookat[:] = view.target
    camera.distance = float(np.linalg.norm(offset))
    camera.azimuth = math.degrees(math.atan2(offset[1], offset[0]))
    camera.elevation = math.degrees(math.asin(offset[2] / camera.distance))
    return camera


class FrameStreamer:
    def __init__(self, session, width: int = 640, height: int = 480, fps: float = 12.0, quality: int = 75):
        self.session, self.fps, self.quality = session, fps, quality
        self.width, self.height = width, height
        self.latest: tuple[int, bytes] = (0, b"")
        self.render_ms: list[float] = []
        self.wanted_by: set = set()  # the pages that asked for frames
        self._wanted = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def want(self, page, on: bool) -> None:
        """``page`` asks for frames (on) or no longer needs them; rendering runs while anyone asks."""
        (self.wanted_by.add if on else self.wanted_by.discard)(page)
        (self._wanted.set if self.wanted_by else self._wanted.clear)()
        if on and self._thread is None:
            self._thread = threading.Thread(target=self._run, name="lilac-frames", daemon=True)
            self._thread.start()

    def wants(self, page) -> bool:
        return page in self.wanted_by

    def stop(self) -> None:
        self._stop.set()
        self._wanted.set()  # wake an idle streamer so it sees the stop
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None

    def _run(self) -> None:
        renderer = DeskRenderer(self.session.robot, self.width, self.height, camera=free_camera(VIEWS["operator"]))
        mirror = Mirror(self.session.robot)  # the GL context lives on this thread, the copy too
        try:
            while not self._stop.is_set():
                if not self._wanted.wait(IDLE_SECONDS):
                    continue
                began = time.perf_counter()
                try:
                    self.latest = (self.latest[0] + 1, self.render(renderer, mirror))
                except Exception as exc:  # one bad frame must not end the live view
                    self.session.messages.append(f"frame failed: {exc}")
                self.render_ms.append((time.perf_counter() - began) * 1e3)
                del self.render_ms[:-200]
                self._stop.wait(max(0.0, 1.0 / self.fps - (time.perf_counter() - began)))
        finally:
            renderer.close()

    def render(self, renderer: DeskRenderer, mirror: Mirror) -> bytes:
        session = self.session
        with session.lock:
            if session.lost:  # nothing new to draw: keep showing the last frame
                return self.latest[1]
            mirror.capture()
            axes = session.axes()
            origin = session.robot.tcp_pose()[0]
        mujoco.mj_forward(mirror.model, mirror.data)
        pixels = renderer.frame(mirror.data, decorate=lambda scene: add_arrows(scene, origin, axes))
        buffer = io.BytesIO()
        Image.fromarray(pixels).save(buffer, "JPEG", quality=self.quality)
        return buffer.getvalue()
