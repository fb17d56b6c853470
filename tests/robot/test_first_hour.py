"""A lab's first hour on a Franka, against franky-sim, as one path: check the robot (its safety
settings), register the desk in a terminal, record four teleop episodes (two instructions,
twice each) through the page's socket (with a synthetic and a video-file camera), validate them
against the site, train on them with the defaults, serve the run and move along its learned
axes; and the robot with another end effector refused."""

import asyncio
import json
import subprocess
import sys
import time

import numpy as np
import pytest

from lilac.data.dataset import load
from lilac.data.video import encode, read_frames
from lilac.robot.cameras import CameraSpec, pattern, pattern_number
from tests.app_fixtures import Page, serving
from tests.robot_fixtures import FrankySim, Terminal, wait_until

ENTER = "\r"
LILAC = [sys.executable, "-m", "lilac.cli"]
FIRST, SECOND = "put the blue marker in the tin", "lift the tin up"


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*LILAC, *args], capture_output=True, text=True, timeout=600)


def register(host: str, site) -> None:
    """Touch the table 2 cm below home, keep the box, confirm each object's words, jog to each."""
    term = Terminal([*LILAC, "robot", "register", "--robot-ip", host, "--no-realtime", "--site", str(site),
                     "--objects", "blue_marker", "metal_tin"])  # fmt: skip
    term.expect("the table:", 60)
    for key in "ff":
        term.expect("(step 1.0 cm)")
        term.type(key)
        term.expect("(step 1.0 cm)")
        time.sleep(1.0)
    term.type(ENTER)
    for _ in range(3):
        term.expect("]: ")
        term.type(ENTER)
    for keys in ("ww", "aa"):  # the marker 2 cm forward; the tin 2 cm to the left of it
        for prompt in ("]: ", "(- for none): ", "(comma-separated, - for none): "):  # the words as offered
            term.expect(prompt)
            term.type(ENTER)
        for key in keys:
            term.expect("(step 1.0 cm)")
            term.type(key)
            time.sleep(1.0)
        term.type(ENTER)
        term.expect(" at [")
    term.expect("2 of 2 objects registered")
    assert term.wait() == 0, term.output


def session_for(host: str, site, record_dir, runs=()):
    from lilac.app.launch import open_session
    from lilac.commands.app import ServeArgs

    args = ServeArgs(run=tuple(runs), robot="franka", robot_ip=host, site=site, realtime=False,
                     record_dir=record_dir, speech=False)  # fmt: skip
    return open_session(args, args.run, teleop=not runs)


async def episode(page: Page, session, words: str, z: list[float], seconds: float) -> None:
    """Reset (the arm homes), say the instruction, steer."""
    await page.send({"type": "reset", "task": None, "seed": None, "condition": None})
    await page.next("reply")
    while not session.robot.ready:
        await asyncio.sleep(0.1)
    await page.send({"type": "say", "text": words})
    reply = await page.next("reply")
    assert reply["accepted"] and reply["act"] == "instruction", reply
    for seq in range(int(seconds / 0.05)):
        await page.send({"type": "input", "z": z, "seq": seq + 1})
        await asyncio.sleep(0.05)


