"""The app under attack and bad luck, on loopback: floods, a stalled page, a stalled event loop,
forged headers, a big record dataset. Each case asserts the guarantee docs/app.md states.

The motion guarantee: no tick commands motion later than the watchdog (0.3 s) after the last
input arrived, and input read late counts from when it may have arrived; ``ARRIVAL_SLACK`` covers
loopback delivery and the clocks' reading order.
"""

import asyncio
import json
import threading
import time
from unittest import mock

import numpy as np
import pyarrow.parquet as pq
import websockets

from tests.app_fixtures import Page

WATCHDOG = 0.3
ARRIVAL_SLACK = 0.05
CONTROL_LOST_WITHIN = 3.0  # stated: 2.1 s (a ping every 0.5 s, answered within 1.5 s); slack for a loaded machine


def exemplar(session, kind: str) -> str:
    return next(e.text for e in session.policy.index.exemplars if e.kind == kind)


def ready(app_server, seed: int = 3):
    """The app's session on a fresh episode, no page connected."""
    app = app_server["app"]
    hub, session = app.state.hub, app.state.session
    deadline = time.time() + 5
    while hub.clients and time.time() < deadline:  # pages of the previous test are still leaving
        time.sleep(0.05)
    assert not hub.clients
    session.reset("open-drawer", seed, "lilac")
    return session


def last_commanded(session, after: float) -> float | None:
    """When the last tick after ``after`` that commanded motion ran (None if none did)."""
    times = [t for t, commanded, _ in list(session.motion_log) if t > after and commanded]
    return max(times) if times else None


def held_after(session, last_input: float) -> bool:
    """Whether the robot is held: no tick later than the watchdog after ``last_input`` commanded
    motion, and ticks have run since."""
    log = [commanded for t, commanded, _ in list(session.motion_log) if t > last_input + WATCHDOG + ARRIVAL_SLACK]
    return bool(log) and not any(log)


async def steer(page: Page, seconds: float, z=(1.0, 0.0), every: float = 0.05) -> float:
    """Send the stick as the page does (every 50 ms) for ``seconds``; when the last one was sent."""
    end, sent = time.monotonic() + seconds, 0.0
    seq = int(time.monotonic() * 1000)
    while time.monotonic() < end:
        seq += 1
        await page.send({"type": "input", "z": list(z), "seq": seq})
        sent = time.monotonic()
        await asyncio.sleep(every)
    return sent


async def flood(page: Page, message, most: int = 20_000) -> tuple[int, float]:
    """Send ``message(i)`` as fast as the socket takes it until the server closes it (or ``most``
    are sent); how many were sent, and when the last one was."""
    sent, last_sent = 0, time.monotonic()
    try:
        while sent < most:
            await page.ws.send(json.dumps(message(sent)))
            sent, last_sent = sent + 1, time.monotonic()
            if sent % 50 == 0:
                await asyncio.sleep(0)  # let the client's reader see the close
    except websockets.exceptions.ConnectionClosed:
        pass
    return sent, last_sent


async def instruct(page: Page, session) -> None:
    await page.next("hello")
    await page.send({"type": "say", "text": exemplar(session, "instruction")})
    assert (await page.next("reply"))["accepted"]


def test_a_controller_flood_is_closed_and_the_robot_holds(app_server):
    session = ready(app_server)

    async def scenario():
        async with Page.open(app_server) as flooder, Page.open(app_server) as watcher:
            await instruct(flooder, session)
            await watcher.next("hello")
            await steer(flooder, 0.5)
            sent, last_sent = await flood(flooder, lambda i: {"type": "input", "z": [1.0, 0.0], "seq": 10**9 + i})
            assert await flooder.closed(5)
            assert flooder.ws.close_code == 1008 and "too many messages" in flooder.ws.close_reason
            assert sent < 20_000, "the flood was never cut off"
            assert (await watcher.next("role"))["role"] == "controller"  # the next page takes over
            await asyncio.sleep(WATCHDOG + 0.4)
            assert held_after(session, last_sent)
            await steer(watcher, 0.6)  # the new controller steers
            assert last_commanded(session, last_sent + 0.2) is not None

    asyncio.run(scenario())


