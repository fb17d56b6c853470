"""The live view: offscreen frames of the desk with the control space drawn on it, as JPEG.

A streamer thread copies the simulator's state and the control space under the session lock
(well under a millisecond: a copy and one pass of the policy's state path), then renders from
its own ``MjData`` outside the lock, so rendering (about 45 ms at 640x480 with software Mesa,
with the GIL released) never delays a control tick. The two stick axes are drawn
as arrows at the end effector: the motion a full deflection held for one second would make
(drawn at least ``MIN_ARROW`` long, so a slow axis still shows its direction).
"""

from __future__ import annotations

import io
import threading
import time

import mujoco
import numpy as np
from PIL import Image

from lilac.world.render import DeskRenderer

AXIS_COLOURS = ([0.95, 0.25, 0.2, 1.0], [0.2, 0.5, 0.95, 1.0])  # stick x: red, stick y: blue
ARROW_WIDTH = 0.014
MIN_ARROW = 0.08  # metres; a shorter arrow (a slow or mostly rotating axis) is drawn this long to stay visible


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


class FrameStreamer:
    def __init__(self, session, width: int = 640, height: int = 480, fps: float = 12.0, quality: int = 75):
        self.session, self.fps, self.quality = session, fps, quality
        self.width, self.height = width, height
        self.latest: tuple[int, bytes] = (0, b"")
        self.render_ms: list[float] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="lilac-frames", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None

    def _run(self) -> None:
        robot = self.session.robot
        renderer = DeskRenderer(robot, self.width, self.height)  # the GL context lives on this thread
        data = mujoco.MjData(robot.model)
        try:
            while not self._stop.is_set():
                began = time.perf_counter()
                try:
                    self.latest = (self.latest[0] + 1, self.render(renderer, data))
                except Exception as exc:  # one bad frame must not end the live view
                    self.session.messages.append(f"frame failed: {exc}")
                self.render_ms.append((time.perf_counter() - began) * 1e3)
                del self.render_ms[:-200]
                self._stop.wait(max(0.0, 1.0 / self.fps - (time.perf_counter() - began)))
        finally:
            renderer.close()

    def render(self, renderer: DeskRenderer, data: mujoco.MjData) -> bytes:
        session = self.session
        with session.lock:
            if session.lost:  # nothing new to draw: keep showing the last frame
                return self.latest[1]
            session.robot.mirror(data)
            axes = session.axes()
            origin = session.robot.tcp_pose()[0]
        mujoco.mj_forward(session.robot.model, data)
        pixels = renderer.frame(data, decorate=lambda scene: add_arrows(scene, origin, axes))
        buffer = io.BytesIO()
        Image.fromarray(pixels).save(buffer, "JPEG", quality=self.quality)
        return buffer.getvalue()
