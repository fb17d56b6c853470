"""The app under load: control-tick period and jitter, input-to-action latency, frame rate.

Serves the real app (LILAC and LILA runs, 640x480 frames streamed) on a local port and drives it
with a WebSocket client that sends the stick at 20 Hz, as the page does. Latency is measured twice:
on the server, the age of the input each tick acts on (its arrival to the tick),
and end to end, from the client sending an input (with a sequence number) to it receiving the
first state whose tick applied it. Prints one JSON object; quote medians and p99s (the machine is shared and noisy).

    .venv/bin/python benchmarks/app_bench.py --runs out/runs --seconds 30
"""

from __future__ import annotations

import argparse
import asyncio
import json
import threading
import time
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("out/runs"))
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    args = parser.parse_args()

    import uvicorn
    import websockets

    from lilac.app.server import create_app
    from lilac.commands.app import WS_MAX_BYTES
    from lilac.language.encoder import CachedEncoder, SentenceEncoder
    from lilac.runtime.policy import Policy
    from lilac.runtime.session import Session

    encoder = CachedEncoder(SentenceEncoder())
    policies = {m: Policy.load(args.runs / m, encoder=encoder) for m in ("lilac", "lila") if (args.runs / m).exists()}
    session = Session(policies)
    session.reset("open-drawer", 0, "lilac")
    app = create_app(session, Path("/tmp/lilac-bench-recorded"), args.width, args.height)
    server = uvicorn.Server(uvicorn.Config(app, port=0, ws_max_size=WS_MAX_BYTES, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.05)
    port = server.servers[0].sockets[0].getsockname()[1]

    async def drive() -> tuple[list[float], int]:
        sent: dict[int, float] = {}
        latencies: list[float] = []
        frames = 0
        async with websockets.connect(f"ws://127.0.0.1:{port}/ws", max_size=None) as ws:
            await ws.send(json.dumps({"type": "say", "text": "open the drawer"}))
            await asyncio.sleep(3.0)  # warm-up: first ticks, first frames, torch's first calls
            app.state.loop.reset_stats()
            session.input_delays.clear()
            seq, done_up_to = 0, 0
            end = time.perf_counter() + args.seconds
            next_send = time.perf_counter()
            while time.perf_counter() < end:
                if time.perf_counter() >= next_send:
                    seq += 1
                    z = [float(np.sin(seq / 15)), float(np.cos(seq / 23))]  # keep the hand moving
                    sent[seq] = time.perf_counter()
                    await ws.send(json.dumps({"type": "input", "z": z, "seq": seq}))
                    next_send += 0.05
                try:
                    message = await asyncio.wait_for(ws.recv(), max(0.001, next_send - time.perf_counter()))
                except TimeoutError:
                    continue
                if isinstance(message, bytes):
                    frames += 1
                    continue
                state = json.loads(message)
                if state["type"] == "state" and state["applied_input"] > done_up_to:
                    now = time.perf_counter()
                    for s in range(done_up_to + 1, state["applied_input"] + 1):
                        if s in sent:
                            latencies.append((now - sent.pop(s)) * 1e3)
                    done_up_to = state["applied_input"]
        return latencies, frames

    latencies, frames = asyncio.run(drive())
    stats = app.state.loop.stats()
    render = np.asarray(app.state.streamer.render_ms)
    server.should_exit = True
    thread.join(10)
    latencies = np.asarray(latencies)
    print(
        json.dumps(
            {
                "seconds": args.seconds,
                "frame_size": [args.width, args.height],
                "tick_period_ms_median": stats.get("period_ms_median"),
                "tick_period_ms_p99": stats.get("period_ms_p99"),
                "tick_jitter_ms_p99": round(abs(stats.get("period_ms_p99", 0) - 100.0), 2),
                "tick_duration_ms_median": stats.get("duration_ms_median"),
                "ticks_skipped": stats["skipped"],
                "input_age_at_tick_ms_median": round(float(np.median(session.input_delays)) * 1e3, 1),
                "input_age_at_tick_ms_p99": round(float(np.percentile(session.input_delays, 99)) * 1e3, 1),
                "input_to_applied_ms_median": round(float(np.median(latencies)), 1),
                "input_to_applied_ms_p99": round(float(np.percentile(latencies, 99)), 1),
                "frames_received_per_second": round(frames / args.seconds, 1),
                "render_ms_median": round(float(np.median(render)), 1) if render.size else None,
            }
        )
    )


if __name__ == "__main__":
    main()
