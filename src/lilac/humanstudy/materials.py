"""What participants read and answer: consent, instructions, each condition's description, the tasks,
the questionnaires, the break and the end.

All of it is plain text in the study's ``materials/`` folder, copied there from ``defaults/`` by
``plan`` and meant to be edited by the experimenter before the first participant (every log names
the digest of the materials it ran under, so a change mid-study shows up in ``analyze``):

- ``consent.md`` (agreed or declined on the page, logged with the time), ``declined.md``,
  ``instructions.md``, ``break.md`` (between conditions; ``{next}`` is the next method's name),
  ``done.md`` and ``conditions/<condition>.md`` (a second run of a kind, lilac-d3, starts from its
  kind's text): a title line (``# ...``), paragraphs separated by blank lines, and ``- `` bullet
  lines. The page shows them as text (no markup is interpreted beyond that). A condition is never
  named to the participant: the page calls it by the plan's neutral label ("Method B").
- ``tasks.toml``: one sentence per task, shown above its video and its trials.
- ``survey.toml`` (the Likert items), ``demographics.toml`` (asked once, after consent) and, with
  the plan's ``nasa_tlx``, ``workload.toml`` (``questionnaires``).
"""

from __future__ import annotations

import hashlib
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from lilac.humanstudy.questionnaires import (
    Form,
    MaterialsError,
    Scale,
    load_form,
    load_survey,
    load_workload,
    read_text,
    read_toml,
    short_text,
)
from lilac.runtime.conditions import condition_kind

FOLDER = "materials"
DEFAULTS = Path(__file__).resolve().parent / "defaults"
PAGES = ("consent.md", "declined.md", "instructions.md", "break.md", "done.md")


@dataclass(frozen=True)
class Materials:
    pages: dict[str, list[dict]]  # "consent", "declined", "instructions", "break", "done" -> display blocks
    conditions: dict[str, list[dict]]
    tasks: dict[str, str]
    survey: Scale
    workload: Scale | None  # the NASA-TLX, when the plan asks for it
    demographics: Form
    digest: str


def _names(conditions: tuple[str, ...], workload: bool) -> list[str]:
    names = [*PAGES, "tasks.toml", "survey.toml", "demographics.toml", *(f"conditions/{c}.md" for c in conditions)]
    return names + (["workload.toml"] if workload else [])


def write_defaults(root: Path, config) -> None:
    """The default materials for a plan's conditions (never over files already there)."""
    folder = Path(root) / FOLDER
    kinds = {f"conditions/{c}.md": f"conditions/{condition_kind(c)}.md" for c in config.conditions}
    for name in _names(config.conditions, config.nasa_tlx):
        if not (folder / name).exists():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(DEFAULTS / kinds.get(name, name), folder / name)


def _number_word(n: int) -> str:
    return {2: "two", 3: "three", 4: "four"}.get(n, str(n))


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


def load_materials(root: Path, conditions: tuple[str, ...], tasks: tuple[str, ...], workload: bool) -> Materials:
    """Read and check every file the page shows; the digest covers them all."""
    folder = Path(root) / FOLDER
    names = _names(conditions, workload)
    texts = {name: read_text(folder / name) for name in names}
    task_table = read_toml(folder / "tasks.toml").get("tasks")
    if not isinstance(task_table, dict):
        raise MaterialsError(f"{folder / 'tasks.toml'}: needs a [tasks] table, one sentence per task")
    missing = [t for t in tasks if t not in task_table]
    if missing:
        raise MaterialsError(f"{folder / 'tasks.toml'}: no sentence for task {missing[0]!r}")
    digest = hashlib.sha256()
    for name in names:
        digest.update(name.encode() + b"\0" + texts[name].encode() + b"\0")
    count = _number_word(len(conditions))
    return Materials(
        pages={name.removesuffix(".md"): blocks(texts[name].replace("{conditions}", count)) for name in PAGES},
        conditions={c: blocks(texts[f"conditions/{c}.md"]) for c in conditions},
        tasks={t: short_text(task_table[t], f"{folder / 'tasks.toml'}: {t}") for t in tasks},
        survey=load_survey(folder / "survey.toml"),
        workload=load_workload(folder / "workload.toml") if workload else None,
        demographics=load_form(folder / "demographics.toml"),
        digest=digest.hexdigest()[:16],
    )