@pytest.mark.slow
def test_a_labs_first_hour(tmp_path):
    from lilac.app.server import AppConfig, create_app

    sim = FrankySim()
    try:
        out = cli("robot", "check", "--robot-ip", sim.host, "--no-realtime", "--json")
        report = json.loads(out.stdout)
        assert report["ok"], out.stdout + out.stderr
        assert len(report["safety"]["collision_torque_nm"]) == 7 and len(report["safety"]["collision_force_n"]) == 6
        assert report["safety"]["joint_speed_rad_s"] == 1.0

        site = tmp_path / "site.json"
        register(sim.host, site)
        clip = tmp_path / "table.mp4"
        clip.write_bytes(encode((pattern(500 + i, 64, 96) for i in range(20)), fps=10).data)
        raw = json.loads(site.read_text())  # the lab names its cameras in the site file
        raw["cameras"] = [
            {"name": "front", "source": "synthetic", "width": 96, "height": 64},
            {"name": "table", "source": "video", "path": clip.name, "width": 96, "height": 64},
        ]
        site.write_text(json.dumps(raw))

        recorded = tmp_path / "recorded"
        session = session_for(sim.host, site, recorded)
        app = create_app(session, recorded, AppConfig(width=160, height=120))
        with serving(app) as served:

            async def record() -> dict:
                async with Page.open(served) as page:
                    hello = await page.next("hello")
                    await page.send({"type": "record", "on": True})
                    assert (await page.next("reply"))["recording"]
                    for _ in range(2):  # two of each: the held-out episode is one of an instruction trained on
                        await episode(page, session, FIRST, [1.0, 0, 0, 0, 0, 0], 3.0)
                        await episode(page, session, SECOND, [0, 0, 1.0, 0, 0, 0], 3.0)
                    await page.send({"type": "record", "on": False})
                    assert (await page.next("reply"))["episode"] == 3
                    state = await page.next("state")
                    while len(state["instructions"]) < 2:  # the states queued before the last commit
                        state = await page.next("state")
                return hello, state

            hello, state = asyncio.run(record())
            assert hello["tasks"] == [] and hello["cameras"] == ["front", "table"]
            assert hello["objects"] == ["blue marker", "tin"]  # the site's words, no desk leftovers
            assert state["task"] is None and state["subtasks"] == {}
            assert [text for text, _ in state["instructions"]] == [FIRST, SECOND]
            import urllib.request

            url = served["url"].replace("/?", "/api/camera?name=front&")
            with urllib.request.urlopen(url, timeout=5) as reply:
                assert reply.headers["content-type"] == "image/jpeg" and reply.read(3) == b"\xff\xd8\xff"

        data = load(recorded)
        assert [row["task"] for row in data.episodes] == [FIRST, SECOND] * 2  # each its own instruction
        assert all(data.events(row) == [] for row in data.episodes)  # neither stored as a correction
        for row in data.episodes:
            numbers = [pattern_number(f) for f in read_frames(data.video_path(row, "front"))]
            assert len(numbers) == row["length"] and numbers == sorted(numbers)
            table = read_frames(data.video_path(row, "table"))
            assert table.shape == (row["length"], 64, 96, 3)
        out = cli("data", "validate", str(recorded), "--site", str(site), "--json")
        report = json.loads(out.stdout)
        assert report["ok"] and report["warnings"] == [], report
        info = json.loads(cli("data", "info", str(recorded), "--json").stdout)
        assert set(info["per_task"]) == {FIRST, SECOND}

        run = tmp_path / "runs" / "lilac"
        out = cli("train", "--model", "lilac", "--data", str(recorded), "--out", str(run), "--json")
        assert out.returncode == 0, out.stderr
        summary = json.loads(out.stdout)
        assert summary["val_episodes"] == 1 and summary["warnings"]

        served_session = session_for(sim.host, site, tmp_path / "more", runs=[run])
        try:
            assert wait_until(lambda: served_session.robot.ready, 30)
            for words in (FIRST, SECOND):  # both, in the site's words
                assert served_session.say(words)["accepted"], words
            # "lift the tin up" was shown as a rise: as a person reading the arrows, push the axis that
            # rises most now, the way it rises now (a key's sign may turn as the hand moves; the
            # registered table is 2 cm under the home pose, so the box's floor stops a descent).
            served_session.say(SECOND)
            start, asked = served_session.robot.tcp_pose()[0], np.zeros(3)
            for _ in range(30):
                axes = np.array(served_session.axes())
                axis = int(np.argmax(np.abs(axes[:, 2])))
                push = [0.0, 0.0]
                push[axis] = float(np.sign(axes[axis, 2]))
                asked += served_session.policy.act(served_session.robot.state(), push)[:3]
                served_session.set_input(push)
                served_session.tick()
                time.sleep(0.1)
            moved = served_session.robot.tcp_pose()[0] - start
            assert np.linalg.norm(moved) > 0.02, (moved, asked, summary)
            assert moved @ asked / (np.linalg.norm(moved) * np.linalg.norm(asked)) > 0.7  # along the learned axis
        finally:
            served_session.close()

        import franky

        arm = franky.Robot(sim.host, realtime_config=franky.RealtimeConfig.Ignore)
        longer = np.eye(4)
        longer[2, 3] = 0.06
        arm.set_ee(longer.flatten(order="F").tolist())
        del arm
        out = cli("robot", "check", "--robot-ip", sim.host, "--no-realtime", "--site", str(site), "--json")
        report = json.loads(out.stdout)
        assert out.returncode == 1 and "end effector is not the site's Franka Hand" in report["error"]
    finally:
        sim.kill()


