"""Only this machine's own pages get in: Host allowlist, Origin, the access token, unframeable pages."""

import asyncio
import base64
import os
import socket

import pytest
import websockets

from lilac.app.access import allowed_hosts, host_name
from lilac.app.serving import public_url
from tests.app_fixtures import Page


def request(port: int, path: str, host: str, extra: tuple[str, ...] = ()) -> tuple[int, str]:
    """One raw HTTP request with exactly these headers; the status and the whole response."""
    closing = () if any(h.startswith("Connection:") for h in extra) else ("Connection: close",)
    lines = [f"GET {path} HTTP/1.1", f"Host: {host}", *closing, *extra, "", ""]
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall("\r\n".join(lines).encode())
        chunks = []
        while chunk := sock.recv(65536):
            chunks.append(chunk)
            if b"\r\n\r\n" in b"".join(chunks) and path.startswith("/ws"):
                break  # an accepted WebSocket stays open
    response = b"".join(chunks).decode("latin-1")
    return int(response.split()[1]), response


def upgrade(origin: str | None) -> tuple[str, ...]:
    key = base64.b64encode(os.urandom(16)).decode()
    headers = ("Upgrade: websocket", "Connection: Upgrade", f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13")
    return headers + ((f"Origin: {origin}",) if origin else ())


def test_rebinding_forged_hosts_missing_origins_and_tokens_are_refused(app_server):
    port, token = app_server["port"], app_server["token"]
    here, evil = f"127.0.0.1:{port}", f"evil.example:{port}"
    for path in (f"/?token={token}", f"/api/state?token={token}", f"/api/scene?token={token}", "/static/js/main.js"):
        assert request(port, path, here)[0] == 200
        status, body = request(port, path, evil)  # DNS rebinding: the attacker's name, our address
        assert status == 403 and "unknown host" in body
    assert request(port, f"/?token={token}", f"localhost:{port}")[0] == 200
    for path in ("/", "/api/state", "/api/scene", "/?token=wrong", f"/api/state?token={token[:-1]}"):
        status, body = request(port, path, here)
        assert status == 403 and "access token" in body
    # The socket: our Origin and token only. A rebound page sends its own name in Host and Origin.
    assert request(port, f"/ws?token={token}", here, upgrade(f"http://{here}"))[0] == 101
    assert request(port, f"/ws?token={token}", evil, upgrade(f"http://{evil}"))[0] == 403
    assert request(port, f"/ws?token={token}", here, upgrade(None))[0] == 403
    assert request(port, f"/ws?token={token}", here, upgrade(f"http://127.0.0.1:{port + 1}"))[0] == 403
    assert request(port, "/ws", here, upgrade(f"http://{here}"))[0] == 403


def test_pages_cannot_be_framed_and_api_docs_are_off(app_server):
    port, token = app_server["port"], app_server["token"]
    status, response = request(port, f"/?token={token}", f"127.0.0.1:{port}")
    headers = response.lower()
    assert status == 200 and "x-frame-options: deny" in headers and "frame-ancestors 'none'" in headers
    assert "referrer-policy: no-referrer" in headers
    for path in ("/docs", "/redoc", "/openapi.json"):
        assert request(port, path, f"127.0.0.1:{port}")[0] == 404


def test_a_socket_without_the_token_is_refused(app_server):
    async def scenario():
        with pytest.raises(websockets.exceptions.InvalidStatus, match="403"):
            async with websockets.connect(app_server["ws"].split("?")[0], origin=app_server["origin"]):
                pass
        async with Page.open(app_server) as page:
            assert (await page.next("hello"))["type"] == "hello"

    asyncio.run(scenario())


def test_allowed_hosts_and_the_printed_url():
    assert allowed_hosts("127.0.0.1") == {"localhost", "127.0.0.1", "::1"}
    assert "192.168.1.5" in allowed_hosts("192.168.1.5") and "0.0.0.0" not in allowed_hosts("0.0.0.0")
    assert host_name("[::1]:8000") == "::1" and host_name("LOCALHOST:1") == "localhost"
    assert public_url("0.0.0.0", 8000, "abc") == "http://127.0.0.1:8000/?token=abc"
    assert public_url("::1", 9, "t") == "http://[::1]:9/?token=t"
