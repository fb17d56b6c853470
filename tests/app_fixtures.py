import threading
import time

import pytest


@pytest.fixture(scope="module")
def app_server(tiny_runs, encoder, tmp_path_factory):
    """The real app (LILAC and LILA on the tiny runs) served by uvicorn on a free local port."""
    import uvicorn

    from lilac.app.server import create_app
    from lilac.commands.app import WS_MAX_BYTES
    from lilac.runtime.policy import Policy
    from lilac.runtime.session import Session

    policies = {kind: Policy.load(tiny_runs / kind, encoder=encoder) for kind in ("lilac", "lila")}
    app = create_app(Session(policies), tmp_path_factory.mktemp("recorded") / "data", 480, 360)
    config = uvicorn.Config(app, host="127.0.0.1", port=0, ws_max_size=WS_MAX_BYTES, log_level="warning")
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.time() + 30
    while not server.started and time.time() < deadline:
        time.sleep(0.05)
    port = server.servers[0].sockets[0].getsockname()[1]
    yield {"url": f"http://127.0.0.1:{port}", "ws": f"ws://127.0.0.1:{port}/ws", "app": app}
    server.should_exit = True
    thread.join(10)
