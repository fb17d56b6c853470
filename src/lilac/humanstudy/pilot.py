"""A pilot of the whole study before anyone comes in: scripted participants through the real server.

``pilot`` makes a study of its own beside the real one (``STUDY/pilot``: the real plan's config
for N participants, its materials and videos copied), serves it exactly as ``serve`` does (the app
on a loopback port, both screens' tokens), and drives it over WebSockets as the two pages do: the
experimenter's screen joins each participant, notes, pauses and resumes a trial, redoes one and
aborts another with reasons; the participant's page agrees to consent, answers the demographics,
presses Continue, lets each video "end", starts each episode, types the task and a correction,
holds the stick, answers the questionnaires and comments. The participants know only what the
page shows them (the neutral labels), as a person would. Then ``analyze`` and ``export`` can be
rehearsed on ``STUDY/pilot`` before the first real session.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import shutil
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from lilac.app.limits import RateLimiter
from lilac.humanstudy.plan import CONFIG_FILE, PlanConfig, PlanError, load_plan, make_plan, write_plan
from lilac.world.tasks import TASK_INSTRUCTIONS

SEND_SECONDS = 0.05  # the stick, as the page sends it
PACE = {"study": (4.0, 10)}  # study messages a second and a burst: under the server's own limit (app.limits)
PUSH = (0.8, 0.2)  # the first two stick axes; any further axis of a larger space at rest
CORRECTION = "no, a bit more to the left"
REASONS = {"redo": "pilot: a redo, to rehearse it", "abort": "pilot: an abort, to rehearse it"}


def stick(axes: int) -> list[float]:
    """The pilot's push for a stick of ``axes`` numbers, as many as the condition's space has."""
    return [*PUSH[:axes], *[0.0] * max(axes - len(PUSH), 0)]


def make_pilot_study(study: Path, out: Path, participants: int, seconds: float | None) -> Path:
    """``out``: a plan with ``study``'s config for ``participants`` people, its materials and videos."""
    study, out = Path(study), Path(out)
    real = load_plan(study)
    if (out / CONFIG_FILE).exists():
        raise PlanError(f"{out} already holds a pilot; remove it or give another --out")
    config = PlanConfig(**{**json.loads((study / CONFIG_FILE).read_text()), "participants": participants})
    config = replace(config, tasks=tuple(config.tasks), conditions=tuple(config.conditions))
    if seconds is not None:
        config = replace(config, trial_seconds=seconds, practice_seconds=seconds)
    out.mkdir(parents=True, exist_ok=True)
    shutil.copytree(study / "materials", out / "materials", dirs_exist_ok=True)  # the texts as edited so far
    if (study / "videos").exists():
        shutil.copytree(study / "videos", out / "videos", dirs_exist_ok=True)
    write_plan(make_plan(config, Path(real.data)), out)
    return out


class Screen:
    """One WebSocket as a page holds it: answers pings, keeps the newest state, queues the rest."""

    def __init__(self, ws):
        self.ws, self.state, self.replies, self.step = ws, {}, asyncio.Queue(), None
        self.pace = RateLimiter(PACE)
        self.changed = asyncio.Event()
        self.reader = asyncio.create_task(self._read())

    async def _read(self) -> None:
        try:
            async for raw in self.ws:
                if isinstance(raw, bytes):
                    continue
                message = json.loads(raw)
                if message["type"] == "ping":
                    await self.ws.send(json.dumps({"type": "pong", "id": message["id"]}))
                elif message["type"] == "state":
                    self.state = message
                    self.changed.set()
                else:
                    self.replies.put_nowait(message)
        finally:  # the connection closed: whoever waits for a reply is told why
            reason = getattr(self.ws, "close_reason", None) or "no reason given"
            self.replies.put_nowait({"type": "closed", "reason": reason})

    @property
    def status(self) -> dict:
        return self.state.get("study", {})

    async def send(self, message: dict) -> None:
        await self.ws.send(json.dumps(message))

    async def ask(self, action: str, **fields) -> dict:
        """A study request for the step the last reply showed, and its reply (the next study message;
        a state sent just after a reply may have been taken before it, so the reply says the step)."""
        if "step" not in fields and action not in ("join", "show", "leave", "note"):
            fields["step"] = self.step
        while not self.pace.allow("study"):  # as fast as a quick person clicks, never into the server's limit
            await asyncio.sleep(0.05)
        await self.send({"type": "study", "action": action, **fields})
        while True:
            reply = await asyncio.wait_for(self.replies.get(), 30)
            if reply["type"] == "closed":
                raise RuntimeError(f"the server closed the connection: {reply['reason']}")
            if reply["type"] == "study":
                self.step = reply.get("step")
                return reply

    async def until(self, test: Callable[[dict], bool], timeout: float = 120.0) -> dict:
        """Wait for a state whose study status passes ``test``."""
        deadline = time.monotonic() + timeout
        while not test(self.status):
            self.changed.clear()
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"the page waited {timeout:g} s; it is at {self.status}")
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self.changed.wait(), left)
        return self.status


