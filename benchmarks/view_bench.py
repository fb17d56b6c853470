"""The 3D view's cost: server CPU with no page and with one page, bytes per page, the page's frame rate.

Serves the real app (LILAC and LILA runs) in a child process, as ``lilac serve`` does, and measures
it from outside, so the browser and this script's own work are not counted:

- server CPU (user + system time of its process, from /proc, in % of one core) over ``--seconds``:
  ``no_page`` (nobody connected: the server only ticks); ``no_page_jpeg_stream`` (the same server
  with the fallback view's streamer rendering 640x480 JPEG frames for nobody, as the server did
  before the 3D view, from start-up whether or not a page was open); ``one_page`` (one headless
  Chromium page at 1366x768 controlling, the hand moving back and forth); ``one_fallback_page``
  (one page that asked for the server's frames: a browser without WebGL);
- what a page receives: the scene once (gzipped), then bytes per second and per tick (WebSocket
  payloads counted in Chromium), and for the fallback page;
- the page's frame rate while the hand moves (frames drawn per second, ``lilacView.frames``), at
  1366x768 and 1920x1080, with the resolution scale it settled on and its draw time; and frames
  drawn per second with the hand at rest (the page draws only what changed). Chromium's own CPU
  (all its processes; WebGL is software-rendered by SwiftShader here) is reported beside it.

Prints one JSON object.

    .venv/bin/python benchmarks/view_bench.py --runs out/runs --seconds 10
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import os
import tempfile
import time
import urllib.request
from pathlib import Path

import websockets

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid``."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def descendants(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            children = [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            continue
        for child in children:
            out += [child, *descendants(child)]
    return out


def chromium_cpu() -> float:
    """CPU time of this process's Chromium descendants (the browser, renderer and GPU processes)."""
    total = 0.0
    for pid in descendants(os.getpid()):
        try:
            if "chrom" in Path(f"/proc/{pid}/comm").read_text():
                total += cpu_seconds(pid)
        except OSError:
            pass
    return total


def serve(runs: Path, jpeg_stream: bool, url, stop) -> None:
    """The app server (in a child process) until ``stop`` is set; its page URL into ``url``."""
    import threading

    from lilac.app.server import AppConfig, create_app
    from lilac.app.serving import bind, public_url, uvicorn_server
    from lilac.language.encoder import CachedEncoder, SentenceEncoder
    from lilac.runtime.policy import Policy
    from lilac.runtime.session import Session

    encoder = CachedEncoder(SentenceEncoder())
    policies = {m: Policy.load(runs / m, encoder=encoder) for m in ("lilac", "lila") if (runs / m).exists()}
    session = Session(policies)
    session.reset("open-drawer", 0, "lilac")
    app = create_app(session, Path(tempfile.mkdtemp()) / "recorded", AppConfig())
    sock = bind("127.0.0.1", 0)
    server = uvicorn_server(app)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.05)
    if jpeg_stream:
        app.state.streamer.want("nobody", True)  # the old server: frames rendered whether or not anyone looks
    url.put(public_url("127.0.0.1", sock.getsockname()[1], app.state.token))
    stop.wait()
    server.should_exit = True
    thread.join(10)


class Server:
    def __init__(self, runs: Path, jpeg_stream: bool = False):
        spawn = multiprocessing.get_context("spawn")
        urls, self.stop = spawn.Queue(), spawn.Event()
        self.process = spawn.Process(target=serve, args=(runs, jpeg_stream, urls, self.stop), daemon=True)
        self.process.start()
        self.url = urls.get(timeout=300)

    def cpu_percent(self, seconds: float, during=None) -> float:
        """The server's CPU over ``seconds`` (while ``during(seconds)`` runs, if given)."""
        began, wall = cpu_seconds(self.process.pid), time.monotonic()
        during(seconds) if during else time.sleep(seconds)
        return round(100 * (cpu_seconds(self.process.pid) - began) / (time.monotonic() - wall), 1)

    def close(self) -> None:
        self.stop.set()
        self.process.join(30)


