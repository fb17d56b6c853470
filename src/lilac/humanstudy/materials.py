"""What participants read: the instructions, each condition's description, the tasks, the survey.

All of it is plain text in the plan's ``materials/`` folder, written with defaults by ``plan`` and
meant to be edited by the experimenter before the first participant (every log names the digest
of the materials it ran under, so a change mid-study shows up in ``analyze``):

- ``instructions.md``, ``done.md`` and ``conditions/<condition>.md``: a title line (``# ...``),
  paragraphs separated by blank lines, and ``- `` bullet lines. The page shows them as text (no
  markup is interpreted beyond that), and names conditions "Method 1 of 3" in the participant's
  order, never by their key.
- ``tasks.toml``: one sentence per task, shown above its video and its trials.
- ``survey.toml``: the Likert scale (points and end labels) and its items (a short id each, which
  the analysis reports by, and the statement).
"""

from __future__ import annotations

import hashlib
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from lilac.data.recorder import atomic_write_bytes

FOLDER = "materials"
ITEM_ID = re.compile(r"[a-z][a-z0-9_-]{0,31}")
MAX_TEXT = 20_000  # characters in one text file
MAX_ITEMS = 30

INSTRUCTIONS = """# Welcome

Thank you for taking part. You will control a robot arm on a desk in {conditions} different ways
(methods), to do everyday tasks.

For each method you will:
- read how it works,
- watch a short video of each task,
- practise once,
- do each task in timed trials (the screen shows the time left and the steps of the task you have reached),
- answer a short questionnaire about the method.

Controls: the arrow keys (or W, A, S, D, or the on-screen stick) steer, Space opens and closes the
gripper, Enter sends what you typed, Escape takes back your last correction.

Nothing about you is recorded except your participant number, what you type to the robot and how
you steer it. You may take a break or stop at any time: just tell the experimenter.
"""

DONE = """# Thank you

You have finished the study. Please tell the experimenter.
"""

CONDITIONS = {
    "imitation": """# How this method works

You tell the robot what to do, in your own words: type it into the box and press Enter.

Once it has understood you, the robot does the task on its own, the way it learned from
demonstrations. You do not steer it, and it takes no corrections: only the task itself.

- If it says it did not understand, say it another way.
- Space still opens and closes the gripper.
- The trial ends when the task is done or the time is up.
""",
    "lila": """# How this method works

You tell the robot what to do, in your own words: type it into the box and press Enter.

Then you steer. The arrow keys (or the stick) are two controls the robot has learned for this
task: the coloured arrows on the view show where each one moves the hand right now, and they
change as the hand moves. Space opens and closes the gripper.

- This method takes no corrections: it only listens to the task.
- The trial ends when the task is done or the time is up.
""",
    "lilac": """# How this method works

You tell the robot what to do, in your own words: type it into the box and press Enter.

Then you steer. The arrow keys (or the stick) are two controls the robot has learned for this
task: the coloured arrows on the view show where each one moves the hand right now, and they
change as the hand moves. Space opens and closes the gripper.

At any time you can also type a correction, in your own words, when the controls do not let you
do what you want: for example "no, more to the right", "tilt down" or "towards the blue marker".
The controls change to follow it.

- Corrections stack up: Escape (or Pop) takes the last one back, "start over" clears them all.
- The trial ends when the task is done or the time is up.
""",
}

TASKS_TOML = """# One sentence per task: shown above the task's video and its trials.
[tasks]
clean-trash = "Throw the crumpled paper ball into the black bin."
transfer-pen = "Take the blue marker off its shelf and put it into the metal tin."
open-drawer = "Open the bottom drawer by pulling its small knob."
insert-book = "Pick up the book on the table by its spine and put it into the bookshelf."
water-plant = "Pour the marbles from the yellow cup into the white bowl (the plant)."
"""

SURVEY_TOML = """# The questionnaire after each method: how much the participant agrees with each statement.
# Edit the statements, add or remove items before the study starts. Each id is short, unique and
# lower-case: the analysis reports by it. (Why these seven: docs/human-study.md.)
points = 7
low = "Strongly disagree"
high = "Strongly agree"

[[items]]
id = "ease"
text = "This method was easy to use."

[[items]]
id = "intuitive"
text = "Controlling the robot this way felt intuitive."

[[items]]
id = "smooth"
text = "I could move the robot smoothly."

[[items]]
id = "precise"
text = "I could make the robot do precise, targeted motions."

[[items]]
id = "adaptable"
text = "When the robot did not do what I wanted, I could get it to change what it did."

[[items]]
id = "predictable"
text = "I could predict how the robot would move."

[[items]]
id = "again"
text = "I would use this method again."
"""


class MaterialsError(ValueError):
    """A materials file is missing or malformed: the message names the file and the problem."""


@dataclass(frozen=True)
class SurveyItem:
    id: str
    text: str


@dataclass(frozen=True)
class Survey:
    points: int
    low: str
    high: str
    items: tuple[SurveyItem, ...]

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(item.id for item in self.items)

    def check_answer(self, item: str, value: int) -> str | None:
        """Why this answer is refused, or None."""
        if item not in self.ids:
            return f"unknown survey item {item[:40]!r}; the items are {', '.join(self.ids)}"
        if not 1 <= value <= self.points:
            return f"an answer to {item!r} must be a whole number from 1 to {self.points}, got {value}"
        return None


