"""What each rule of `lilac improve` does, on hand-made use of a run: how far the instruction's space
moves towards the motion the person corrected for, and whether the correction keeps its own.

The use (``handmade_use``): on a task's demonstration states, the instruction in force for five
frames, then a correction under which the hand moved sideways (+y), popped as done, in two
completed episodes; the opposite motion under a correction then undone ("undo that"); and a
failed episode that moved sideways under the correction after its last subtask.

    python benchmarks/improve_rules.py --data out/data --run out/runs/lilac --epochs 50

prints JSON: per rule set, the instruction's fit of the sideways motion (mean over the states of
|B^T a| / |a| in normalised action units, 1: its space makes all of it) before and after, the
correction's fit of its own demonstrations' motion, the frames kept, and the retraining seconds.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from lilac.data.dataset import load  # noqa: E402
from lilac.data.recorder import Recorder  # noqa: E402
from lilac.training.improve import ImproveConfig, improve  # noqa: E402

TASK = "open-drawer"
SIDEWAYS = np.array([0.0, 0.012, 0.0, 0.0, 0.0, 0.0, 0.0])  # the motion the person had to correct for
RULES = {
    "default": {},
    "keep-wrong-corrections": {"wrong": "keep"},
    "drop-failed-episodes": {"failed": "drop"},
    "keep-failed-episodes": {"failed": "keep"},
    "corrected-frames-only": {"corrected_only": True},
    "horizon-10": {"horizon": 10},
    "fine-tune": {"fine_tune": True},
}


def demo_states(data, task: str) -> tuple[np.ndarray, str, str]:
    """A task's demonstration states, its first instruction, and a directional correction of the data."""
    row = next(r for r in data.episodes if r["source"] == "demo" and json.loads(r["origin"])["task"] == task)
    correction = next(json.loads(r["events"])[0] for r in data.episodes if r["source"] == "correction")
    return data.states[data.episode_slice(row)], row["instructions"][0], correction["utterance"]


def use_episode(recorder, states, instruction, correction, action, closed_by, complete=True, reached=None):
    """A use episode: the instruction in force for 5 still frames, then a correction under which the
    hand made ``action`` every frame, ended by ``closed_by``; ``reached``: the frame of its last subtask."""
    n = len(states)
    recorder.begin_episode("recorded", instruction, 7)
    for i, state in enumerate(states):
        recorder.add_frame(state, action if i >= 5 else 0 * action, utterance=correction if i >= 5 else None)
    recorder.add_event(correction, "directional", 5, n - 1)
    held = {"stack": [correction], "exemplars": [correction], "kinds": ["directional"], "closed_by": closed_by}
    stacks = [
        {"start": 0, "end": 4, "stack": [], "exemplars": [], "kinds": [], "closed_by": "correction"},
        {"start": 5, "end": n - 1, **held},
    ]
    subtasks = {"reach": True, "grasp": complete, "transfer": complete, "complete": complete}
    frames = {"reach": reached or 0} | ({"complete": n - 1} if complete else {})
    origin = {"task": TASK, "instruction_exemplar": instruction, "stacks": stacks, "subtasks": subtasks}
    recorder.set_origin(origin | {"subtask_frames": frames})
    recorder.end_episode()


def handmade_use(data, root: Path, frames: int = 40) -> tuple[np.ndarray, str, str]:
    """Write the hand-made use of ``data``'s drawer into ``root``; (states, instruction, correction)."""
    states, instruction, correction = demo_states(data, TASK)
    states = states[:frames]
    with Recorder.open(root, data.state_names) as recorder:
        for _ in range(2):
            use_episode(recorder, states, instruction, correction, SIDEWAYS, "pop")
        use_episode(recorder, states, instruction, correction, -SIDEWAYS, "undo")
        use_episode(recorder, states, instruction, correction, SIDEWAYS, None, complete=False, reached=19)
    return states, instruction, correction


def fit(policy, states, words: str, action) -> float:
    """Mean over the states of how much of ``action`` the space of ``words`` can make (1: all of it)."""
    wanted = np.asarray(action[:6]) / policy.action_scale
    wanted = wanted / np.linalg.norm(wanted)
    match = policy.index.match(words)
    return float(np.mean([np.linalg.norm(policy.bases(s, match).T @ wanted) for s in states]))


def correction_demo(data, correction: str) -> tuple[np.ndarray, np.ndarray]:
    """The states of the correction's first demonstration, and its mean motion."""
    row = next(r for r in data.episodes if r["source"] == "correction" and data.events(r)[0]["utterance"] == correction)
    part = data.episode_slice(row)
    return data.states[part], data.actions[part].mean(0)


def main() -> None:
    from lilac.language.encoder import CachedEncoder, SentenceEncoder
    from lilac.runtime.policy import Policy

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("out/data"))
    parser.add_argument("--run", type=Path, default=Path("out/runs/lilac"))
    parser.add_argument("--epochs", type=int, default=None, help="retraining epochs (default: the run's)")
    parser.add_argument("--rules", nargs="+", default=list(RULES), choices=list(RULES))
    args = parser.parse_args()
    encoder = CachedEncoder(SentenceEncoder())
    data = load(args.data)
    before = Policy.load(args.run, encoder=encoder)
    report: dict = {}
    with tempfile.TemporaryDirectory() as scratch:
        states, instruction, correction = handmade_use(data, Path(scratch) / "use")
        shown = correction_demo(data, correction)
        report["before"] = {
            "instruction_fit": fit(before, states, instruction, SIDEWAYS),
            "correction_fit": fit(before, shown[0], correction, shown[1]),
        }
        for name in args.rules:
            rules = ImproveConfig(epochs=args.epochs, **RULES[name])
            out = Path(scratch) / name
            summary = improve(args.run, [args.data], [Path(scratch) / "use"], out, rules, encoder, progress=False)
            after = Policy.load(out, encoder=encoder)
            report[name] = {
                "instruction_fit": fit(after, states, instruction, SIDEWAYS),
                "correction_fit": fit(after, shown[0], correction, shown[1]),
                "kept": summary["lineage"]["use_frames"]["kept"],
                "train_seconds": summary["train_seconds"],
            }
    print(json.dumps(report))


if __name__ == "__main__":
    main()
