"""A counterbalanced plan for the human study: who does which conditions in which order, on which tasks and scenes.

Within-subjects, as the paper's Section 6: every participant uses every condition, on
``tasks_per_participant`` of the tasks, ``trials_per_task`` trials each.

- **Condition orders.** When the number of participants is a multiple of k! (k conditions), every
  order is used equally often. Otherwise the orders are the rows of a Williams design (a balanced
  Latin square: k rows for even k, 2k for odd k) taken in turn, so every condition comes at every
  position equally often (within one) and follows every other condition equally often (within
  one). For the paper's three conditions the Williams design *is* the six orders, so any N uses
  them in turn. The seed relabels the conditions and shuffles rows within each Latin square, which
  keeps both properties.
- **Tasks.** Participant i takes the next ``tasks_per_participant`` tasks of a seeded cycle through
  all of them, so every task is used equally often (within one); each participant's own task order
  is seeded too, and the same in every condition.
- **Scenes.** Drawn from the simulated study's held-out stream (``lilac.study.protocol.study_seeds``)
  and checked against every scene seed in the training data. A trial's scene is the same in every
  condition (the paired comparisons are on matched scenes); every participant has their own
  scenes; each condition's practice episode has its own; each task's video one more. The trials
  take each task's first scenes of the stream, in participant order: with the same ``--seed``,
  ``lilac study`` (20 episodes per task by default) runs its operator on the very scenes people
  saw, and ``analyze --simulated`` compares the two on them.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from lilac.data.recorder import atomic_write_bytes
from lilac.world.tasks import TASKS

MAIN_CONDITIONS = ("imitation", "lila", "lilac")
PLAN_FILE = "plan.json"
CONFIG_FILE = "plan_config.json"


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
    conditions: tuple[Literal["imitation", "lila", "lilac"], ...] = MAIN_CONDITIONS
    """Conditions every participant uses (each needs a trained run at serve time)."""
    trial_seconds: float = 60.0
    """Time limit of a trial, seconds of robot time (the simulated study's limit)."""
    practice_seconds: float = 120.0
    """Time limit of each condition's practice episode."""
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

    def participant(self, pid: str) -> Participant:
        for p in self.participants:
            if p.id == pid:
                return p
        raise PlanError(f"unknown participant id {pid[:40]!r}: this plan's ids are {id_range(self)}")

    def as_dict(self) -> dict:
        return {
            "config": asdict(self.config),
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


def williams_rows(k: int) -> list[list[int]]:
    """A Williams design for k conditions, as Latin squares one after the other (one for even k, two for odd)."""
    first, low, high = [0], 1, k - 1
    while len(first) < k:
        first.append(low)
        low += 1
        if len(first) < k:
            first.append(high)
            high -= 1
    square = [[(c + r) % k for c in first] for r in range(k)]
    return square if k % 2 == 0 else square + [row[::-1] for row in square]


def condition_orders(conditions: tuple[str, ...], n: int, rng: np.random.Generator) -> list[list[str]]:
    """One order of the conditions per participant, balanced as the module docstring says."""
    k = len(conditions)
    labels = [conditions[i] for i in rng.permutation(k)]  # relabelling keeps every balance property
    design = williams_rows(k)
    if n % math.factorial(k) == 0 and len(design) < math.factorial(k):  # k >= 4: all orders beat a design
        perms = list(itertools.permutations(range(k)))
        rows = [list(perms[i]) for _ in range(n // len(perms)) for i in rng.permutation(len(perms))]
    else:  # in turn, so every prefix of participants is balanced too (a dropout costs little)
        squares = [design[i : i + k] for i in range(0, len(design), k)]
        rows = []
        while len(rows) < n:
            for s in rng.permutation(len(squares)):
                rows += [squares[s][r] for r in rng.permutation(k)]
        rows = rows[:n]
    return [[labels[c] for c in row] for row in rows]


def task_subsets(tasks: tuple[str, ...], n: int, m: int, rng: np.random.Generator) -> list[list[str]]:
    """Per participant, m distinct tasks: consecutive stretches of a seeded cycle, each in a seeded order."""
    cycle = [tasks[i] for i in rng.permutation(len(tasks))]
    out = []
    for i in range(n):
        chosen = [cycle[(i * m + j) % len(tasks)] for j in range(m)]
        out.append([chosen[j] for j in rng.permutation(m)])
    return out


def _check(config: PlanConfig) -> None:
    unknown = [t for t in config.tasks if t not in TASKS]
    if unknown:
        raise PlanError(f"unknown task {unknown[0]!r}; expected one of {', '.join(TASKS)}")
    if len(set(config.tasks)) != len(config.tasks) or len(set(config.conditions)) != len(config.conditions):
        raise PlanError("--tasks and --conditions must not repeat a name")
    bad = [c for c in config.conditions if c not in MAIN_CONDITIONS]
    if bad:
        raise PlanError(f"unknown condition {bad[0]!r}; expected some of {', '.join(MAIN_CONDITIONS)}")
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
    from lilac.study.protocol import StudyConfig, study_seeds

    _check(config)
    used, fingerprint = training_scenes(data_dir)
    rng = np.random.default_rng(np.random.SeedSequence([config.seed, 0x48554D]))  # "HUM": not the scenes' stream
    ids = participant_ids(config.participants)
    orders = condition_orders(config.conditions, config.participants, rng)
    subsets = task_subsets(config.tasks, config.participants, config.tasks_per_participant, rng)
    # Enough held-out scenes per task for every participant's trials and practice, and the video.
    per_task = config.participants * (config.trials_per_task + len(config.conditions)) + 1
    pool = study_seeds(StudyConfig(episodes=per_task, tasks=config.tasks, seed=config.seed), used)
    cursor = dict.fromkeys(config.tasks, 0)

    def draw(task: str) -> int:
        cursor[task] += 1
        return pool[task][cursor[task] - 1]

    # Trials first: they take the stream's first scenes, the ones `lilac study --seed` runs first.
    trials = [{task: [draw(task) for _ in range(config.trials_per_task)] for task in tasks} for tasks in subsets]
    participants = []
    for pid, order, tasks, trial_seeds in zip(ids, orders, subsets, trials, strict=True):
        practice = {condition: {"task": tasks[0], "seed": draw(tasks[0])} for condition in order}
        participants.append(Participant(pid, order, tasks, trial_seeds, practice))
    video_seeds = {task: draw(task) for task in config.tasks}
    return Plan(config, participants, video_seeds, str(Path(data_dir).resolve()), fingerprint)


def balance(plan: Plan) -> dict:
    """How balanced the plan is: orders, positions, carry-over, task use (for the printout and the tests)."""
    conditions = plan.config.conditions
    orders: dict[str, int] = {}
    positions = {c: [0] * len(conditions) for c in conditions}
    follows: dict[str, int] = {}
    tasks = dict.fromkeys(plan.config.tasks, 0)
    for p in plan.participants:
        orders[" > ".join(p.order)] = orders.get(" > ".join(p.order), 0) + 1
        for i, c in enumerate(p.order):
            positions[c][i] += 1
        for a, b in itertools.pairwise(p.order):
            follows[f"{a} > {b}"] = follows.get(f"{a} > {b}", 0) + 1
        for t in p.tasks:
            tasks[t] += 1
    return {"orders": orders, "positions": positions, "follows": follows, "tasks": tasks}


def write_plan(plan: Plan, out: Path) -> None:
    """Write the plan, its config and the default materials into ``out``; never over an existing plan."""
    from lilac.humanstudy.materials import write_defaults

    out = Path(out)
    if (out / PLAN_FILE).exists():
        raise PlanError(
            f"{out} already holds a plan; choose another --out (a plan is never overwritten: logs refer to it)"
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
        config = raw["config"]
        config = PlanConfig(**{**config, "tasks": tuple(config["tasks"]), "conditions": tuple(config["conditions"])})
        participants = [Participant(**p) for p in raw["participants"]]
        plan = Plan(config, participants, raw["video_seeds"], raw["data"], raw["data_fingerprint"])
    except (ValueError, KeyError, TypeError) as exc:
        raise PlanError(f"{path}: not a plan this version can read ({type(exc).__name__}: {str(exc)[:80]})") from None
    _check(plan.config)
    return plan


def plan_digest(root: Path) -> str:
    """A short digest of plan.json: every log names the plan it was run under."""
    return hashlib.sha256((Path(root) / PLAN_FILE).read_bytes()).hexdigest()[:16]


def markdown(plan: Plan) -> str:
    lines = ["| participant | condition order | tasks |", "|---|---|---|"]
    lines += [f"| {p.id} | {' > '.join(p.order)} | {', '.join(p.tasks)} |" for p in plan.participants]
    stats = balance(plan)
    lines += ["", "orders: " + ", ".join(f"{k} x{v}" for k, v in sorted(stats["orders"].items()))]
    lines += ["tasks used: " + ", ".join(f"{k} x{v}" for k, v in stats["tasks"].items())]
    return "\n".join(lines) + "\n"
