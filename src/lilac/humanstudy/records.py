"""From participants' event logs to records: one per scored trial, one per submitted survey.

A trial step's record is its last *scored* attempt (outcome complete, time_limit or aborted) that
the experimenter did not redo afterwards; interrupted and redone attempts are counted, never
scored. Practice episodes are counted, never scored. A log that does not replay through the
state machine (``protocol.Progress``) is refused, naming the participant and the problem.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lilac.humanstudy.events import read_events
from lilac.humanstudy.plan import Plan
from lilac.humanstudy.protocol import Progress, ProtocolError, steps_for
from lilac.humanstudy.runner import participant_root


class RecordsError(ValueError):
    """The logs cannot be analysed as they are: the message names the participant and the problem."""


@dataclass
class ParticipantLog:
    id: str
    events: list[dict]
    problems: list[str]
    progress: Progress
    trials: list[dict] = field(default_factory=list)
    surveys: dict[str, dict[str, int]] = field(default_factory=dict)  # condition -> item -> answer
    counts: dict[str, int] = field(default_factory=dict)  # practice, redone, interrupted, aborted episodes
    materials: set[str] = field(default_factory=set)
    plans: set[str] = field(default_factory=set)


def read_participant(root: Path, plan: Plan, pid: str) -> ParticipantLog | None:
    """One participant's log, replayed and summarised (None if they have no log yet)."""
    path = participant_root(root, pid) / "events.jsonl"
    if not path.exists():
        return None
    events, problems = read_events(path)
    steps = steps_for(plan, pid)
    try:
        progress = Progress.replay(steps, events)
    except ProtocolError as exc:
        raise RecordsError(f"{pid}: the log does not replay ({exc}); see `lilac human-study validate`") from None
    log = ParticipantLog(pid, events, problems, progress)
    log.counts = dict.fromkeys(("practice", "redone", "interrupted", "aborted"), 0)
    scored: dict[int, dict] = {}  # trial step -> its scored episode_end
    attempts: dict[int, int] = {}
    for event in events:
        kind, index = event["event"], event.get("step")
        if kind == "session_start":
            log.materials.add(event["materials"])
            log.plans.add(event["plan"])
        elif kind == "episode_start":
            attempts[index] = event["attempt"]
        elif kind == "episode_end":
            outcome = event["outcome"]
            if outcome in ("redo", "interrupted"):
                log.counts["redone" if outcome == "redo" else "interrupted"] += 1
            elif steps[index].kind == "practice":
                log.counts["practice"] += 1
            else:
                log.counts["aborted"] += outcome == "aborted"
                scored[index] = event
        elif kind == "redo":
            log.counts["redone"] += 1
            scored.pop(index, None)
        elif kind == "survey_submitted":
            log.surveys[event["condition"]] = dict(event["answers"])
    for index, end in sorted(scored.items()):
        step = steps[index]
        ticks = end["ticks"] or 0
        log.trials.append(
            {
                "participant": pid,
                "condition": step.condition,
                "block": step.block,
                "task": step.task,
                "trial": step.trial,
                "scene_seed": step.seed,
                "outcome": end["outcome"],
                "subtasks": end["subtasks"],
                "seconds": end.get("seconds"),
                "seconds_to_complete": end.get("seconds_to_complete"),
                "time_limit": step.seconds,
                "utterances": end.get("utterances", 0),
                "corrections": end.get("corrections", 0),
                "misunderstood": end.get("misunderstood", 0),
                "correction_seconds": round(end.get("correction_ticks", 0) * (end["seconds"] or 0) / max(ticks, 1), 2),
                "correction_fraction": round(end.get("correction_ticks", 0) / max(ticks, 1), 4),
                "attempts": attempts.get(index, 1),
                "scored_by": end.get("scored_by", "world"),
                "dataset_episode": end["dataset_episode"],
            }
        )
    return log


def read_all(root: Path, plan: Plan) -> list[ParticipantLog]:
    logs = [read_participant(root, plan, p.id) for p in plan.participants]
    return [log for log in logs if log is not None]
