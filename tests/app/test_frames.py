import asyncio
import io

import numpy as np
from PIL import Image

from lilac.app.frames import FrameStreamer, free_camera
from lilac.app.scene import VIEWS, Mirror
from lilac.runtime.policy import Policy
from lilac.runtime.session import Session
from lilac.world.render import DeskRenderer
from tests.app_fixtures import Page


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


def test_only_a_page_that_asks_gets_frames_and_nothing_renders_before(app_server):
    streamer = app_server["app"].state.streamer

    async def scenario():
        async with Page.open(app_server) as drawing, Page.open(app_server) as fallback:
            await drawing.next("state")
            await asyncio.sleep(0.5)
            assert streamer.render_ms == [], "the server rendered frames nobody asked for"
            await fallback.send({"type": "frames", "on": True})
            for _ in range(100):  # the streamer's GL context and first frame (seconds on a loaded machine)
                if fallback.frames:
                    break
                await asyncio.sleep(0.1)
            assert fallback.frames > 0 and drawing.frames == 0
            await fallback.send({"type": "frames", "on": False})
            await asyncio.sleep(0.3)
            rendered = len(streamer.render_ms)
            await asyncio.sleep(1.0)
            assert len(streamer.render_ms) == rendered, "it kept rendering after the page stopped asking"

    asyncio.run(scenario())
