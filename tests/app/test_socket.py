"""The WebSocket protocol: roles, replies, and a fuzz of malformed messages."""

import asyncio
import json

import pytest
import websockets

BAD_MESSAGES = [
    "not json at all",
    "[1, 2, 3]",
    '{"no": "type"}',
    '{"type": 7}',
    '{"type": "teleport"}',
    '{"type": "input", "z": [NaN, 0]}',
    '{"type": "input", "z": [Infinity, 0]}',
    '{"type": "input", "z": [2.0, 0]}',
    '{"type": "input", "z": ["a", 0]}',
    '{"type": "input", "z": [0.1]}',
    '{"type": "input", "z": [true, 0]}',
    '{"type": "input", "z": [0, 0], "seq": -1}',
    '{"type": "input", "z": [0, 0], "extra": 1}',
    '{"type": "say", "text": 42}',
    '{"type": "gripper", "command": "crush"}',
    '{"type": "reset", "seed": -5}',
    '{"type": "reset", "seed": 1.5}',
    '{"type": "record", "on": "yes"}',
    "[" * 5000 + "]" * 5000,
    json.dumps({"type": "say", "text": "x" * 20_000}),
    "x" * (2 << 20),  # over the server's frame limit
    '{"type": "input", "z": [' + "9" * 400 + ", 0]}",
    '{"type": "' + "\u4e2d" * 60 + '"}',  # a refusal reason longer than a close frame allows, unless trimmed
    '{"type": "say", "text": "\\ud800"}',
    b"\x00\x01binary",
]


async def receive_until(ws, kind: str, timeout: float = 10.0) -> dict:
    async def loop():
        while True:
            message = await ws.recv()
            if isinstance(message, str):
                decoded = json.loads(message)
                if decoded["type"] == kind:
                    return decoded

    return await asyncio.wait_for(loop(), timeout)


async def closed(ws, timeout: float = 10.0) -> bool:
    try:
        await asyncio.wait_for(ws.wait_closed(), timeout)
    except TimeoutError:
        return False
    return True


def test_malformed_messages_close_only_their_connection(app_server):
    async def scenario():
        async with websockets.connect(app_server["ws"], max_size=None) as good:
            hello = await receive_until(good, "hello")
            assert hello["role"] == "controller" and "lilac" in hello["conditions"]
            for bad in BAD_MESSAGES:
                async with websockets.connect(app_server["ws"], max_size=None) as ws:
                    await receive_until(ws, "hello")
                    await ws.send(bad)
                    assert await closed(ws), f"the server kept a connection that sent {str(bad)[:60]!r}"
                state = await receive_until(good, "state")  # the other client is still served
                assert state["type"] == "state"
            await good.send(json.dumps({"type": "say", "text": "x" * 10_000}))
            reply = await receive_until(good, "reply")
            assert reply["accepted"] is False and "keep it under 200" in reply["reason"]

    asyncio.run(scenario())


def test_one_controller_at_a_time_and_handover(app_server):
    async def scenario():
        async with websockets.connect(app_server["ws"]) as first:
            assert (await receive_until(first, "hello"))["role"] == "controller"
            async with websockets.connect(app_server["ws"]) as second:
                assert (await receive_until(second, "hello"))["role"] == "watcher"
                await second.send(json.dumps({"type": "pop"}))
                assert "watching" in (await receive_until(second, "error"))["message"]
                await first.close()
                assert (await receive_until(second, "role"))["role"] == "controller"
                await second.send(json.dumps({"type": "reset", "task": "make-coffee"}))
                assert "make-coffee" in (await receive_until(second, "error"))["message"]
                await second.send(json.dumps({"type": "reset", "task": "insert-book", "seed": 9}))
                reply = await receive_until(second, "reply")
                assert (reply["task"], reply["seed"]) == ("insert-book", 9)

    asyncio.run(scenario())


def test_pages_from_other_sites_are_refused(app_server):
    async def scenario():
        with pytest.raises(websockets.exceptions.InvalidStatus, match="403"):
            async with websockets.connect(app_server["ws"], origin="http://evil.example"):
                pass
        host = app_server["url"].removeprefix("http://")
        async with websockets.connect(app_server["ws"], origin=f"http://{host}") as ws:  # the app's own page
            assert (await receive_until(ws, "hello"))["type"] == "hello"

    asyncio.run(scenario())


@pytest.mark.parametrize("text", ["", "   ", "what's the weather like"])
def test_not_understood_comes_back_with_a_reason(app_server, text):
    async def scenario():
        async with websockets.connect(app_server["ws"]) as ws:
            await receive_until(ws, "hello")
            await ws.send(json.dumps({"type": "say", "text": text}))
            reply = await receive_until(ws, "reply")
            assert reply["accepted"] is False and reply["reason"]

    asyncio.run(scenario())
