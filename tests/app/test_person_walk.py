"""A person at the page, in a real headless Chromium at 1366x768, keyboard only: "/" or Enter to
type, Enter to send, then the arrow keys held straight away (no click between the words and the
keys), the presets by their keys (1-5). Every key press is Playwright's keyboard; the page's
state is only read."""

import os
from pathlib import Path

import numpy as np
import pytest

from lilac.language.viewpoint import direction, rotation
from lilac.world.tasks import TASKS
from tests.app_fixtures import CHROMIUM, FLAGS, controlling, serving, wait_for

ARTIFACTS = Path(os.environ.get("LILAC_ARTIFACTS", "out/test-artifacts"))
PRESETS = {"operator": "1", "side": "2", "top": "3", "across": "4", "hand": "5"}
# Four directional words, and the key that names each in the person's frame.
WORDS = {
    "left": ("a bit to the left", "ArrowLeft"),
    "right": ("a bit to the right", "ArrowRight"),
    "up": ("move up", "ArrowUp"),
    "down": ("move down", "ArrowDown"),
}
MOSTLY = 0.7  # the hand's motion, in the person's frame, within 45 degrees of the word's direction
MIN_ARROW_PX = 90  # arrows.js: the longest arrow on the screen
SEEN = 0.9  # share of the hand's and of the task object's pixels a view must show


@pytest.fixture(scope="module")
def person_app(person_run, encoder, tmp_path_factory):
    """The app on a LILAC run trained with every correction ten times."""
    from lilac.app.server import AppConfig, create_app
    from lilac.runtime.policy import Policy
    from lilac.runtime.session import Session

    session = Session({"lilac": Policy.load(person_run, encoder=encoder)})
    app = create_app(session, tmp_path_factory.mktemp("recorded") / "data", AppConfig(width=480, height=360))
    with serving(app) as served:
        yield served


@pytest.fixture()
def page(person_app):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        page = browser.new_page(viewport={"width": 1366, "height": 768})
        page.errors = []
        page.on("pageerror", lambda error: page.errors.append(str(error)))
        page.goto(person_app["url"])
        wait_for(page, lambda: (page.evaluate("window.lilacView") or {}).get("frames"), 30, "the 3D view")
        wait_for(page, lambda: controlling(page), 30, "control")
        yield page
        browser.close()


def state(page) -> dict:
    return page.evaluate("window.lilacState")


def view(page) -> dict:
    return page.evaluate("window.lilacView") or {}


def typing(page) -> bool:
    return page.evaluate("document.activeElement === document.getElementById('utterance')")


def say(page, text: str, until, what: str = "the reply"):
    """As a person types: Enter (or "/") into the box, the words, Enter. The page may lose its
    socket while a software renderer holds its script up; words sent meanwhile are typed again."""
    for _ in range(3):
        wait_for(page, lambda: controlling(page), 30, "control")
        if not typing(page):
            page.keyboard.press("Enter")
        assert typing(page), "Enter did not put the cursor back in the box"
        page.keyboard.type(text)
        page.keyboard.press("Enter")
        assert not typing(page), "the box kept the keys after Enter"
        try:
            return wait_for(page, until, 10, what)
        except AssertionError:
            if controlling(page) and "not sent" not in (page.text_content("#reply") or ""):
                raise
    raise AssertionError(f"{what}: the page kept losing its connection")


def use_preset(page, name: str) -> float:
    """The preset by its key; the yaw the server then reads directions in."""
    page.keyboard.press(PRESETS[name])
    wait_for(page, lambda: view(page).get("preset") == name, what=f"the {name} preset")
    agrees = lambda: abs((state(page)["view_yaw"] - view(page)["yaw"] + 180) % 360 - 180) < 1.0  # noqa: E731
    wait_for(page, agrees, what=f"{name}'s yaw at the server")
    return state(page)["view_yaw"]


def tab_to(page, selector: str, what: str) -> None:
    """Tab, as a person does, until the element ``selector`` names has the focus."""
    for _ in range(60):
        if page.evaluate("s => !!document.activeElement && document.activeElement.matches(s)", selector):
            return
        page.keyboard.press("Tab")
    raise AssertionError(f"Tab never reached {what}")


