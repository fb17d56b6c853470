"""The app end to end in a real headless Chromium (Debian's), driven by Playwright (WebGL on
SwiftShader: ``tests.app_fixtures.FLAGS``)."""

import io
import os
import re
from pathlib import Path

import numpy as np
import pytest

from tests.app_fixtures import CHROMIUM, FLAGS, controlling, serving, type_words, wait_for

ARTIFACTS = Path(os.environ.get("LILAC_ARTIFACTS", "out/test-artifacts"))


def exemplar(session, kind: str, meaning: str | None = None) -> str:
    return next(
        e.text for e in session.policy.index.exemplars if e.kind == kind and (meaning is None or e.meaning == meaning)
    )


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
        wait_for(page, lambda: (page.evaluate("window.lilacView") or {}).get("frames"), timeout=30, what="the 3D view")
        wait_for(page, lambda: controlling(page), timeout=30, what="control")

        state = lambda: page.evaluate("window.lilacState")  # noqa: E731
        type_words(page, exemplar(session, "instruction", "open-drawer"), lambda: state()["instruction"])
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

        type_words(page, exemplar(session, "directional"), lambda: len(state()["stack"]) == 1)
        corrected_axes = np.array(wait_for(page, lambda: state()["axes"], what="axes"))
        change = np.abs(corrected_axes - base_axes).max() / np.abs(base_axes).max()
        assert change > 0.1, f"the correction changed the space by only {change:.1%}"
        page.keyboard.press("Escape")
        wait_for(page, lambda: state()["stack"] == [], what="the pop")
        # Before the watchdog's part: its dropped messages may cost the socket (a pong missed).
        pick_a_condition_then_reset_and_be_refused_with_a_reason(page, session)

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


def pick_a_condition_then_reset_and_be_refused_with_a_reason(page, session) -> None:
    """The selectors show what is in force; a pick waits, marked, for Reset. Words LILA cannot take
    are "Refused" with the reason, never "Not understood"; words not understood are."""
    state = lambda: page.evaluate("window.lilacState")  # noqa: E731
    page.select_option("#condition", "lila")
    assert "applies on Reset" in page.text_content("#pending")
    seq = state()["seq"]
    wait_for(page, lambda: state()["seq"] > seq + 3, what="a few states")
    assert page.input_value("#condition") == "lila" and state()["condition"] == "lilac"
    assert "pending" in page.get_attribute("#condition", "class")
    page.click("#reset")
    wait_for(page, lambda: state()["condition"] == "lila", 30, what="the reset to lila")  # a reset takes seconds
    wait_for(page, lambda: not page.text_content("#pending"), what="the pick applied")
    assert "pending" not in (page.get_attribute("#condition", "class") or "")

    type_words(page, exemplar(session, "instruction", "open-drawer"), lambda: state()["instruction"])
    page.fill("#utterance", exemplar(session, "directional"))
    page.press("#utterance", "Enter")
    refused = wait_for(page, lambda: (t := page.text_content("#reply")).startswith("Refused") and t, what="a refusal")
    assert "takes no corrections" in refused and "not understood" not in refused.lower(), refused
    page.fill("#utterance", "zorble quantic fnord")
    page.press("#utterance", "Enter")
    unknown = wait_for(
        page, lambda: (t := page.text_content("#reply")).startswith("Not understood") and t, what="no match"
    )
    assert unknown.lower().count("not understood") == 1, unknown

    session.reset("open-drawer", 5, "lilac")  # what is in force changes elsewhere: the selector follows
    wait_for(page, lambda: page.input_value("#condition") == "lilac", what="the selector to follow the server")


def canvas_shot(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.locator("#scene-canvas").screenshot())).convert("RGB")).astype(int)


def fits_the_screen(page) -> None:
    """No scrolling; the view takes most of the screen; the text box, reset and stick are on it."""
    width, height = page.viewport_size["width"], page.viewport_size["height"]
    scroll = page.evaluate("[document.documentElement.scrollWidth, document.documentElement.scrollHeight]")
    assert scroll[0] <= width and scroll[1] <= height, f"the page scrolls at {width}x{height}: {scroll}"
    view = page.locator("#scene-canvas").bounding_box()
    assert view["width"] >= 0.6 * width and view["height"] >= 0.8 * height, view
    for control in ("#utterance", "#reset", "#stick", "#pop"):
        box = page.locator(control).bounding_box()
        assert box and box["y"] + box["height"] <= height and box["x"] + box["width"] <= width, control


