"""The app end to end in a real headless Chromium (Debian's), driven by Playwright."""

import os
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
ARTIFACTS = Path(os.environ.get("LILAC_ARTIFACTS", "out/test-artifacts"))


def exemplar(session, kind: str, meaning: str | None = None) -> str:
    return next(
        e.text for e in session.policy.index.exemplars if e.kind == kind and (meaning is None or e.meaning == meaning)
    )


def wait_for(page, predicate, timeout: float = 10.0, what: str = "condition"):
    """Poll ``predicate`` while Playwright keeps serving the page (its callbacks run only inside its calls)."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        value = predicate()
        if value:
            return value
        page.wait_for_timeout(50)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_type_steer_correct_pop_and_watchdog_in_chromium(app_server):
    from playwright.sync_api import sync_playwright

    session = app_server["app"].state.session
    session.reset("open-drawer", 5, "lilac")
    forward = {"on": True}  # False: the page's messages are dropped on the way, as on a stalled network

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        page = browser.new_page(viewport={"width": 1280, "height": 900})

        def route(ws):
            server = ws.connect_to_server()
            ws.on_message(lambda message: server.send(message) if forward["on"] else None)
            server.on_message(lambda message: ws.send(message))

        page.route_web_socket(re.compile(r"/ws(\?|$)"), route)
        page.goto(app_server["url"])
        # Polled from here: the page's CSP forbids the eval that wait_for_function would inject.
        role = "document.getElementById('role').textContent"
        wait_for(page, lambda: "control" in page.evaluate(role), timeout=30, what="control")
        wait_for(page, lambda: (page.evaluate("window.lilacView") or {}).get("ready"), timeout=30, what="the 3D view")

        state = lambda: page.evaluate("window.lilacState")  # noqa: E731
        page.fill("#utterance", exemplar(session, "instruction", "open-drawer"))
        page.press("#utterance", "Enter")
        wait_for(page, lambda: state()["instruction"], what="the instruction")
        base_axes = np.array(state()["axes"])
        assert base_axes.shape == (2, 6)

        # Hold the key of the stick axis that translates most; the arrows promise its speed.
        speeds = np.linalg.norm(base_axes[:, :3], axis=1)  # m/s at full deflection
        key = "ArrowRight" if speeds[0] >= speeds[1] else "ArrowUp"
        page.click("#view")  # focus leaves the text box: keys steer
        before = np.array(state()["ee"])
        page.keyboard.down(key)
        page.wait_for_timeout(1500)
        page.keyboard.up(key)
        moved = np.linalg.norm(np.array(state()["ee"]) - before)
        assert moved > 0.3 * 1.5 * speeds.max() > 0.002, f"holding {key} moved the hand {moved:.4f} m"

        page.fill("#utterance", exemplar(session, "directional"))
        page.press("#utterance", "Enter")
        wait_for(page, lambda: len(state()["stack"]) == 1, what="the correction on the stack")
        corrected_axes = np.array(wait_for(page, lambda: state()["axes"], what="axes"))
        change = np.abs(corrected_axes - base_axes).max() / np.abs(base_axes).max()
        assert change > 0.1, f"the correction changed the space by only {change:.1%}"
        page.keyboard.press("Escape")
        wait_for(page, lambda: state()["stack"] == [], what="the pop")

        page.click("#view")
        page.keyboard.down("ArrowUp")
        page.wait_for_timeout(600)
        assert not session.snapshot()["watchdog"]
        forward["on"] = False  # input stops arriving while the key is still held
        page.wait_for_timeout(600)
        held = session.snapshot()
        page.wait_for_timeout(500)
        later = session.snapshot()
        page.keyboard.up("ArrowUp")
        assert held["watchdog"] and later["watchdog"]
        assert np.linalg.norm(np.array(later["ee"]) - np.array(held["ee"])) < 0.002, "the robot kept moving"
        forward["on"] = True
        wait_for(page, lambda: not session.snapshot()["watchdog"], what="input to resume")

        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "app.png"), full_page=True)
        browser.close()
    assert (ARTIFACTS / "app.png").stat().st_size > 10_000