def page_phase(server: Server, seconds: float) -> dict:
    """One Chromium page controlling the robot: bytes, server CPU and the page's frame rate."""
    from playwright.sync_api import sync_playwright

    received = {"bytes": 0}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        page = browser.new_page(viewport={"width": 1366, "height": 768})
        page.on(
            "websocket",
            lambda ws: ws.on(
                "framereceived", lambda data: received.__setitem__("bytes", received["bytes"] + len(data))
            ),
        )
        began = time.monotonic()
        page.goto(server.url)
        view = lambda: page.evaluate("window.lilacView") or {}  # noqa: E731
        while not view().get("frames"):
            page.wait_for_timeout(100)
        ready_s = round(time.monotonic() - began, 2)
        page.fill("#utterance", "open the drawer")
        page.press("#utterance", "Enter")
        page.wait_for_timeout(1000)
        page.click("#scene-canvas")

        def steer(seconds: float) -> None:
            """The hand back and forth: a key held for a second at a time."""
            end, turn = time.monotonic() + seconds, 0
            while time.monotonic() < end:
                key = ("ArrowRight", "ArrowLeft")[turn % 2]
                page.keyboard.down(key)
                page.wait_for_timeout(1000)
                page.keyboard.up(key)
                turn += 1

        def moving(size: tuple[int, int]) -> dict:
            page.set_viewport_size({"width": size[0], "height": size[1]})
            steer(3.0)  # the resolution settles
            frames, chrome, wall = view()["frames"], chromium_cpu(), time.monotonic()
            cpu = server.cpu_percent(seconds, steer)
            elapsed = time.monotonic() - wall
            return {
                "fps": round((view()["frames"] - frames) / elapsed, 1),
                "scale": view()["scale"],
                "draw_ms": round(view()["drawMs"], 1),
                "server_cpu_percent": cpu,
                "chromium_cpu_percent": round(100 * (chromium_cpu() - chrome) / elapsed, 1),
            }

        small = moving((1366, 768))
        bytes_before, seq_before, wall = received["bytes"], page.evaluate("window.lilacState.seq"), time.monotonic()
        steer(seconds)
        elapsed, ticks = time.monotonic() - wall, page.evaluate("window.lilacState.seq") - seq_before
        per_second, per_tick = (received["bytes"] - bytes_before) / elapsed, (received["bytes"] - bytes_before) / ticks
        large = moving((1920, 1080))
        page.wait_for_timeout(1500)  # the hand comes to rest
        frames, chrome = view()["frames"], chromium_cpu()
        cpu_at_rest = server.cpu_percent(seconds)
        at_rest = {
            "fps": round((view()["frames"] - frames) / seconds, 1),
            "server_cpu_percent": cpu_at_rest,
            "chromium_cpu_percent": round(100 * (chromium_cpu() - chrome) / seconds, 1),
        }
        renderer = view()["renderer"]
        browser.close()
    return {
        "renderer": renderer,
        "first_frame_s": ready_s,
        "bytes_per_second": round(per_second),
        "bytes_per_tick": round(per_tick),
        "moving_1366x768": small,
        "moving_1920x1080": large,
        "at_rest_1920x1080": at_rest,
    }


def fallback_phase(server: Server, seconds: float) -> dict:
    """A page without WebGL: it asks for the server's JPEG frames; server CPU and bytes received."""
    url = server.url.replace("http://", "ws://").replace("/?token=", "/ws?token=")
    origin = server.url.split("/?")[0]
    received = {"bytes": 0, "frames": 0}

    async def page() -> float:
        async with websockets.connect(url, origin=origin, max_size=None) as ws:
            await ws.send(json.dumps({"type": "frames", "on": True}))

            async def read() -> None:
                async for message in ws:
                    received["bytes"] += len(message)
                    received["frames"] += isinstance(message, bytes)
                    if isinstance(message, str) and message.startswith('{"type": "ping"'):
                        await ws.send(json.dumps({"type": "pong", "id": json.loads(message)["id"]}))

            reader = asyncio.create_task(read())
            await asyncio.sleep(2.0)  # the streamer starts
            before = dict(received)
            cpu = await asyncio.to_thread(server.cpu_percent, seconds)
            reader.cancel()
            return {
                "server_cpu_percent": cpu,
                "bytes_per_second": round((received["bytes"] - before["bytes"]) / seconds),
                "frames_per_second": round((received["frames"] - before["frames"]) / seconds, 1),
            }

    return asyncio.run(page())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("out/runs"))
    parser.add_argument("--seconds", type=float, default=10.0, help="length of each measurement")
    args = parser.parse_args()
    started = time.time()
    results: dict = {}

    server = Server(args.runs)
    try:
        time.sleep(3.0)  # start-up work (the scene's export) is over
        results["no_page_cpu_percent"] = server.cpu_percent(args.seconds)
        scene = server.url.replace("/?token=", "/api/scene?token=")
        with urllib.request.urlopen(scene) as response:  # urllib asks for no encoding: the whole payload
            results["scene_bytes"] = len(response.read())
        with urllib.request.urlopen(urllib.request.Request(scene, headers={"Accept-Encoding": "gzip"})) as response:
            results["scene_bytes_gzipped"] = len(response.read())
        results["one_page"] = page_phase(server, args.seconds)
        results["one_fallback_page"] = fallback_phase(server, args.seconds)
        time.sleep(2.0)
        results["no_page_after_cpu_percent"] = server.cpu_percent(args.seconds)
    finally:
        server.close()

    server = Server(args.runs, jpeg_stream=True)
    try:
        time.sleep(3.0)
        results["no_page_jpeg_stream_cpu_percent"] = server.cpu_percent(args.seconds)
    finally:
        server.close()
    results["cpu_ratio_no_page_vs_jpeg_stream"] = round(
        results["no_page_cpu_percent"] / max(results["no_page_jpeg_stream_cpu_percent"], 1e-9), 3
    )
    results["load_average"] = [round(v, 1) for v in os.getloadavg()]
    results["wall_seconds"] = round(time.time() - started, 1)
    print(json.dumps(results))


if __name__ == "__main__":
    main()