def focus(page, element: str, back: bool = False) -> None:
    """Tab (or Shift+Tab) until ``element`` has the focus, as a person does with the keyboard."""
    for _ in range(40):
        if page.evaluate("document.activeElement && document.activeElement.id") == element:
            return
        page.keyboard.press("Shift+Tab" if back else "Tab")
    raise AssertionError(f"Tab never reached #{element}")


@pytest.mark.slow
def test_the_page_for_a_real_robot_in_chromium(tmp_path):
    from pathlib import Path

    from playwright.sync_api import sync_playwright

    from lilac.app.server import AppConfig, create_app
    from lilac.robot.site import Site, SiteObject, save_site
    from tests.app_fixtures import CHROMIUM, FLAGS, controlling, wait_for

    if not Path(CHROMIUM).exists():
        pytest.skip("Debian chromium is not installed")
    site = save_site(
        Site(
            (
                SiteObject("blue_marker", (0.55, 0.12, 0.07), "marker", "blue", ("pen",)),
                SiteObject("metal_tin", (0.6, -0.15, 0.08), "tin", None, ("tin can",)),
            ),
            cameras=(CameraSpec("front", "synthetic", width=160, height=120),),
        ),
        tmp_path / "site.json",
    )
    sim = FrankySim()
    try:
        session = session_for(sim.host, site, tmp_path / "recorded")
        app = create_app(session, tmp_path / "recorded", AppConfig(width=160, height=120))
        with serving(app) as served, sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
            page = browser.new_page(viewport={"width": 1366, "height": 768})
            page.goto(served["url"])
            wait_for(page, lambda: controlling(page), 60, "control")
            state = lambda: page.evaluate("window.lilacState")  # noqa: E731
            wait_for(page, lambda: state()["ready"], 40, "the arm at home")
            text = page.inner_text("body")
            assert "On the desk: blue marker, tin" in text
            for leftover in ("clean-trash", "bookshelf", "Seed", "Task"):
                assert leftover not in text, leftover
            assert page.get_attribute("#utterance", "placeholder") == "e.g. pick up the blue marker"
            inset = "document.querySelector('.camera-inset img')?.naturalWidth || 0"
            wait_for(page, lambda: page.evaluate(inset) == 160, 20, "the camera inset")

            focus(page, "utterance")
            page.keyboard.type(FIRST)
            page.keyboard.press("Enter")
            wait_for(page, lambda: state()["instruction"] == FIRST, 15, "the instruction")
            page.keyboard.press("Tab")  # out of the text box: keys steer
            before = np.array(state()["ee"])
            page.keyboard.down("w")
            page.wait_for_timeout(2000)
            page.keyboard.up("w")
            wait_for(page, lambda: np.array(state()["ee"])[0] - before[0] > 0.02, 10, "the hand moving forward")

            focus(page, "reset")
            page.keyboard.press("Enter")
            wait_for(page, lambda: state()["ready"] and state()["instruction_carried"], 40, "home")
            assert "your next instruction replaces it" in page.inner_text("#stack")
            focus(page, "utterance", back=True)
            page.keyboard.type(SECOND)
            page.keyboard.press("Enter")
            wait_for(page, lambda: state()["instruction"] == SECOND and state()["stack"] == [], 15, "a new instruction")
            page.screenshot(path=str(tmp_path / "page.png"))
            browser.close()
    finally:
        sim.kill()
