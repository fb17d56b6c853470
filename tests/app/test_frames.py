import io

import mujoco
import numpy as np
from PIL import Image

from lilac.app.frames import FrameStreamer
from lilac.runtime.policy import Policy
from lilac.runtime.session import Session
from lilac.world.render import DeskRenderer


def test_frames_are_jpeg_with_the_control_space_drawn(tiny_runs, encoder, sim, robot):
    session = Session({"lilac": Policy.load(tiny_runs / "lilac", encoder=encoder)}, robot=robot)
    session.reset("open-drawer", 2)
    streamer = FrameStreamer(session, width=320, height=240)
    renderer = DeskRenderer(sim, 320, 240)
    data = mujoco.MjData(sim.model)
    try:
        plain = np.asarray(Image.open(io.BytesIO(streamer.render(renderer, data))))
        session.say(next(e.text for e in session.policy.index.exemplars if e.kind == "instruction"))
        assert len(session.axes()) == 2
        drawn = np.asarray(Image.open(io.BytesIO(streamer.render(renderer, data))))
    finally:
        renderer.close()
    assert plain.shape == drawn.shape == (240, 320, 3)
    changed = np.abs(drawn.astype(int) - plain.astype(int)).max(axis=2) > 60
    assert changed.sum() > 30, "no arrows appeared on the frame"