@dataclass(frozen=True)
class Materials:
    instructions: list[dict]
    done: list[dict]
    conditions: dict[str, list[dict]]
    tasks: dict[str, str]
    survey: Survey
    digest: str


def write_defaults(root: Path, config) -> None:
    """The default materials for a plan's conditions and tasks (never over files already there)."""
    folder = Path(root) / FOLDER
    files = {
        "instructions.md": INSTRUCTIONS.format(conditions=_number_word(len(config.conditions))),
        "done.md": DONE,
        "tasks.toml": TASKS_TOML,
        "survey.toml": SURVEY_TOML,
        **{f"conditions/{c}.md": CONDITIONS[c] for c in config.conditions},
    }
    for name, text in files.items():
        if not (folder / name).exists():
            atomic_write_bytes(folder / name, text.encode())


def _number_word(n: int) -> str:
    return {2: "two", 3: "three"}.get(n, str(n))


def blocks(text: str) -> list[dict]:
    """Plain text as display blocks: a ``# `` title, paragraphs (blank-line separated), ``- `` lists."""
    out: list[dict] = []
    for chunk in re.split(r"\n\s*\n", text.strip()):
        lines = [line.strip() for line in chunk.splitlines() if line.strip()]
        if not lines:
            continue
        if lines[0].startswith("# "):
            out.append({"kind": "title", "text": lines.pop(0)[2:].strip()})
        items = [line[2:].strip() for line in lines if line.startswith("- ")]
        prose = " ".join(line for line in lines if not line.startswith("- "))
        if prose:
            out.append({"kind": "paragraph", "text": prose})
        if items:
            out.append({"kind": "list", "items": items})
    return out


def _read(path: Path) -> str:
    if not path.exists():
        raise MaterialsError(f"{path}: missing (plan writes the defaults; restore or rewrite it)")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise MaterialsError(f"{path}: not UTF-8 text") from None
    if not text.strip():
        raise MaterialsError(f"{path}: empty")
    if len(text) > MAX_TEXT:
        raise MaterialsError(f"{path}: over {MAX_TEXT} characters")
    return text


def _toml(path: Path) -> dict:
    try:
        return tomllib.loads(_read(path))
    except tomllib.TOMLDecodeError as exc:
        raise MaterialsError(f"{path}: not valid TOML ({exc})") from None


def _short_text(value, where: str, limit: int = 300) -> str:
    if not isinstance(value, str) or not value.strip() or len(value) > limit:
        raise MaterialsError(f"{where} must be a non-empty string of at most {limit} characters")
    return value.strip()


def load_survey(path: Path) -> Survey:
    raw = _toml(path)
    points = raw.get("points")
    if isinstance(points, bool) or not isinstance(points, int) or not 3 <= points <= 11:
        raise MaterialsError(f"{path}: points must be a whole number from 3 to 11 (the paper's scale has 7)")
    items = raw.get("items")
    if not isinstance(items, list) or not 1 <= len(items) <= MAX_ITEMS:
        raise MaterialsError(f"{path}: needs 1 to {MAX_ITEMS} [[items]], each with an id and a text")
    parsed: list[SurveyItem] = []
    for i, item in enumerate(items):
        if not isinstance(item, dict) or set(item) != {"id", "text"}:
            raise MaterialsError(f"{path}: item {i + 1} must have exactly an id and a text")
        if not isinstance(item["id"], str) or not ITEM_ID.fullmatch(item["id"]):
            raise MaterialsError(f"{path}: item {i + 1}'s id must be lower-case letters, digits, '-' or '_' (max 32)")
        parsed.append(SurveyItem(item["id"], _short_text(item["text"], f"{path}: item {item['id']!r}'s text")))
    ids = [item.id for item in parsed]
    if len(set(ids)) != len(ids):
        raise MaterialsError(f"{path}: item ids must be unique")
    low, high = (_short_text(raw.get(k), f"{path}: {k}", 60) for k in ("low", "high"))
    return Survey(points, low, high, tuple(parsed))


def load_materials(root: Path, conditions: tuple[str, ...], tasks: tuple[str, ...]) -> Materials:
    """Read and check every file the page shows; the digest covers them all."""
    folder = Path(root) / FOLDER
    names = ["instructions.md", "done.md", "tasks.toml", "survey.toml", *(f"conditions/{c}.md" for c in conditions)]
    texts = {name: _read(folder / name) for name in names}
    task_table = _toml(folder / "tasks.toml").get("tasks")
    if not isinstance(task_table, dict):
        raise MaterialsError(f"{folder / 'tasks.toml'}: needs a [tasks] table, one sentence per task")
    missing = [t for t in tasks if t not in task_table]
    if missing:
        raise MaterialsError(f"{folder / 'tasks.toml'}: no sentence for task {missing[0]!r}")
    task_text = {t: _short_text(task_table[t], f"{folder / 'tasks.toml'}: {t}") for t in tasks}
    digest = hashlib.sha256()
    for name in names:
        digest.update(name.encode() + b"\0" + texts[name].encode() + b"\0")
    return Materials(
        instructions=blocks(texts["instructions.md"]),
        done=blocks(texts["done.md"]),
        conditions={c: blocks(texts[f"conditions/{c}.md"]) for c in conditions},
        tasks=task_text,
        survey=load_survey(folder / "survey.toml"),
        digest=digest.hexdigest()[:16],
    )
