"""A participant in a real headless Chromium (Debian's, via Playwright) goes through a short plan on
``lilac human-study serve`` run as its own process, which is killed (SIGKILL) mid-trial and started
again: the server joins the participant again by itself, the page resumes at the same step, and
nothing that was logged is lost."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from lilac.humanstudy.materials import load_survey
from lilac.humanstudy.validate import validate_study
from lilac.runtime.policy import Policy
from tests.app.test_browser import CHROMIUM, FLAGS, exemplar, wait_for
from tests.humanstudy.conftest import new_study

TOKEN = "study-token-for-the-browser-test"
STAFF = "experimenter-token-for-the-browser-test"


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class StudyServer:
    """``lilac human-study serve`` as a child process, on a fixed port and token (a restart keeps the URL)."""

    def __init__(self, root: Path, runs: Path, port: int, log: Path):
        self.command = [sys.executable, "-m", "lilac.cli", "human-study", "serve", "--study", str(root)]
        self.command += ["--run", *(str(runs / k) for k in ("imitation", "lila", "lilac"))]
        self.command += ["--port", str(port), "--token", TOKEN, "--width", "160", "--height", "120"]
        self.command += ["--experimenter-token", STAFF]
        self.url = f"http://127.0.0.1:{port}/?token={TOKEN}"
        self.staff_url = f"http://127.0.0.1:{port}/experimenter?token={STAFF}"
        self.log = log
        self.proc: subprocess.Popen | None = None

    def start(self) -> None:
        out = open(self.log, "ab")  # noqa: SIM115  (the child's, closed with it)
        self.proc = subprocess.Popen(self.command, stdout=out, stderr=subprocess.STDOUT, env=os.environ.copy())
        out.close()
        deadline = time.time() + 300  # a loaded 2-core machine has taken 2 minutes
        while self.url not in self.log.read_text(errors="replace"):
            assert self.proc.poll() is None, f"the server exited: {self.log.read_text()[-2000:]}"
            assert time.time() < deadline, "the server printed no URL in 5 minutes"
            time.sleep(0.2)
        self.log.write_text("")  # the next start waits for its own URL line

    def stop(self, sig: int) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(sig)
            self.proc.wait(30)


def view(page) -> dict:
    return page.evaluate("window.lilacState && window.lilacState.study") or {}


def at(page, step: int, phase: str | None = None, timeout: float = 20.0) -> dict:
    """Wait until the server's state says the participant is at ``step`` (in ``phase``) and the page shows it."""

    def there():
        v = view(page)
        return v.get("step") == step and (phase is None or v.get("phase") == phase) and v

    return wait_for(page, there, timeout=timeout, what=f"step {step} {phase or ''}")


def condition_at(root: Path, step: int) -> str:
    """What the test knows and the page must not: the condition of a step."""
    from lilac.humanstudy.plan import load_plan
    from lilac.humanstudy.protocol import steps_for

    return steps_for(load_plan(root), "P01")[step].condition


def events(root: Path) -> list[dict]:
    lines = (root / "participants" / "P01" / "events.jsonl").read_text().splitlines()
    return [json.loads(line) for line in lines]