def press_space_for_the_gripper(page, session, what: str) -> None:
    """Space, and again if the log says the press was dropped (a stall past the watchdog, as on a
    loaded machine), as a person reading the log would; the gripper must close within three."""
    for _ in range(3):
        dropped = page.text_content("#log").count("press again")
        page.keyboard.press(" ")
        wait_for(
            page,
            lambda dropped=dropped: (
                session.robot.gripper_closed or page.text_content("#log").count("press again") > dropped
            ),
            10,
            f"{what}, or word that the press was dropped",
        )
        if session.robot.gripper_closed:
            return
    raise AssertionError(f"three presses dropped: {what}")


def hold(page, key: str, ms: int = 1000) -> np.ndarray:
    """How far the hand moved while ``key`` was held (robot frame, once it has settled)."""
    before = np.array(state(page)["ee"])
    page.keyboard.down(key)
    page.wait_for_timeout(ms)
    page.keyboard.up(key)
    page.wait_for_timeout(600)
    return np.array(state(page)["ee"]) - before


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_enter_on_a_summary_opens_it_and_elsewhere_goes_back_to_the_box(person_app, page):
    """A person tabs to "Control space in numbers" and presses Enter: the details open, the cursor
    stays there, and they say what to do while no instruction is in force (this test runs first,
    on the fresh session) and show the stick's axes once one is; Enter again closes them. From the
    view, Enter puts the cursor in the box."""
    tab_to(page, "#numbers > summary", "the numbers' summary")
    page.keyboard.press("Enter")
    wait_for(page, lambda: page.evaluate("document.getElementById('numbers').open"), what="the details open")
    assert not typing(page)
    if "type an instruction" in page.text_content("#stack"):  # the table fills in with the next state
        wait_for(page, lambda: page.text_content("#axes"), what="the numbers")
        assert page.text_content("#axes") == "no control space yet: type an instruction"
    page.keyboard.press("Enter")
    wait_for(page, lambda: not page.evaluate("document.getElementById('numbers').open"), what="the details shut")
    page.keyboard.press("/")  # into the box, Enter on it empty leaves it; Enter again comes back
    page.keyboard.press("Enter")
    assert not typing(page)
    page.keyboard.press("Enter")
    assert typing(page) and not page.errors, page.errors
    say(page, "open the drawer", lambda: state(page)["instruction"], "the instruction")
    tab_to(page, "#numbers > summary", "the numbers' summary")
    page.keyboard.press("Enter")
    rows = lambda: page.locator("#axes tr").all_text_contents()  # noqa: E731
    wait_for(page, lambda: len(rows()) == 2 and "type an instruction" not in "".join(rows()), what="the axes")


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_the_key_that_names_a_direction_moves_the_hand_that_way_in_every_preset(person_app, page):
    session = person_app["app"].state.session
    session.reset("open-drawer", 0, "lilac")
    page.keyboard.press("/")  # "/" comes to the box as Enter does (say() uses Enter)
    assert typing(page)
    page.keyboard.press("Escape")  # and Escape leaves it (popping nothing)
    assert not typing(page)
    say(page, "open the drawer", lambda: state(page)["instruction"], "the instruction")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    for name in ("operator", "side", "top"):
        yaw = use_preset(page, name)
        for word, (text, key) in WORDS.items():
            say(page, text, lambda: state(page)["stack"] == [text] and state(page)["axes"], f"'{text}' in force")  # noqa: B023
            moved = hold(page, key)
            seen = rotation(yaw)[:3, :3].T @ moved  # in the person's frame
            fit = float(seen @ direction(word, 0.0)[:3] / np.linalg.norm(seen))
            assert np.linalg.norm(moved) > 0.03 and fit > MOSTLY, (name, word, key, moved.round(3), round(fit, 2))
            if word == "left":
                legend = page.text_content("#legend")
                assert "left arrow: to your left" in legend and "right arrow →: to your right" in legend, legend
                assert max(a["pixels"] for a in view(page)["arrows"]) >= MIN_ARROW_PX - 1
                page.screenshot(path=str(ARTIFACTS / f"person-{name}.png"))
            page.keyboard.press("Escape")  # pops: the instruction's space again
            wait_for(page, lambda: state(page)["stack"] == [], what="the pop")
    assert not page.errors, page.errors


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_words_mid_task_and_what_the_page_answers(person_app, page):
    session = person_app["app"].state.session
    session.reset("open-drawer", 1, "lilac")
    reply = lambda: page.text_content("#reply")  # noqa: E731
    say(page, "open the drawer", lambda: state(page)["instruction"])
    say(page, "a bit to the left", lambda: len(state(page)["stack"]) == 1)
    hold(page, "ArrowLeft", 400)  # the task is under way
    say(page, "pull the drawer open", lambda: len(state(page)["stack"]) == 2)
    assert "on with the task" in reply() and "towards finishing it" in reply(), reply()
    say(page, "asdkj qwe zzkx", lambda: reply().startswith("Not understood"))
    assert "don't see" not in reply() and len(state(page)["stack"]) == 2
    say(page, "now water the plant", lambda: state(page)["task"] == "water-plant")
    assert reply().startswith("new task: water-plant") and "2 corrections cleared" in reply(), reply()
    # Enter again and again on an empty box: in and out of the box, nothing sent, nothing said.
    shown, log = reply(), state(page)["messages"]
    for _ in range(12):
        page.keyboard.press("Enter")
    page.wait_for_timeout(500)
    assert reply() == shown and state(page)["messages"] == log and state(page)["stack"] == []
    # From the empty box, the arrows steer (there is no text to move through).
    if not typing(page):
        page.keyboard.press("/")
    assert np.linalg.norm(hold(page, "ArrowUp", 600)) > 0.01
    scroll = page.evaluate("(l => [l.scrollTop, l.clientHeight, l.scrollHeight])(document.getElementById('log'))")
    assert scroll[0] + scroll[1] >= scroll[2] - 2, f"the log does not show its newest line: {scroll}"
    assert not page.errors, page.errors


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_space_works_the_control_tab_reached_and_the_gripper_elsewhere(person_app, page):
    """A person tabs to Record and presses Space: it ticks (the gripper stays as it was); Space
    with the focus on no control toggles the gripper."""
    session = person_app["app"].state.session
    session.reset("open-drawer", 1, "lilac")
    opening = state(page)["gripper_opening"]
    tab_to(page, "#record", "the Record checkbox")
    wait_for(page, lambda: controlling(page), 30, "control")  # a press while the socket is down is not sent
    page.keyboard.press(" ")
    wait_for(page, lambda: state(page)["recording"], 30, "record mode from Space on the checkbox")
    page.wait_for_timeout(600)
    assert not session.robot.gripper_closed and abs(state(page)["gripper_opening"] - opening) < 0.005
    wait_for(page, lambda: controlling(page), 30, "control")
    page.keyboard.press(" ")  # Space again on the checkbox: record mode off
    wait_for(page, lambda: not state(page)["recording"], 30, "record mode off from Space")
    page.keyboard.press("/")  # into the box, and Enter on it empty leaves it: the focus is on no control
    page.keyboard.press("Enter")
    press_space_for_the_gripper(page, session, "the gripper closed by Space on the view")
    assert not page.errors, page.errors


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_a_preset_tabbed_to_and_pressed_gives_the_keys_back_to_the_stick(person_app, page):
    """A person tabs to the Top preset (its key, 3, is written on it) and presses Enter: the view
    changes, and then the arrows steer and Space closes the gripper, not the preset again."""
    session = person_app["app"].state.session
    session.reset("open-drawer", 2, "lilac")
    say(page, "open the drawer", lambda: state(page)["instruction"], "the instruction")
    tab_to(page, "#view-top", "the Top preset")
    assert page.text_content("#view-top").split() == ["3", "Top"]
    page.keyboard.press("Enter")
    wait_for(page, lambda: view(page).get("preset") == "top", what="the top preset from Enter")
    assert np.linalg.norm(hold(page, "ArrowUp", 600)) > 0.01
    press_space_for_the_gripper(page, session, "the gripper closed by Space after the preset")
    assert session.robot.gripper_closed and view(page).get("preset") == "top" and not page.errors, page.errors


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
@pytest.mark.parametrize(
    "seeds", [pytest.param((0,), id="seed0"), pytest.param((1, 2, 3), id="more", marks=pytest.mark.slow)]
)
def test_every_preset_shows_the_hand_and_the_task_object(person_app, page, seeds):
    """Occlusion from the page's own picking pass, per preset and task, at each task's start."""
    session = person_app["app"].state.session
    shares = {}
    for seed in seeds:
        for task in TASKS:
            session.reset(task, seed, "lilac")
            wait_for(page, lambda: (state(page)["task_object"] or {}).get("body") and state(page)["task"] == task)  # noqa: B023
            for name in PRESETS:
                use_preset(page, name)
                page.wait_for_timeout(400)  # the fading is judged at most every 200 ms
                seen = page.evaluate("window.lilacView.visibility()")
                bare = page.evaluate("window.lilacView.visibility({fade: false})")
                shares[seed, task, name] = (seen["hand"], seen["object"], bare["hand"], bare["object"])
                if seed == seeds[0] and task == "water-plant":
                    page.screenshot(path=str(ARTIFACTS / f"seen-{name}.png"))
    print({k: tuple(round(v, 2) for v in s) for k, s in shares.items()})  # the numbers docs/results quotes
    hidden = {k: s[:2] for k, s in shares.items() if min(s[:2]) < SEEN}
    assert not hidden, hidden
    assert not page.errors, page.errors


