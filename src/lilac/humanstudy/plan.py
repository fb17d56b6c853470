"""A counterbalanced plan for the human study: who does which conditions in which order, on which tasks and scenes.

Within-subjects, as the paper's Section 6: every participant uses every condition, on
``tasks_per_participant`` of the tasks, ``trials_per_task`` trials each, after one practice
episode per condition. How orders, tasks, practice tasks and the neutral labels participants see
are balanced is ``design``'s docstring.

Scenes are drawn from the simulated study's held-out stream (``lilac.study.config.study_seeds``)
and checked against every scene seed in the training data. A trial's scene is the same in every
condition (the paired comparisons are on matched scenes); every participant has their own scenes;
each condition's practice episode has its own; each task's video one more. The trials take each
task's first scenes of the stream, in participant order: with the same ``--seed``, ``lilac study``
(20 episodes per task by default) runs its operator on the very scenes people saw, and
``analyze --simulated`` compares the two on them.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from lilac.files import atomic_write_bytes
from lilac.humanstudy.design import condition_orders, neutral_labels, practice_tasks, task_orders
from lilac.runtime.conditions import MODEL_CONDITION, MODEL_KINDS
from lilac.world.tasks import TASKS

MAIN_CONDITIONS = MODEL_KINDS
PLAN_FILE = "plan.json"
CONFIG_FILE = "plan_config.json"
VERSION = 2  # plan.json's layout; a plan of another version is refused (its logs would not replay)


class PlanError(ValueError):
    """A plan that cannot be made or read as asked."""


@dataclass(frozen=True)
class PlanConfig:
    participants: int = 12
    """Participants (the paper had 12)."""
    seed: int = 0
    """Seed of the counterbalancing and of the held-out scenes."""
    tasks_per_participant: int = 3
    """Tasks each participant does with every condition (the paper: 3 of the 5)."""
    trials_per_task: int = 2
    """Timed trials per task and condition (the paper: 2)."""
    tasks: tuple[str, ...] = TASKS
    """Tasks to draw from."""
    conditions: tuple[str, ...] = MAIN_CONDITIONS
    """Conditions every participant uses, each needing a trained run at serve time: imitation,
    lila, lilac, or a second run of a kind named as `serve` names it, the kind and its folder
    (lilac-d3 for a run in d3/lilac or in lilac-d3, served after the lilac one)."""
    trial_seconds: float = 60.0
    """Time limit of a trial, seconds of robot time (the simulated study's limit)."""
    practice_seconds: float = 120.0
    """Time limit of each condition's practice episode."""
    practice_task: str | None = None
    """A task of its own for every practice episode (not one of --tasks). Default: each condition
    practises on one of the participant's own tasks, balanced across participants."""
    nasa_tlx: bool = False
    """After each condition's survey, the NASA-TLX workload questionnaire (raw TLX: six 0-100 scales)."""
    video_width: int = 480
    """Width of the task videos `serve` renders from the experts, pixels."""
    video_height: int = 360
    """Their height, pixels."""


@dataclass
class Participant:
    id: str
    order: list[str]  # conditions, in the order this participant uses them
    tasks: list[str]  # in the order this participant does them (the same in every condition)
    trial_seeds: dict[str, list[int]]  # task -> one scene per trial, the same in every condition
    practice: dict[str, dict] = field(default_factory=dict)  # condition -> {"task", "seed"}


@dataclass
class Plan:
    config: PlanConfig
    participants: list[Participant]
    video_seeds: dict[str, int]
    data: str
    data_fingerprint: str
    labels: dict[str, str]  # condition -> the neutral name participants see ("Method A")

    def participant(self, pid: str) -> Participant:
        for p in self.participants:
            if p.id == pid:
                return p
        raise PlanError(f"unknown participant id {pid[:40]!r}: this plan's ids are {id_range(self)}")

    @property
    def video_tasks(self) -> list[str]:
        """Every task a video is shown of: the tasks participants do, and the practice task."""
        used = {t for p in self.participants for t in (*p.tasks, *(q["task"] for q in p.practice.values()))}
        return [t for t in TASKS if t in used]

    def as_dict(self) -> dict:
        return {
            "version": VERSION,
            "config": asdict(self.config),
            "labels": self.labels,
            "data": self.data,
            "data_fingerprint": self.data_fingerprint,
            "video_seeds": self.video_seeds,
            "participants": [asdict(p) for p in self.participants],
        }


def id_range(plan: Plan) -> str:
    ids = [p.id for p in plan.participants]
    return ids[0] if len(ids) == 1 else f"{ids[0]} to {ids[-1]}"


def participant_ids(n: int) -> list[str]:
    """P01, P02, ...: ids the plan assigns, so nothing a person types can name them."""
    width = max(2, len(str(n)))
    return [f"P{i + 1:0{width}d}" for i in range(n)]


def _check(config: PlanConfig) -> None:
    unknown = [t for t in config.tasks if t not in TASKS]
    if unknown:
        raise PlanError(f"unknown task {unknown[0]!r}; expected one of {', '.join(TASKS)}")
    if config.practice_task is not None and config.practice_task not in TASKS:
        raise PlanError(f"unknown practice task {config.practice_task!r}; expected one of {', '.join(TASKS)}")
    if config.practice_task in config.tasks:
        raise PlanError(f"--practice-task {config.practice_task} is one of --tasks: a practice task is one of its own")
    if len(set(config.tasks)) != len(config.tasks) or len(set(config.conditions)) != len(config.conditions):
        raise PlanError("--tasks and --conditions must not repeat a name")
    bad = [c for c in config.conditions if not MODEL_CONDITION.fullmatch(c)]
    if bad:
        expected = f"{', '.join(MAIN_CONDITIONS)}, or a kind and a label (lilac-d3)"
        raise PlanError(f"unknown condition {bad[0]!r}; expected some of {expected}")
    if len(config.conditions) < 2:
        raise PlanError("a within-subjects study needs at least two conditions")
    if not 1 <= config.participants <= 999:
        raise PlanError(f"--participants must be 1 to 999, got {config.participants}")
    if not 1 <= config.tasks_per_participant <= len(config.tasks):
        raise PlanError(f"--tasks-per-participant must be 1 to {len(config.tasks)} (the tasks given)")
    if not 1 <= config.trials_per_task <= 20:
        raise PlanError(f"--trials-per-task must be 1 to 20, got {config.trials_per_task}")
    for name in ("trial_seconds", "practice_seconds"):
        value = getattr(config, name)
        if not (math.isfinite(value) and 1.0 <= value <= 3600.0):
            raise PlanError(f"--{name.replace('_', '-')} must be 1 to 3600 seconds, got {value}")
    if not (32 <= config.video_width <= 1920 and 32 <= config.video_height <= 1080):
        raise PlanError("the task videos must be 32x32 to 1920x1080 pixels")


def training_scenes(data_dir: Path) -> tuple[set[int], str]:
    """Every scene seed the training data holds, and its fingerprint."""
    from lilac.data.dataset import load

    if not (Path(data_dir) / "meta" / "info.json").exists():
        raise FileNotFoundError(
            f"{data_dir}: no dataset; the plan needs the training data (--data) to hold its scenes out of it"
        )
    data = load(data_dir)
    return {int(row["scene_seed"]) for row in data.episodes}, data.fingerprint()


def make_plan(config: PlanConfig, data_dir: Path) -> Plan:
    from lilac.study.config import StudyConfig, study_seeds

    _check(config)
    used, fingerprint = training_scenes(data_dir)
    rng = np.random.default_rng(np.random.SeedSequence([config.seed, 0x48554D]))  # "HUM": not the scenes' stream
    ids = participant_ids(config.participants)
    orders = condition_orders(config.conditions, config.participants, rng)
    tasks = task_orders(config.tasks, config.participants, config.tasks_per_participant, rng)
    if config.practice_task is None:
        practised = practice_tasks(orders, tasks, rng)
    else:
        practised = [dict.fromkeys(order, config.practice_task) for order in orders]
    labels = neutral_labels(config.conditions, rng)
    # Enough held-out scenes per task for every participant's trials and practice, and the video.
    per_task = config.participants * (config.trials_per_task + len(config.conditions)) + 1
    drawn = (*config.tasks, *([config.practice_task] if config.practice_task else []))
    pool = study_seeds(StudyConfig(episodes=per_task, tasks=drawn, seed=config.seed), used)
    cursor = dict.fromkeys(drawn, 0)

    def draw(task: str) -> int:
        cursor[task] += 1
        return pool[task][cursor[task] - 1]

    # Trials first: they take the stream's first scenes, the ones `lilac study --seed` runs first.
    trials = [{task: [draw(task) for _ in range(config.trials_per_task)] for task in own} for own in tasks]
    participants = []
    for pid, order, own, trial_seeds, chosen in zip(ids, orders, tasks, trials, practised, strict=True):
        practice = {condition: {"task": chosen[condition], "seed": draw(chosen[condition])} for condition in order}
        participants.append(Participant(pid, order, own, trial_seeds, practice))
    video_seeds = {task: draw(task) for task in drawn}
    return Plan(config, participants, video_seeds, str(Path(data_dir).resolve()), fingerprint, labels)


def balance(plan: Plan) -> dict:
    """How balanced the plan is: orders, positions, carry-over, task use, first tasks, practice tasks."""
    conditions = plan.config.conditions
    positions = {c: [0] * len(conditions) for c in conditions}
    for p in plan.participants:
        for i, c in enumerate(p.order):
            positions[c][i] += 1
    orders = Counter(" > ".join(p.order) for p in plan.participants)
    follows = Counter(f"{a} > {b}" for p in plan.participants for a, b in itertools.pairwise(p.order))
    tasks = Counter({t: 0 for t in plan.config.tasks}) + Counter(t for p in plan.participants for t in p.tasks)
    first = Counter(p.tasks[0] for p in plan.participants)
    practised = sorted({q["task"] for p in plan.participants for q in p.practice.values()} | set(plan.config.tasks))
    practice = {c: Counter({t: 0 for t in practised}) for c in conditions}
    for p in plan.participants:
        for c in conditions:
            practice[c][p.practice[c]["task"]] += 1
    return {
        "orders": dict(orders),
        "positions": positions,
        "follows": dict(follows),
        "tasks": {t: tasks[t] for t in plan.config.tasks},
        "first_task": {t: first[t] for t in plan.config.tasks},
        "practice": {c: {t: per[t] for t in TASKS if t in per} for c, per in practice.items()},
    }


def write_plan(plan: Plan, out: Path) -> None:
    """Write the plan, its config and the default materials into ``out``; never over an existing plan."""
    from lilac.humanstudy.materials import write_defaults

    out = Path(out)
    if (out / PLAN_FILE).exists():
        raise PlanError(
            f"{out} already holds a plan; choose another --study (a plan is never overwritten: logs refer to it)"
        )
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out / CONFIG_FILE, json.dumps(asdict(plan.config), indent=2).encode())
    write_defaults(out, plan.config)
    atomic_write_bytes(out / PLAN_FILE, json.dumps(plan.as_dict(), indent=2).encode())  # last: the plan's commit