def test_bursts_are_coalesced_the_newest_stick_wins(app_server):
    session = ready(app_server)

    async def scenario():
        async with Page.open(app_server) as page:
            await instruct(page, session)
            for i in range(80):  # under the burst allowance, all written at once
                await page.ws.send(json.dumps({"type": "input", "z": [i / 100, 0.0], "seq": 5000 + i}))
            await asyncio.sleep(0.3)
            assert session.snapshot()["z"] == [0.79, 0.0]
            assert not page.ws.close_code

    asyncio.run(scenario())


def test_a_watcher_flood_does_not_delay_the_controller(app_server):
    session = ready(app_server)
    loop = app_server["app"].state.loop

    async def scenario():
        async with Page.open(app_server) as controller, Page.open(app_server) as flooder:
            await instruct(controller, session)
            await flooder.next("hello")
            steering = asyncio.create_task(steer(controller, 1.5))
            await asyncio.sleep(0.3)
            session.input_delays.clear()
            skipped = loop.skipped
            await flood(flooder, lambda i: {"type": "pop"})
            assert await flooder.closed(5) and "too many messages" in flooder.ws.close_reason
            last_sent = await steering
            await asyncio.sleep(WATCHDOG + 0.4)
            assert held_after(session, last_sent)
            assert max(session.input_delays) < WATCHDOG, "the controller's input reached the robot late"
            assert loop.skipped - skipped <= 1

    asyncio.run(scenario())


def test_input_read_late_never_moves_the_robot(app_server):
    """The event loop stalls for a second (as a flood or a starved process would make it): the
    inputs sent meanwhile are read afterwards, all at once, and must count as old as they are."""
    session = ready(app_server)
    events = app_server["app"].state.event_loop

    async def scenario():
        async with Page.open(app_server) as page:
            await instruct(page, session)
            steering = asyncio.create_task(steer(page, 3.5))
            await asyncio.sleep(1.0)
            assert last_commanded(session, time.monotonic() - 0.3) is not None  # it moves
            stalled = time.monotonic()
            events.call_soon_threadsafe(time.sleep, 1.0)
            await asyncio.sleep(2.0)
            stall_over = stalled + 1.0
            during = [t for t, c, _ in list(session.motion_log) if stalled + WATCHDOG + ARRIVAL_SLACK < t and c]
            assert not [t for t in during if t < stall_over + WATCHDOG], "input read after the stall moved the robot"
            await steering
            assert last_commanded(session, stall_over + 1.0) is not None  # fresh input moves it again

    asyncio.run(scenario())


def test_a_stalled_controller_loses_control_and_the_next_page_takes_over(app_server):
    session = ready(app_server)
    hub = app_server["app"].state.hub

    async def scenario():
        async with Page.open(app_server) as stalled, Page.open(app_server) as watcher:
            await instruct(stalled, session)
            await watcher.next("hello")
            await steer(stalled, 1.0)  # it answers pings meanwhile
            stalled._reader.cancel()  # from now on it reads nothing (and so answers no ping)
            stalled_at = time.monotonic()
            sender = asyncio.create_task(steer(stalled, 6.0))  # but keeps sending the stick
            role = await watcher.next("role", timeout=CONTROL_LOST_WITHIN + 2)
            lost_after = time.monotonic() - stalled_at
            assert role["role"] == "controller" and lost_after < CONTROL_LOST_WITHIN, lost_after
            assert len(hub.clients) == 1 and hub.controller is not None
            assert await stalled.closed(3), "the stalled page's socket was left open"
            sender.cancel()
            await asyncio.gather(sender, return_exceptions=True)
            lost_at = stalled_at + lost_after
            await asyncio.sleep(WATCHDOG + 0.3)
            assert held_after(session, lost_at)  # its stick no longer steers
            await steer(watcher, 0.6)
            assert last_commanded(session, lost_at + 0.2) is not None

    asyncio.run(scenario())


