"""Serving limits: a port clash prints no URL, connections are capped, headers have a deadline,
pages are capped, and a flood of identical log lines is counted instead of printed."""

import asyncio
import logging
import os
import socket
import subprocess
import sys
import time

import pytest

from lilac.app.serving import RepeatFilter
from tests.app_fixtures import Page, app_policies, serving


def test_a_port_clash_fails_in_one_line_and_prints_no_url(tiny_runs):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = subprocess.run(
            [sys.executable, "-m", "lilac.cli", "serve", "--run", str(tiny_runs / "lilac"), "--port", str(port)],
            capture_output=True,
            text=True,
            timeout=120,
            env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
        )
    assert proc.returncode == 2, proc.stderr
    assert "http://" not in proc.stdout + proc.stderr
    assert f"port {port} on 127.0.0.1 is in use" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def small_server(tiny_runs, encoder, tmp_path_factory):
    """The app with small limits: 6 connections, 2 pages, 2 s for a request's headers."""
    from lilac.app.server import AppConfig, create_app
    from lilac.runtime.session import Session

    config = AppConfig(width=160, height=120, max_connections=6, max_clients=2, header_seconds=2.0)
    app = create_app(Session(app_policies(tiny_runs, encoder)), tmp_path_factory.mktemp("rec") / "d", config)
    with serving(app) as served:
        yield served


def get(port: int, token: str) -> int:
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall(f"GET /?token={token} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n".encode())
        return int(sock.recv(4096).split()[1])


def test_connections_are_capped_and_half_sent_requests_time_out(small_server):
    port = small_server["port"]
    half = []
    for _ in range(6):
        sock = socket.create_connection(("127.0.0.1", port), timeout=10)
        sock.sendall(b"GET / HTTP/1.1\r\nHo")  # and never the rest
        half.append(sock)
    connections = small_server["server"].server_state.connections
    deadline = time.monotonic() + 5
    while len(connections) < 6 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert get(port, small_server["token"]) == 503  # over the cap: refused at once
    started = time.monotonic()
    for sock in half:
        assert sock.recv(100) == b""  # the server closes each one at its header deadline
        sock.close()
    assert time.monotonic() - started < 6
    assert get(port, small_server["token"]) == 200


def test_pages_are_capped_and_frames_are_not_compressed(small_server):
    async def scenario():
        async with Page.open(small_server) as first, Page.open(small_server) as second:
            await first.next("hello")
            await second.next("hello")
            assert "Sec-WebSocket-Extensions" not in first.ws.response.headers  # deflate offered, declined
            async with Page.open(small_server) as third:
                assert await third.closed()
                assert third.ws.close_code == 1013 and "try again later" in third.ws.close_reason

    asyncio.run(scenario())


def test_repeated_log_lines_are_counted_not_printed(small_server):
    port = small_server["port"]
    logger = logging.getLogger("uvicorn.error")
    seen: list[str] = []
    handler = logging.Handler()
    handler.emit = lambda record: seen.append(record.getMessage())
    logger.addHandler(handler)
    try:
        for _ in range(30):
            with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
                sock.sendall(b"\x16\x03\x01 not http\r\n\r\n")  # a TLS hello or garbage: uvicorn warns each time
                sock.recv(4096)
    finally:
        logger.removeHandler(handler)
    invalid = [m for m in seen if "Invalid HTTP request" in m]
    assert 1 <= len(invalid) <= 3, invalid


def test_the_repeat_filter_says_how_many_it_held_back():
    now = [0.0]
    repeat = RepeatFilter(burst=2, window=10.0, clock=lambda: now[0])
    record = lambda: logging.LogRecord("x", logging.WARNING, "f", 1, "disk %s full", ("sda",), None)  # noqa: E731
    passed = [repeat.filter(record()) for _ in range(50)]
    assert passed.count(True) == 2
    now[0] = 11.0
    later = record()
    assert repeat.filter(later) and later.getMessage() == "disk sda full (and 48 more like it, not shown)"