def load_plan(root: Path) -> Plan:
    path = Path(root) / PLAN_FILE
    if not path.exists():
        raise FileNotFoundError(f"{root}: no {PLAN_FILE} (make one with `lilac human-study plan`)")
    try:
        raw = json.loads(path.read_text())
    except ValueError:
        raise PlanError(f"{path}: not JSON (damaged?)") from None
    if not isinstance(raw, dict) or raw.get("version") != VERSION:
        version = raw.get("version", 1) if isinstance(raw, dict) else "?"
        raise PlanError(f"{path}: a plan of version {version}, this lilac reads version {VERSION}; make a new plan")
    try:
        config = raw["config"]
        config = PlanConfig(**{**config, "tasks": tuple(config["tasks"]), "conditions": tuple(config["conditions"])})
        participants = [Participant(**p) for p in raw["participants"]]
        plan = Plan(config, participants, raw["video_seeds"], raw["data"], raw["data_fingerprint"], raw["labels"])
    except (ValueError, KeyError, TypeError) as exc:
        raise PlanError(f"{path}: not a plan this version can read ({type(exc).__name__}: {str(exc)[:80]})") from None
    _check(plan.config)
    return plan


def plan_digest(root: Path) -> str:
    """A short digest of plan.json: every log names the plan it was run under."""
    return hashlib.sha256((Path(root) / PLAN_FILE).read_bytes()).hexdigest()[:16]


def markdown(plan: Plan) -> str:
    """The plan as the experimenter reads it: per participant the order (with the names participants
    see), the tasks in order, and each condition's practice task; then the balance counts."""
    lines = ["| participant | condition order (shown as) | tasks, in order | practice |", "|---|---|---|---|"]
    for p in plan.participants:
        order = " > ".join(f"{c} ({plan.labels[c]})" for c in p.order)
        practice = ", ".join(f"{c}: {p.practice[c]['task']}" for c in p.order)
        lines.append(f"| {p.id} | {order} | {', '.join(p.tasks)} | {practice} |")
    stats = balance(plan)
    counts = lambda d: ", ".join(f"{k} x{v}" for k, v in d.items())  # noqa: E731
    lines += ["", "orders: " + counts(dict(sorted(stats["orders"].items())))]
    lines += ["tasks used: " + counts(stats["tasks"]), "first task: " + counts(stats["first_task"])]
    lines += [f"practice of {c}: " + counts(per) for c, per in stats["practice"].items()]
    lines += ["names participants see: " + ", ".join(f"{c} = {label}" for c, label in plan.labels.items())]
    return "\n".join(lines) + "\n"
