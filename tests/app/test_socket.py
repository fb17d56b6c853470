"""The WebSocket protocol: roles, replies, and a fuzz of malformed messages."""

import asyncio
import contextlib
import json

import pytest
import websockets

from tests.app_fixtures import Page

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
    '{"type": "input", "z": [0, 0, 0, 0, 0, 0, 0]}',  # more numbers than any stick has axes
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
    bytes(600 * 1024),  # binary messages are speech clips: at most 512 KB
]


def test_malformed_messages_close_only_their_connection(app_server):
    async def scenario():
        async with Page.open(app_server, max_size=None) as good:
            hello = await good.next("hello")
            assert hello["role"] == "controller" and "lilac" in hello["conditions"]
            for bad in BAD_MESSAGES:
                async with Page.open(app_server, max_size=None) as page:
                    await page.next("hello")
                    with contextlib.suppress(websockets.exceptions.ConnectionClosed, ConnectionError):
                        await page.send(bad)  # the server may cut an oversized frame off mid-send
                    assert await page.closed(), f"the server kept a connection that sent {str(bad)[:60]!r}"
                state = await good.next("state")  # the other client is still served
                assert state["type"] == "state"
            await good.send({"type": "say", "text": "x" * 10_000})
            reply = await good.next("reply")
            assert reply["accepted"] is False and "keep it under 200" in reply["reason"]

    asyncio.run(scenario())


def test_one_controller_at_a_time_and_handover(app_server):
    async def scenario():
        async with Page.open(app_server) as first:
            assert (await first.next("hello"))["role"] == "controller"
            async with Page.open(app_server) as second:
                assert (await second.next("hello"))["role"] == "watcher"
                await second.send({"type": "pop"})
                assert "watching" in (await second.next("error"))["message"]
                await first.ws.close()
                assert (await second.next("role"))["role"] == "controller"
                await second.send({"type": "reset", "task": "make-coffee"})
                assert "make-coffee" in (await second.next("error"))["message"]
                await second.send({"type": "reset", "task": "insert-book", "seed": 9})
                reply = await second.next("reply")
                assert (reply["task"], reply["seed"]) == ("insert-book", 9)

    asyncio.run(scenario())


def test_pages_from_other_sites_are_refused(app_server):
    async def scenario():
        with pytest.raises(websockets.exceptions.InvalidStatus, match="403"):
            async with Page.open(app_server, origin="http://evil.example"):
                pass
        async with Page.open(app_server) as page:  # the app's own page
            assert (await page.next("hello"))["type"] == "hello"

    asyncio.run(scenario())


@pytest.mark.parametrize("text", ["", "   ", "what's the weather like"])
def test_not_understood_comes_back_with_a_reason(app_server, text):
    async def scenario():
        async with Page.open(app_server) as page:
            await page.next("hello")
            await page.send({"type": "say", "text": text})
            reply = await page.next("reply")
            assert reply["accepted"] is False and reply["reason"]

    asyncio.run(scenario())


def test_a_stick_of_the_other_size_holds_the_robot_and_keeps_the_page(app_server):
    """A page's first inputs may come before its first state says how many axes the condition has
    (six in teleop): they are not taken, and the page stays connected."""
    session = app_server["app"].state.session

    async def scenario():
        async with Page.open(app_server) as page:
            await page.next("hello")
            await page.send({"type": "input", "z": [0.5, 0, 0, 0, 0, 0], "seq": 1})  # six numbers to a 2-axis run
            await page.send({"type": "input", "z": [0.5, 0], "seq": 2})
            await asyncio.sleep(0.3)
            assert not await page.closed(timeout=0.5)
            assert session._stick[2] == 2  # the two-number input was taken

    asyncio.run(scenario())