@pytest.mark.slow  # two server start-ups (torch, the encoder, the policies): one to two minutes
@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed")
def test_a_participant_in_chromium_through_a_killed_and_restarted_server(tiny_dataset, tiny_runs, encoder, tmp_path):
    from playwright.sync_api import sync_playwright

    root = new_study(tmp_path / "study", tiny_dataset, participants=1)
    said = SimpleNamespace(policy=Policy.load(tiny_runs / "lilac", encoder=encoder))  # what exemplar() reads
    instruction, correction = exemplar(said, "instruction", "open-drawer"), exemplar(said, "directional")
    items = load_survey(root / "materials" / "survey.toml").ids
    server = StudyServer(root, tiny_runs, free_port(), tmp_path / "server.log")
    server.start()
    killed = None  # (step, bytes of the log) when the server was killed
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            staff = browser.new_page(viewport={"width": 1280, "height": 900})
            page.goto(server.url)
            staff.goto(server.staff_url)
            wait_for(staff, lambda: staff.is_visible("#participant"), timeout=30, what="the id form")
            staff.fill("#participant", "Jane Doe")  # a name is refused, and nothing is logged
            staff.press("#participant", "Enter")
            wait_for(staff, lambda: "never a name" in staff.text_content("#join-error"), what="the refusal")
            assert not (root / "participants" / "P01").exists()
            staff.fill("#participant", "P01")
            staff.press("#participant", "Enter")
            wait_for(page, lambda: page.is_visible("#consent-agree"), what="the consent page")
            at(page, 0)
            page.click("#consent-agree")
            wait_for(page, lambda: page.is_visible("#about-items input"), what="the questions about them")
            page.click("#about-items input[value='Man']")
            page.fill("#about-age", "31")
            page.click("#about-items input[value='Never']")
            page.click("#about-submit")
            wait_for(page, lambda: "Welcome" in page.text_content("#page-blocks"), what="the instructions")
            at(page, 2)

            kinds, videos_played = {}, 0  # step -> its kind, as the page went through them
            presets_pressed: set[str] = set()
            while (v := view(page)).get("kind") != "done":
                step, kind = v["step"], v["kind"]
                kinds[step] = kind
                if kind in ("instructions", "description", "video", "break"):
                    wait_for(page, lambda: page.is_visible("#continue"), what=f"{kind}'s Continue")
                    if kind == "video":  # watched to its end, fast
                        wait_for(page, lambda: page.evaluate("document.getElementById('task-video').duration > 0"))
                        page.evaluate("document.getElementById('task-video').playbackRate = 16")
                        wait_for(page, lambda: view(page).get("watched"), 60, "the video's end")
                        videos_played += 1
                    page.click("#continue")
                elif kind in ("practice", "trial"):
                    wait_for(page, lambda: page.is_visible("#start"), what="Start")
                    page.click("#start")
                    at(page, step, "running")
                    wait_for(page, lambda: page.evaluate("document.activeElement.id") == "utterance", what="the box")
                    page.keyboard.type(instruction)  # the episode starts with the cursor in the box
                    page.keyboard.press("Enter")
                    wait_for(page, lambda: page.evaluate("window.lilacState.instruction"), what="the instruction")
                    page.click("#view")  # the keys steer
                    if kind == "practice" and "side" not in presets_pressed:  # Tab to a preset, Enter presses it
                        page.focus("#presets [data-view='side']")
                        page.keyboard.press("Enter")
                        wait_for(page, lambda: page.evaluate("window.lilacView.preset") == "side", what="side")
                        assert page.evaluate("document.activeElement.id") != "utterance"
                        presets_pressed.add("side")
                    page.keyboard.down("ArrowRight")
                    if kind == "trial" and condition_at(root, step) == "lilac":
                        page.fill("#utterance", correction)
                        page.press("#utterance", "Enter")
                        page.click("#view")
                        page.keyboard.down("ArrowUp")
                    if kind == "trial" and killed is None:  # the crash: mid-trial, the robot moving
                        page.wait_for_timeout(500)
                        killed = (step, (root / "participants" / "P01" / "events.jsonl").read_bytes())
                        server.stop(signal.SIGKILL)
                        wait_for(page, lambda: "disconnected" in page.text_content("#connection"), what="disconnect")
                        server.start()
                        resumed = at(page, step, "ready", timeout=30)  # the server joined P01 again by itself
                        assert resumed["participant"] == "P01" and page.is_visible("#start")
                        continue
                    at(page, step, "ended", timeout=30)  # the time limit (2 s) or the task done
                    page.keyboard.up("ArrowRight")
                    page.keyboard.up("ArrowUp")
                    assert page.text_content("#episode-result")
                    page.click("#episode-continue")
                elif kind == "survey":
                    wait_for(page, lambda: page.is_visible("#questionnaire-items input"), what="the survey")
                    page.click("#submit")  # unanswered: refused on the page
                    wait_for(page, lambda: "answer every" in page.text_content("#questionnaire-error"), what="refusal")
                    rating = {"imitation": 2, "lila": 4, "lilac": 6}[condition_at(root, step)]
                    for item in items:  # each answer is sent at once; the server's reply redraws the form
                        radio = f"#questionnaire-items fieldset[data-item='{item}'] input[value='{rating}']"
                        page.click(radio)
                        wait_for(page, lambda r=radio: page.is_checked(r), what=f"{item} answered")
                    page.click("#submit")
                at(page, step + 1)
            assert "Thank you" in page.text_content("#page-blocks")
            browser.close()
    finally:
        server.stop(signal.SIGINT)

    block = ["description", "video", "practice", "trial", "survey"]
    assert list(kinds.values()) == ["instructions", *block, "break", *block, "break", *block]
    log = (root / "participants" / "P01" / "events.jsonl").read_bytes()
    assert killed is not None and log.startswith(killed[1])  # nothing logged before the kill was lost
    records = events(root)
    interrupted = [e for e in records if e["event"] == "episode_end" and e["outcome"] == "interrupted"]
    assert len(interrupted) == 1 and interrupted[0]["step"] == killed[0]
    assert sum(e["event"] == "session_start" and e.get("resumed", False) for e in records) == 1
    assert sum(e["event"] == "video_ended" for e in records) == videos_played == 3
    ends = {
        (e["step"], e["attempt"]): e for e in records if e["event"] == "episode_end" and e["outcome"] != "interrupted"
    }
    said = [e for e in records if e["event"] == "utterance" and e["accepted"]]
    assert [e["text"] for e in said if e["act"] == "instruction"] == [instruction] * 7  # each episode, the cut one too
    # Every episode is a dataset episode from its instruction on, numbered in order; a loaded machine may
    # deliver the instruction on a 1 s practice's last tick, leaving it nothing to record.
    instructed = {(e["step"], e["attempt"]): e["tick"] for e in reversed(said)}
    numbered = [end["dataset_episode"] for end in ends.values() if end["dataset_episode"] is not None]
    assert len(ends) == 6 and numbered == list(range(len(numbered))) and numbered
    assert all(instructed[k] >= end["ticks"] for k, end in ends.items() if end["dataset_episode"] is None)
    assert len([e for e in records if e["event"] == "survey_submitted"]) == 3
    report = validate_study(root)
    assert report["ok"], report["problems"]
    assert report["participants"]["P01"]["finished"]
