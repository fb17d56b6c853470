"""The app's server: FastAPI serving the page, and one WebSocket per browser tab.

Threads: the control loop (10 Hz, ``runtime.loop``), the frame streamer (``frames``), and the
asyncio event loop for the network. Clients never touch the robot directly: their validated
messages become ``Session`` calls, which the control loop applies on its next tick.

Only pages served from this host may connect (the Origin header is checked: browsers let any
site open a WebSocket to 127.0.0.1). One client controls at a time (the first to connect); the
others watch and are told so when they try to steer. When the controller leaves, the
longest-waiting watcher takes over. A malformed or oversized message closes the connection that
sent it and nothing else.

Server -> page: JSON text messages ``hello``, ``role``, ``state`` (every tick), ``reply`` and
``error``; binary messages are JPEG frames of the live view.
"""

from __future__ import annotations

import asyncio
import contextlib
from contextlib import asynccontextmanager
from pathlib import Path
from urllib.parse import urlparse

from fastapi import FastAPI, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from lilac.app.frames import FrameStreamer
from lilac.app.messages import MessageError, parse
from lilac.robot.base import RobotError
from lilac.runtime.loop import ControlLoop
from lilac.runtime.session import Session, SessionError
from lilac.world.tasks import TASKS

STATIC = Path(__file__).parent / "static"
FRAME_SECONDS = 0.04  # how often each client's sender looks for a new frame
POLICY_VIOLATION = 1008


class Hub:
    """Who is connected, who controls, and the latest state every sender shares."""

    def __init__(self):
        self.clients: list[WebSocket] = []
        self.state: dict = {}
        self.ticked = asyncio.Event()  # set by the control thread after every tick
        self.changed = asyncio.Event()  # set when a new state is ready, then replaced

    @property
    def controller(self) -> WebSocket | None:
        return self.clients[0] if self.clients else None


def create_app(session: Session, record_dir: Path, width: int = 640, height: int = 480, hz: float = 10.0) -> FastAPI:
    hub = Hub()
    loop = ControlLoop(session.tick, hz, on_error=lambda exc: session.messages.append(f"tick failed: {exc}"))
    streamer = FrameStreamer(session, width, height)

    async def refresh_state() -> None:
        """After every tick: one snapshot for all clients, and wake their senders."""
        while True:
            await hub.ticked.wait()
            hub.ticked.clear()
            try:
                snapshot = await run_in_threadpool(session.snapshot)
            except Exception as exc:  # keep serving; the page shows the last good state
                session.messages.append(f"state failed: {exc}")
                continue
            hub.state = {"type": "state", **snapshot, "loop": loop.stats()}
            hub.changed.set()
            hub.changed = asyncio.Event()

    @asynccontextmanager
    async def lifespan(_: FastAPI):
        events = asyncio.get_running_loop()
        loop.after_tick = lambda: events.call_soon_threadsafe(hub.ticked.set)
        loop.start()
        streamer.start()
        refresher = asyncio.create_task(refresh_state())
        try:
            yield
        finally:
            refresher.cancel()
            loop.stop()
            streamer.stop()
            session.close()

    app = FastAPI(title="lilac", lifespan=lifespan)
    app.state.session, app.state.loop, app.state.streamer, app.state.hub = session, loop, streamer, hub
    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/")
    async def index() -> FileResponse:
        return FileResponse(STATIC / "index.html")

    @app.get("/api/state")
    async def state() -> JSONResponse:
        return JSONResponse(hub.state or {"type": "state", **session.snapshot()})

    def handle(message: dict) -> dict | None:
        kind = message["type"]
        if kind == "input":
            session.set_input(message["z"], message["seq"])
            return None
        if kind == "gripper":
            session.press_gripper(message["command"])
            return None
        if kind == "say":
            return {"type": "reply", **session.say(message["text"])}
        if kind == "pop":
            return {"type": "reply", "act": "pop", **session.pop()}
        if kind == "reset":
            session.reset(message["task"], message["seed"], message["condition"])
            return {"type": "reply", "act": "reset", "task": session.task, "seed": session.seed}
        if message["on"]:
            session.start_recording(record_dir)
            return {"type": "reply", "act": "record", "recording": True, "dataset": str(record_dir)}
        episode = session.stop_recording()
        return {"type": "reply", "act": "record", "recording": False, "episode": episode, "dataset": str(record_dir)}

    async def send(ws: WebSocket) -> None:
        """Each new state as soon as it exists; the newest frame, looked for every FRAME_SECONDS."""
        last_tick, last_frame = None, 0
        with contextlib.suppress(WebSocketDisconnect, RuntimeError, ConnectionError):
            while True:
                if hub.state and hub.state["tick"] != last_tick:
                    last_tick = hub.state["tick"]
                    await ws.send_json(hub.state)
                seq, frame = streamer.latest
                if seq != last_frame and frame:
                    last_frame = seq
                    await ws.send_bytes(frame)
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(hub.changed.wait(), FRAME_SECONDS)

    def hello(ws: WebSocket) -> dict:
        role = "controller" if hub.controller is ws else "watcher"
        return {"type": "hello", "role": role, "tasks": list(TASKS), "conditions": list(session.policies)}

    @app.websocket("/ws")
    async def socket(ws: WebSocket) -> None:
        origin = ws.headers.get("origin")
        if origin and urlparse(origin).netloc != ws.headers.get("host"):
            await ws.close(code=POLICY_VIOLATION)  # another site's page: browsers let it try, we do not
            return
        await ws.accept()
        sender = None
        try:
            hub.clients.append(ws)
            await ws.send_json(hello(ws))
            sender = asyncio.create_task(send(ws))
            while True:
                raw = await ws.receive()
                if raw["type"] == "websocket.disconnect":
                    break
                try:
                    message = parse(raw["text"] if raw.get("text") is not None else raw.get("bytes") or b"")
                except MessageError as exc:
                    reason = str(exc).encode("ascii", "replace")[:120].decode()  # a close reason fits 123 bytes
                    await ws.close(code=POLICY_VIOLATION, reason=reason)
                    break
                if ws is not hub.controller:
                    await ws.send_json({"type": "error", "message": "watching: another page controls the robot"})
                    continue
                try:
                    reply = await run_in_threadpool(handle, message)
                except (SessionError, RobotError, ValueError) as exc:
                    reply = {"type": "error", "message": str(exc)}
                if reply:
                    await ws.send_json(reply)
        except (WebSocketDisconnect, RuntimeError):
            pass
        except Exception as exc:  # anything unforeseen ends this connection, never the server
            session.messages.append(f"connection dropped: {type(exc).__name__}")
        finally:
            if sender is not None:
                sender.cancel()
            was_controller = hub.controller is ws
            if ws in hub.clients:
                hub.clients.remove(ws)
            if was_controller and hub.controller is not None:
                with contextlib.suppress(Exception):
                    await hub.controller.send_json({"type": "role", "role": "controller"})

    return app