class ScriptedPerson:
    """A participant at the page: does what the page asks, with seeded answers."""

    def __init__(self, page: Screen, rng: np.random.Generator):
        self.page, self.rng = page, rng

    def demographics(self, form: dict) -> dict:
        answers = {}
        for item in form["items"]:
            if item["kind"] == "choice":
                answers[item["id"]] = str(self.rng.choice(item["options"]))
            elif item["kind"] == "number":
                answers[item["id"]] = int(self.rng.integers(item["low"], min(item["low"] + 12, item["high"]) + 1))
            elif not item["optional"]:
                answers[item["id"]] = "pilot"
        return answers

    async def episode(self, task: str) -> None:
        page = self.page
        await page.ask("start")
        await page.until(lambda v: v.get("phase") == "running")
        await page.send({"type": "say", "text": TASK_INSTRUCTIONS[task]})
        said, seq = False, 0
        while page.status.get("phase") == "running":
            seq += 1
            await page.send({"type": "input", "z": stick(page.state.get("stick_axes", len(PUSH))), "seq": seq})
            if not said and page.status.get("elapsed", 0) >= 0.5:
                await page.send({"type": "say", "text": CORRECTION})  # refused by a method without corrections
                said = True
            await asyncio.sleep(SEND_SECONDS)

    async def session(self) -> dict:
        """From the first step to the thank-you page (the experimenter has joined)."""
        reply = await self.page.ask("show")
        while True:
            kind, content = reply["content"]["kind"], reply["content"]
            if kind in ("done", "declined"):
                return reply
            if kind == "consent":
                reply = await self.page.ask("consent", agreed=True)
            elif kind == "demographics":
                reply = await self.page.ask("demographics", answers=self.demographics(content["form"]))
            elif kind == "video":
                await self.page.ask("video")
                reply = await self.page.ask("next")
            elif kind in ("practice", "trial"):
                if reply["phase"] != "ended":
                    await self.episode(reply["task"])
                    await self.page.until(lambda v: v.get("phase") != "running")
                reply = await self.page.ask("show")
                if reply["phase"] == "ended":
                    reply = await self.page.ask("next")
            elif kind in ("survey", "workload"):
                for item in content["items"]:
                    await self.page.ask("answer", item=item["id"], value=int(self.rng.choice(content["values"])))
                comment = f"pilot comment on {reply['method']}" if kind == "survey" else ""
                reply = await self.page.ask("submit", comment=comment)
            else:
                reply = await self.page.ask("next")
            if reply.get("error"):
                raise RuntimeError(f"the page was refused at step {reply['step']} ({kind}): {reply['error']}")


class ScriptedExperimenter:
    """At the experimenter's screen: pauses and resumes each participant's first trial; for the
    second participant, also redoes their first trial (while it runs) and aborts their second."""

    def __init__(self, screen: Screen, number: int):
        self.screen, self.number = screen, number

    async def watch(self) -> None:
        screen, seen = self.screen, []
        while True:
            status = await screen.until(lambda v: v.get("kind") == "trial" and v.get("phase") == "running")
            step, attempt = status["step"], status["attempt"]
            if step not in seen:
                seen.append(step)
            trial = seen.index(step) + 1 if attempt == 1 else 0  # act on each trial's first attempt only
            await screen.until(lambda v: v.get("elapsed", 0) >= 0.3 or v.get("phase") != "running")
            if trial == 1 and screen.status.get("phase") == "running":
                await screen.ask("pause", step=step, reason="pilot: a pause, to rehearse it")
                await asyncio.sleep(0.5)
                await screen.ask("resume", step=step)
            if self.number == 1 and trial in (1, 2) and screen.status.get("phase") == "running":
                action = "redo" if trial == 1 else "abort"
                await screen.ask(action, step=step, reason=REASONS[action])
            now = (step, attempt, "running")
            await screen.until(lambda v, now=now: (v.get("step"), v.get("attempt"), v.get("phase")) != now)


async def pilot_sessions(served: dict, participants: list[str], seed: int, say=print) -> None:
    """Every participant in turn, through the served study (``served``: the pages' URLs)."""
    import websockets

    origin = served["origin"]
    async with (
        websockets.connect(served["ws"], origin=origin) as page_ws,
        websockets.connect(served["experimenter_ws"], origin=origin) as staff_ws,
    ):
        page, screen = Screen(page_ws), Screen(staff_ws)
        for number, pid in enumerate(participants):
            person = ScriptedPerson(page, np.random.default_rng([seed, number]))
            reply = await screen.ask("join", participant=pid)
            if reply.get("error"):
                raise RuntimeError(f"{pid}: {reply['error']}")
            await screen.ask("note", text=f"pilot participant {number + 1} of {len(participants)}")
            await page.until(lambda v, p=pid: v.get("participant") == p)
            watcher = asyncio.create_task(ScriptedExperimenter(screen, number).watch())
            started = time.monotonic()
            try:
                await person.session()
            finally:
                watcher.cancel()
                await asyncio.gather(watcher, return_exceptions=True)
            await screen.ask("leave", reason="pilot: the session is over")
            say(f"{pid}: done in {time.monotonic() - started:.0f} s")


@contextlib.contextmanager
def serve_in_background(app, mode):
    """``app`` (``create_app``'s, in study mode) on a free loopback port; yields the screens' addresses."""
    from lilac.app.serving import serving_in_thread

    with serving_in_thread(app, seconds=60) as (port, _):
        base = f"127.0.0.1:{port}"
        yield {
            "origin": f"http://{base}",
            "url": f"http://{base}/?token={app.state.token}",
            "ws": f"ws://{base}/ws?token={app.state.token}",
            "experimenter_url": f"http://{base}/experimenter?token={mode.experimenter_token}",
            "experimenter_ws": f"ws://{base}/ws?token={mode.experimenter_token}",
        }
