"""Fixtures of the human study's tests: short plans on the tiny dataset, and scripted participants.

A ``ScriptedParticipant`` drives a ``StudyMode`` as the page does (the same requests), and steps
the control loop itself (``session.tick`` then ``mode.after_tick``, as the loop thread does), so
an episode of 2 s of robot time takes as long as 20 ticks compute, not 2 s.
"""

from pathlib import Path

import pytest

from lilac.humanstudy.plan import PlanConfig, make_plan, write_plan

SHORT = {
    "tasks_per_participant": 1,
    "trials_per_task": 1,
    "tasks": ("open-drawer",),
    "trial_seconds": 2.0,
    "practice_seconds": 1.0,
    "video_width": 96,
    "video_height": 72,
}


def new_study(root: Path, data: Path, **config) -> Path:
    write_plan(make_plan(PlanConfig(**{**SHORT, **config}), data), root)
    return root


@pytest.fixture(scope="module")
def study_policies(tiny_runs, encoder) -> dict:
    from lilac.runtime.policy import Policy

    return {kind: Policy.load(tiny_runs / kind, encoder=encoder) for kind in ("imitation", "lila", "lilac")}


def idle(mode) -> None:
    """Wait until the study's worker has done everything handed to it so far."""
    mode.worker.submit(lambda: None).result(timeout=30)


class ScriptedParticipant:
    """Goes through the steps with fixed choices: an instruction, a steady push, one correction in
    LILAC, and survey answers given by ``rate(condition, item)``."""

    def __init__(self, mode, rate=lambda condition, item: 4, push=(0.8, 0.2)):
        self.mode, self.session, self.rate, self.push = mode, mode.session, rate, list(push)

    def ask(self, action: str, **fields) -> dict:
        view = self.mode.snapshot()
        message = {"type": "study", "action": action, **fields}
        if view.get("participant") and action not in ("join", "show", "leave"):
            message["step"] = view["step"]
        return self.mode.handle(message)

    def say(self, text: str) -> dict:
        return self.mode.handle({"type": "say", "text": text})

    def exemplar(self, kind: str, meaning: str | None = None) -> str:
        return next(
            e.text
            for e in self.session.policy.index.exemplars
            if e.kind == kind and (meaning is None or e.meaning == meaning)
        )

    def tick(self, n: int, z=None) -> None:
        for _ in range(n):
            if self.mode.episode is None:
                return
            self.session.set_input(z or self.push)
            self.session.tick()
            self.mode.after_tick()

    def episode(self, task: str) -> None:
        """Start, instruct, steer (correct once in LILAC) until the time is up."""
        assert self.ask("start").get("error") is None
        self.say(self.exemplar("instruction", task))
        self.tick(5)
        if self.session.condition == "lilac":
            self.say(self.exemplar("directional"))
        while self.mode.episode is not None:
            self.tick(1)
        idle(self.mode)

    def run(self, pid: str, until_step: int | None = None) -> dict:
        reply = self.ask("join", participant=pid)
        while reply["content"]["kind"] != "done" and (until_step is None or reply["step"] < until_step):
            kind = reply["content"]["kind"]
            if kind in ("practice", "trial") and reply["phase"] == "ready":
                self.episode(reply["task"])
                reply = self.ask("show")
            elif kind == "survey":
                for item in reply["content"]["items"]:
                    self.ask("answer", item=item["id"], value=self.rate(reply["condition"], item["id"]))
                reply = self.ask("submit")
            else:
                reply = self.ask("next")
            assert reply.get("error") is None, reply["error"]
        return reply
