"""Did an improved run learn what its use taught, and did it keep what the experts showed?

For each run given (a parent and its successors from ``lilac improve`` or ``lilac study --rounds``),
per task, in normalised action units, the mean over frames of |B^T a| / |a| (1: the space makes all
of the motion a) of the instruction's own space (empty stack), on:

- ``corrected``: the use's frames made under a correction, with the motion the robot made there
  (what improve teaches the instruction's space);
- ``expert``: expert demonstrations of a dataset none of the runs trained on (``lilac data
  generate --seed S``), their motion; the instruction is the demonstration's first phrasing.

Frames where the hand did not move are left out (``lilac.training.improve.moves``).

    .venv/bin/python benchmarks/improve_fit.py --runs R0 R1 R2 --use USE... --fresh FRESH_DATA
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from lilac.data.dataset import load  # noqa: E402
from lilac.data.use import read_use  # noqa: E402
from lilac.training.improve import moves  # noqa: E402


def space_fit(policy, states: np.ndarray, actions: np.ndarray, words: str) -> list[float]:
    """|B^T a| / |a| of the space of ``words`` at each state, for the moving frames' motions."""
    match = policy.index.match(words)
    out = []
    for state, action in zip(states, actions, strict=True):
        wanted = action[:6] / policy.action_scale
        out.append(float(np.linalg.norm(policy.bases(state, match).T @ wanted) / np.linalg.norm(wanted)))
    return out


def frames(roots: list[Path], kind: str) -> dict[str, list[tuple[np.ndarray, np.ndarray, str]]]:
    """Per task, (states, actions, instruction) of the moving frames: corrected use frames or expert demos."""
    out: dict[str, list] = {}
    for root in roots:
        data = load(root)
        for row in data.episodes:
            part = data.episode_slice(row)
            states, actions = data.states[part], data.actions[part]
            origin = json.loads(row["origin"]) if row.get("origin") else {}
            if kind == "corrected":
                use = read_use(row, row["length"])
                if use is None:
                    continue
                chosen, words, task = (use.depth > 0) & moves(actions), use.instruction, origin.get("task")
            else:
                if row["source"] != "demo":
                    continue
                chosen, words, task = moves(actions), row["instructions"][0], origin.get("task")
            if chosen.any():
                out.setdefault(str(task or row["task"]), []).append((states[chosen], actions[chosen], words))
    return out


def main() -> None:
    from lilac.language.encoder import CachedEncoder, SentenceEncoder
    from lilac.runtime.policy import Policy

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, nargs="+", required=True, help="a parent run and its successors")
    parser.add_argument("--use", type=Path, nargs="+", required=True, help="use datasets (the corrected frames)")
    parser.add_argument("--fresh", type=Path, required=True, help="expert data none of the runs trained on")
    args = parser.parse_args()
    encoder = CachedEncoder(SentenceEncoder())
    sets = {"corrected": frames(args.use, "corrected"), "expert": frames([args.fresh], "expert")}
    report: dict = {}
    for run in args.runs:
        policy = Policy.load(run, encoder=encoder)
        rows: dict = {}
        for name, per_task in sets.items():
            for task, parts in sorted(per_task.items()):
                fits = [f for states, actions, words in parts for f in space_fit(policy, states, actions, words)]
                rows.setdefault(task, {})[name] = {"fit": round(float(np.mean(fits)), 3), "frames": len(fits)}
        report[str(run)] = rows
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