def test_record_on_with_a_thousand_episodes_skips_no_tick(app_server):
    from lilac.data.recorder import Recorder

    session = ready(app_server)
    app = app_server["app"]
    root = app.state.record_dir
    (root / "notes.txt").parent.mkdir(parents=True, exist_ok=True)
    (root / "notes.txt").write_text("not a dataset")

    async def refused():
        async with Page.open(app_server) as page:
            await page.next("hello")
            await page.send({"type": "record", "on": True})
            return (await page.next("error"))["message"]

    message = asyncio.run(refused())
    assert "not a lilac dataset" in message and str(root.parent) not in message  # no absolute paths
    (root / "notes.txt").unlink()
    names, robot_type = session.robot.state_names, session.robot.robot_type
    # Built fast: no fsyncs, and the metadata written once at the end rather than after each
    # episode (the same files result); the app's own writes later do both.
    recorder = Recorder.open(root, names, robot_type=robot_type)
    with mock.patch("os.fsync"), mock.patch.object(Recorder, "_write_meta"):
        for i in range(1000):
            recorder.begin_episode("recorded", "open the drawer", i)
            for _ in range(2):
                recorder.add_frame(np.zeros(len(names)), np.zeros(7))
            recorder.end_episode()
    recorder._write_meta()

    reads = []
    real_read = pq.read_table

    def counted(path, *args, **kwargs):
        reads.append(str(path))
        return real_read(path, *args, **kwargs)

    async def scenario():
        async with Page.open(app_server) as page:
            await instruct(page, session)
            steering = asyncio.create_task(steer(page, 2.5))
            await asyncio.sleep(0.5)
            skipped, since = app.state.loop.skipped, time.monotonic()
            with mock.patch.object(pq, "read_table", counted):
                await page.send({"type": "record", "on": True})
                reply = await page.next("reply")
            assert reply["recording"] and reply["dataset"] == root.name
            await steering
            await page.send({"type": "record", "on": False})
            assert (await page.next("reply"))["episode"] == 1000
            assert app.state.loop.skipped == skipped, "turning record on skipped control ticks"
            assert session.motion_log[-1][0] > since + 1.0  # and the loop kept ticking

    asyncio.run(scenario())
    assert all("tasks.parquet" in path for path in reads), reads  # no episode or data file was read


def test_the_stack_limit_and_a_held_gripper_over_the_socket(app_server):
    session = ready(app_server)

    async def scenario():
        async with Page.open(app_server) as page:
            await instruct(page, session)
            with session.lock:
                while len(session.policy.stack) < session.config.max_stack:
                    session.policy.push(exemplar(session, "directional"))
            await page.send({"type": "say", "text": exemplar(session, "directional")})
            reply = await page.next("reply")
            assert not reply["accepted"] and "stack is full" in reply["reason"]
            state = await page.next("state")
            assert len(state["stack"]) == session.config.max_stack
            await page.send({"type": "say", "text": "start over"})
            await page.next("reply")
            opening = session.robot.gripper_opening()
            await page.send({"type": "say", "text": "stop"})
            assert (await page.next("reply"))["act"] == "stop"
            steering = asyncio.create_task(steer(page, 1.0, z=(0.0, 0.0)))
            await page.send({"type": "gripper", "command": "close"})
            await steering
            assert abs(session.robot.gripper_opening() - opening) < 1e-4, "the gripper closed while stopped"

    asyncio.run(scenario())


def test_a_reset_storm_is_cut_off_and_state_keeps_flowing(app_server):
    session = ready(app_server)

    async def scenario():
        async with Page.open(app_server) as page:
            await page.next("hello")
            await page.next("state")
            for seed in range(5):  # within the allowance: every one is served
                await page.send({"type": "reset", "seed": seed})
            states, replies = [], 0
            deadline = time.monotonic() + 10
            while replies < 5 and time.monotonic() < deadline:
                message = await asyncio.wait_for(page.messages.get(), 10)
                states += [message] if message["type"] == "state" else []
                replies += message["type"] == "reply"
            await asyncio.sleep(0.5)
            while not page.messages.empty():
                message = page.messages.get_nowait()
                states += [message] if message["type"] == "state" else []
            assert replies == 5
            seqs = [s["seq"] for s in states]
            assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs) and len(seqs) >= 3
            assert states[-1]["seed"] == 4
            await flood(page, lambda i: {"type": "reset", "seed": i}, 30)
            assert await page.closed(5) and "reset messages" in page.ws.close_reason
        assert session.seed < 30

    asyncio.run(scenario())


def test_the_loop_monitor_sees_a_stall(app_server):
    monitor, events = app_server["app"].state.monitor, app_server["app"].state.event_loop
    done = threading.Event()
    events.call_soon_threadsafe(lambda: (time.sleep(0.4), done.set()))
    done.wait(5)
    time.sleep(0.1)
    assert monitor.recent_lag > 0.3 or monitor.max_unread_wait() > 0.3
