"""What a session's conditions are called: a model kind, or for a second run of that kind, the kind
and a label ("lilac-d3" beside "lilac"), plus the model-free teleop and kinesthetic. ``lilac
serve``, ``lilac human-study plan`` and ``human-study serve`` all name runs this way, so a plan can
name a condition before its run is served."""

from __future__ import annotations

import re
from pathlib import Path

MODEL_KINDS = ("imitation", "lila", "lilac")
CONDITIONS = (*MODEL_KINDS, "teleop", "kinesthetic")
MODEL_CONDITION = re.compile(rf"(?:{'|'.join(MODEL_KINDS)})(?:-[A-Za-z0-9_.]+)*")
CONDITION_NAME = re.compile(rf"{MODEL_CONDITION.pattern}|teleop|kinesthetic")


def condition_kind(condition: str) -> str:
    """The model kind a condition runs ("lilac-d3" -> "lilac")."""
    return condition.split("-", 1)[0]


def condition_name(kind: str, run: Path, taken) -> str:
    """A run's condition: its model kind, or for a second run of that kind, the kind and the run's
    folder name (two seeds of LILAC side by side: lilac and lilac-seed2)."""
    if kind not in taken:
        return kind
    folder = run.resolve()
    folder = folder.parent if folder.name == kind else folder  # runs-seed2/lilac: its parent names it
    label = re.sub(r"-+", "-", re.sub(r"[^A-Za-z0-9_.-]+", "_", folder.name)).strip("_-") or "run"
    name = label if label.startswith(f"{kind}-") else f"{kind}-{label}"
    if name in taken:
        raise ValueError(f"{run}: a second run that would be served as {name!r}; give its folder another name")
    return name
