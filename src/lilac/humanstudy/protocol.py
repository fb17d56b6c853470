"""The study's steps for one participant, and where they are: a state machine folded from the event log.

Steps, from the participant's row of the plan::

    instructions
    per condition, in the participant's order:
        description                      (the condition's text)
        per task, in the participant's order:
            video                        (the expert doing the task)
            practice                     (once per condition, before its first task's trials)
            trial x trials_per_task      (timed, scored by subtask)
        survey                           (the Likert items about this condition)
    done

An episode step (practice or trial) is ``ready`` (waiting for Start), ``running`` or ``ended``
(its result shown). Events move it: ``episode_start`` (attempt n), ``episode_end`` with an outcome
(``complete``, ``time_limit`` or ``aborted`` end it; ``interrupted`` and ``redo`` make it ready
again for attempt n + 1), and ``redo`` of an ended episode. ``step_done`` moves to the next step.

``Progress.apply`` refuses any event that does not follow from the ones before, so the runner
checks every event on a copy before writing it, and ``validate`` replays a whole log through it:
the log alone says where a participant is, which is how a restarted server resumes at the same step.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

from lilac.humanstudy.plan import Plan

EPISODE_KINDS = ("practice", "trial")
SCORED = ("complete", "time_limit", "aborted")  # outcomes that end an episode step with a result
RETRIED = ("interrupted", "redo")  # outcomes after which the step runs again
# Events that record what happened without moving the state machine.
RECORDS = ("session_start", "video_ended", "utterance", "pop", "subtask", "refused")
REQUIRED = {
    "session_start": ("participant", "step", "plan", "materials", "robot"),
    "step_done": ("step", "kind"),
    "video_ended": ("step",),
    "episode_start": ("step", "kind", "attempt", "condition", "task", "scene_seed", "seconds"),
    "utterance": ("step", "attempt", "tick", "text", "act", "accepted"),
    "pop": ("step", "attempt", "tick", "popped"),
    "subtask": ("step", "attempt", "tick", "subtask", "done", "source"),
    "episode_end": ("step", "attempt", "outcome", "subtasks", "ticks", "dataset_episode"),
    "redo": ("step", "attempt", "reason"),
    "survey_answer": ("step", "condition", "item", "value"),
    "survey_submitted": ("step", "condition", "answers"),
    "refused": ("step", "what", "reason"),
    "participant_done": ("step",),
}


class ProtocolError(ValueError):
    """An event (or a request) that does not follow from where the participant is."""


@dataclass(frozen=True)
class Step:
    index: int
    kind: str  # instructions | description | video | practice | trial | survey | done
    condition: str | None = None
    block: int | None = None  # the condition's position in this participant's order (0-based)
    task: str | None = None
    trial: int | None = None  # 0-based, trial steps only
    seed: int | None = None  # the scene (episode steps; the video's for video steps)
    seconds: float | None = None  # the time limit (episode steps)

    def as_dict(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if v is not None}


def steps_for(plan: Plan, pid: str) -> list[Step]:
    who, config = plan.participant(pid), plan.config
    raw: list[dict] = [{"kind": "instructions"}]
    for block, condition in enumerate(who.order):
        raw.append({"kind": "description", "condition": condition, "block": block})
        for task in who.tasks:
            common = {"condition": condition, "block": block, "task": task}
            raw.append({"kind": "video", **common, "seed": plan.video_seeds[task]})
            practice = who.practice[condition]
            if task == practice["task"]:
                raw.append({"kind": "practice", **common, "seed": practice["seed"], "seconds": config.practice_seconds})
            for trial, seed in enumerate(who.trial_seeds[task]):
                raw.append({"kind": "trial", **common, "trial": trial, "seed": seed, "seconds": config.trial_seconds})
        raw.append({"kind": "survey", "condition": condition, "block": block})
    raw.append({"kind": "done"})
    return [Step(index=i, **fields) for i, fields in enumerate(raw)]


@dataclass
class Progress:
    """Where one participant is, from their events so far."""

    steps: list[Step]
    index: int = 0
    attempt: int = 0  # episodes started on this step
    phase: str = "open"  # open (non-episode steps) | ready | running | ended
    running: dict | None = None  # the episode_start of the running attempt
    ended: dict | None = None  # the episode_end shown as the step's result
    answers: dict[str, int] = field(default_factory=dict)  # survey answers so far (last one per item)
    submitted: bool = False
    done: bool = False

    @classmethod
    def replay(cls, steps: list[Step], events: list[dict]) -> Progress:
        progress = cls(steps)
        for event in events:
            progress.apply(event)
        return progress

    @property
    def step(self) -> Step:
        return self.steps[self.index]

    def check(self, event: dict) -> None:
        """Raise ProtocolError if ``event`` cannot come next (without changing anything)."""
        copy.deepcopy(self).apply(event)

    def apply(self, event: dict) -> None:
        kind = event.get("event")
        if kind not in REQUIRED:
            raise ProtocolError(f"unknown event {str(kind)[:40]!r}")
        missing = [f for f in REQUIRED[kind] if f not in event]
        if missing:
            raise ProtocolError(f"a {kind} event needs {', '.join(missing)}")
        if kind == "session_start":
            if event["step"] != self.index:
                raise ProtocolError(f"session_start says step {event['step']}, the log is at step {self.index}")
            return
        if event["step"] != self.index:
            raise ProtocolError(f"{kind} for step {event['step']}, but the participant is at step {self.index}")
        step = self.step
        if kind in RECORDS:
            if kind in ("utterance", "pop", "subtask") and (
                self.phase != "running" or event["attempt"] != self.attempt
            ):
                raise ProtocolError(f"{kind} outside a running episode")
            return
        handler = getattr(self, f"_{kind}")
        handler(step, event)

    # --- the transitions -------------------------------------------------------------------------
    def _step_done(self, step: Step, event: dict) -> None:
        if event["kind"] != step.kind:
            raise ProtocolError(f"step {step.index} is a {step.kind} step, not {event['kind']}")
        if step.kind == "done":
            raise ProtocolError("the last step has no next one")
        if step.kind in EPISODE_KINDS and self.phase != "ended":
            raise ProtocolError(f"the {step.kind} has not ended (it is {self.phase})")
        if step.kind == "survey" and not self.submitted:
            raise ProtocolError("the survey has not been submitted")
        self.index += 1
        self.attempt, self.running, self.ended, self.answers, self.submitted = 0, None, None, {}, False
        self.phase = "ready" if self.step.kind in EPISODE_KINDS else "open"

    def _episode_start(self, step: Step, event: dict) -> None:
        if step.kind not in EPISODE_KINDS:
            raise ProtocolError(f"step {step.index} is a {step.kind} step: nothing to start")
        if self.phase != "ready":
            raise ProtocolError(f"the {step.kind} is {self.phase}, not ready to start")
        if event["attempt"] != self.attempt + 1:
            raise ProtocolError(f"attempt {event['attempt']} after {self.attempt}")
        if (event["condition"], event["task"], event["scene_seed"]) != (step.condition, step.task, step.seed):
            raise ProtocolError("the episode's condition, task or scene is not the plan's")
        self.attempt, self.phase, self.running, self.ended = event["attempt"], "running", event, None

    def _episode_end(self, step: Step, event: dict) -> None:
        if self.phase != "running" or event["attempt"] != self.attempt:
            raise ProtocolError("no such episode is running")
        if event["outcome"] not in SCORED + RETRIED:
            raise ProtocolError(f"unknown outcome {str(event['outcome'])[:40]!r}")
        self.running = None
        if event["outcome"] in RETRIED:
            self.phase = "ready"
        else:
            self.phase, self.ended = "ended", event

    def _redo(self, step: Step, event: dict) -> None:
        if self.phase != "ended" or event["attempt"] != self.attempt:
            raise ProtocolError("only an ended episode can be redone here (a running one ends with outcome redo)")
        self.phase, self.ended = "ready", None

    def _survey_answer(self, step: Step, event: dict) -> None:
        if step.kind != "survey" or self.submitted or event["condition"] != step.condition:
            raise ProtocolError("no open survey for this condition")
        if isinstance(event["value"], bool) or not isinstance(event["value"], int):
            raise ProtocolError("a survey answer is a whole number")
        self.answers[event["item"]] = event["value"]

    def _survey_submitted(self, step: Step, event: dict) -> None:
        if step.kind != "survey" or self.submitted or event["condition"] != step.condition:
            raise ProtocolError("no open survey for this condition")
        if event["answers"] != self.answers:
            raise ProtocolError("the submitted answers are not the ones given")
        self.submitted = True

    def _participant_done(self, step: Step, event: dict) -> None:
        if step.kind != "done" or self.done:
            raise ProtocolError("the participant has not reached the end")
        self.done = True