def arrows_follow(view: dict, state: dict, tolerance: float = 0.004) -> bool:
    """Each axis's straight arrow ends where a full push held for the arrows' seconds takes the hand."""
    if not state["axes"] or len(view.get("arrows") or []) != len(state["axes"]):
        return False
    hand = np.array(view["hand"])
    for arrow, axis in zip(view["arrows"], state["axes"], strict=True):
        move = np.array(axis[:3]) * arrow["seconds"]  # state["axes"] is one second of a full push
        if np.linalg.norm(move) < 0.002:
            continue
        if arrow["tip"] is None or np.linalg.norm(np.array(arrow["tip"]) - (hand + move)) > tolerance:
            return False
        turn = np.linalg.norm(axis[3:]) * arrow["seconds"]
        if turn >= 0.03 and (arrow["curved"] is None or abs(arrow["curved"]["angle"] - turn) > 1e-3):
            return False
    return True


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_the_3d_view_draws_the_desk_arrows_presets_and_inset_in_chromium(app_server):
    from playwright.sync_api import sync_playwright

    from lilac.app.scene import VIEWS
    from lilac.language.viewpoint import yaw_of_view

    session = app_server["app"].state.session
    session.reset("open-drawer", 3, "lilac")
    yaw_of = {name: yaw_of_view(v.position, v.target) for name, v in VIEWS.items()}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        page = browser.new_page(viewport={"width": 1366, "height": 768})
        errors = []  # a script error anywhere on the page fails the test
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.on("console", lambda message: errors.append(message.text) if message.type == "error" else None)
        page.goto(app_server["url"])
        view = lambda: page.evaluate("window.lilacView") or {}  # noqa: E731
        state = lambda: page.evaluate("window.lilacState")  # noqa: E731
        wait_for(page, lambda: view().get("frames", 0) > 0 and view().get("poseTime"), 30, "the first 3D frame")
        wait_for(page, lambda: controlling(page), 30, "control")
        assert "SwiftShader" in view()["renderer"] and not view().get("fallback")
        fits_the_screen(page)

        # The default view is the operator's, and the server reads "left" from it.
        assert view()["preset"] == "operator"
        assert np.allclose(view()["camera"]["position"], VIEWS["operator"].position, atol=1e-3)
        wait_for(page, lambda: abs(state()["view_yaw"] - yaw_of["operator"]) < 1.0, what="the operator's yaw")
        still = canvas_shot(page)
        assert still.std() > 15 and len(np.unique(still.reshape(-1, 3), axis=0)) > 200, "the canvas is empty"
        assert "gripper open" in page.text_content("#gripper-state")
        assert page.locator("#subtasks span").count() == len(state()["subtasks"]) > 0

        # An instruction: arrows at the hand, as long as a second of a full push.
        type_words(page, exemplar(session, "instruction", "open-drawer"), lambda: state()["instruction"])
        wait_for(page, lambda: arrows_follow(view(), state()), 30, f"arrows for the instruction ({errors})")
        hand = np.array(view()["hand"])
        assert np.linalg.norm(hand - np.array(state()["ee"])) < 0.01
        axes = np.array(state()["axes"])

        # The hand moves: the picture and the inset follow it.
        before = canvas_shot(page)
        page.click("#scene-canvas")  # focus leaves the text box: keys steer
        key = "ArrowRight" if np.linalg.norm(axes[0, :3]) >= np.linalg.norm(axes[1, :3]) else "ArrowUp"
        page.keyboard.down(key)
        page.wait_for_timeout(1200)
        page.keyboard.up(key)
        wait_for(page, lambda: np.linalg.norm(np.array(view()["hand"]) - np.array(state()["ee"])) < 0.003, 5, "rest")
        drawn = view()  # one frame's report: the hand may still creep within the rest tolerance
        moved = np.array(drawn["hand"])
        assert np.linalg.norm(moved - hand) > 0.01, f"the drawn hand moved {np.linalg.norm(moved - hand):.4f} m"
        assert np.allclose(drawn["inset"]["target"], moved, atol=1e-4)
        after = canvas_shot(page)
        assert (np.abs(after - before).max(axis=2) > 40).sum() > 300, "the picture did not change as the hand moved"
        rect = view()["inset"]["rect"]
        inset = (slice(after.shape[0] - rect["y"] - rect["height"], after.shape[0] - rect["y"]), slice(rect["x"], None))
        assert (np.abs(after[inset] - before[inset]).max(axis=2) > 40).sum() > 300, "the inset did not follow"

        # A correction: the arrows follow the new control space.
        type_words(page, exemplar(session, "directional"), lambda: len(state()["stack"]) == 1)
        wait_for(page, lambda: arrows_follow(view(), state()), 30, "arrows for the corrected space")
        assert np.abs(np.array(state()["axes"]) - axes).max() > 0.1 * np.abs(axes).max()

        # Presets: the camera moves there, and the server reads directions from where it looks.
        for name in ("top", "side", "across"):
            page.click(f"#view-{name}")
            wait_for(page, lambda: view()["preset"] == name, what=f"the {name} preset")  # noqa: B023
            assert np.allclose(view()["camera"]["position"], VIEWS[name].position, atol=1e-3)
            wait_for(page, lambda: abs(state()["view_yaw"] - yaw_of[name]) < 1.0, what=f"{name}'s yaw")  # noqa: B023
            assert "active" in page.get_attribute(f"#view-{name}", "class")
        page.click("#view-hand")
        wait_for(page, lambda: view()["preset"] == "hand", what="the hand preset")
        assert np.allclose(view()["camera"]["target"], view()["hand"], atol=1e-3)

        # Orbit with the mouse: a custom view, whose yaw the server follows.
        page.click("#view-operator")
        box = page.locator("#scene-canvas").bounding_box()
        x, y = box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.5
        page.mouse.move(x, y)
        page.mouse.down()
        page.mouse.move(x + 250, y, steps=10)
        page.mouse.up()
        wait_for(page, lambda: view()["preset"] == "custom", what="a custom view")
        turned = view()["yaw"]
        assert abs((turned - yaw_of["operator"] + 180) % 360 - 180) > 20
        wait_for(page, lambda: abs((state()["view_yaw"] - turned + 180) % 360 - 180) < 1.5, what="the server's yaw")

        page.set_viewport_size({"width": 1920, "height": 1080})
        page.wait_for_timeout(300)
        fits_the_screen(page)
        assert page.input_value("#task") == state()["task"]  # kept through any reconnect
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "view-1920.png"))
        browser.close()
    assert not errors, errors


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_a_three_axis_space_steers_its_third_axis_on_r_and_f(tiny_dataset, encoder, tmp_path):
    """A run trained with ``--latent-dim 3``: the page says what R and F do, and holding R, after
    typing the instruction and pressing Enter, moves the hand the way the third arrow shows."""
    from playwright.sync_api import sync_playwright

    from lilac.app.server import AppConfig, create_app
    from lilac.runtime.policy import Policy
    from lilac.runtime.session import Session
    from lilac.training.train import TrainConfig, train

    train(
        tiny_dataset,
        tmp_path / "lilac",
        TrainConfig(model="lilac", latent_dim=3, epochs=20, val_episodes=3),
        encoder=encoder,
        progress=False,
    )
    session = Session({"lilac": Policy.load(tmp_path / "lilac", encoder=encoder)})
    session.reset("open-drawer", 5, "lilac")
    app = create_app(session, tmp_path / "recorded", AppConfig(width=480, height=360))
    with serving(app) as served, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        page = browser.new_page(viewport={"width": 1366, "height": 768})
        page.goto(served["url"])
        wait_for(page, lambda: controlling(page), timeout=30, what="control")
        state = lambda: page.evaluate("window.lilacState")  # noqa: E731
        type_words(page, exemplar(session, "instruction", "open-drawer"), lambda: state()["instruction"])
        axes = np.array(wait_for(page, lambda: state()["axes"], what="axes"))
        assert axes.shape == (3, 6) and session.stick_axes == 3
        legend = wait_for(page, lambda: "R key" in page.text_content("#legend") and page.text_content("#legend"))
        assert "F key" in legend and "\u2191 or R takes the hand" in legend, legend

        before = np.array(state()["ee"])
        page.keyboard.down("r")  # the focus left the box with Enter: the keys steer
        wait_for(page, lambda: session.snapshot()["z"][2] > 0.9, what="R on the third axis")
        pushed = session.snapshot()
        page.wait_for_timeout(1200)
        page.keyboard.up("r")
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "three-axes.png"))
        moved = np.array(state()["ee"]) - before
        promised = np.array(pushed["axes"][2][:3])  # m/s of the third axis at a full push
        assert pushed["z"][:2] == [0.0, 0.0]
        assert float(moved @ promised) > 0.3 * 1.2 * float(promised @ promised) > 0, (moved, promised)
        browser.close()
