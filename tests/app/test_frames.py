import io

import numpy as np
from PIL import Image

from lilac.app.frames import FrameStreamer, free_camera
from lilac.app.scene import VIEWS, Mirror
from lilac.runtime.policy import Policy
from lilac.runtime.session import Session
from lilac.world.render import DeskRenderer


def test_fallback_frames_are_jpeg_with_the_control_space_drawn(tiny_runs, encoder, sim, robot):
    session = Session({"lilac": Policy.load(tiny_runs / "lilac", encoder=encoder)}, robot=robot)
    session.reset("open-drawer", 2)
    streamer = FrameStreamer(session, width=320, height=240)
    renderer = DeskRenderer(sim, 320, 240, camera=free_camera(VIEWS["operator"]))
    mirror = Mirror(robot)
    try:
        plain = np.asarray(Image.open(io.BytesIO(streamer.render(renderer, mirror))))
        session.say(next(e.text for e in session.policy.index.exemplars if e.kind == "instruction"))
        assert len(session.axes()) == 2
        drawn = np.asarray(Image.open(io.BytesIO(streamer.render(renderer, mirror))))
    finally:
        renderer.close()
    assert plain.shape == drawn.shape == (240, 320, 3)
    changed = np.abs(drawn.astype(int) - plain.astype(int)).max(axis=2) > 60
    assert changed.sum() > 30, "no arrows appeared on the frame"