@pytest.mark.slow  # the drawer drawn open by a hand at 10 Hz: half a minute of robot time
@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_the_page_says_the_task_is_complete(encoder, tmp_path):
    """One client steers (teleop, the scripted expert's motions, over the socket as a page does);
    a Chromium page watching must say, in words, that the task is complete."""
    import asyncio
    import threading

    from playwright.sync_api import sync_playwright

    from lilac.app.server import AppConfig, create_app
    from lilac.language.gating import OfflineLabeler
    from lilac.runtime.session import Session
    from lilac.runtime.teleop import TeleopPolicy
    from lilac.world.experts import ExpertConfig, make_expert
    from tests.app_fixtures import Page

    teleop = TeleopPolicy(OfflineLabeler(encoder))
    session = Session({"teleop": teleop})
    session.reset("open-drawer", 2, "teleop")
    app = create_app(session, tmp_path / "data", AppConfig(width=480, height=360))
    done = threading.Event()

    async def steer(served):
        expert = make_expert("open-drawer", 2, ExpertConfig(noise=0.0))
        async with Page.open(served) as hand:
            await hand.next("hello")
            await hand.send({"type": "say", "text": "open the drawer"})
            for seq in range(1, 1500):
                with session.lock:
                    action = expert.act(session.robot.sim)
                    complete = session.snapshot()["complete"]
                if complete:
                    break
                if action[6]:
                    await hand.send({"type": "gripper", "command": "close" if action[6] > 0 else "open"})
                z = np.clip(action[:6] / teleop.action_scale, -1.0, 1.0)
                await hand.send({"type": "input", "z": [float(v) for v in z], "seq": seq})
                await asyncio.sleep(0.1)  # one input a tick: the expert decides from each new state
            done.wait(60)  # hold control until the watching page has looked

    with serving(app) as served:
        driver = threading.Thread(target=asyncio.run, args=(steer(served),), daemon=True)
        driver.start()
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
            page = browser.new_page(viewport={"width": 1366, "height": 768})
            page.goto(served["url"])
            banner = wait_for(page, lambda: page.text_content("#announce"), 120, "the task complete banner")
            log = page.text_content("#log")
            page.screenshot(path=str(ARTIFACTS / "person-complete.png"))
            browser.close()
        done.set()
        driver.join(10)
    assert banner == "Task complete: open-drawer" and "task complete: open-drawer" in log
