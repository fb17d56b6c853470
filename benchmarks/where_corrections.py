"""Where the instruction's space fails the simulated person: per task and phase of the task.

Runs LILAC with the default operator on the scenes and run of an existing study (``lilac study``),
tracing every tick (``lilac.study.trace``). For each task and phase of the operator's intent it
counts the ticks under the instruction alone (no correction on the stack) in which the operator
wanted to move, the share of them in which the space fit its wanted motion a* below the operator's
threshold, how much of a* was a turn in those ticks (|a*_rot| / |a*|, normalised units, median),
how much of the commanded motion was a turn in the ticks the operator wanted mostly a move (a
turn share of a* under 0.3: does the space turn the hand unasked?), and the corrections said in
that phase. Per task it also counts the ticks under a correction and, in those where a move is
wanted, the commanded turn share: does a correction's space turn the hand unasked? Prints JSON.

    .venv/bin/python benchmarks/where_corrections.py --study out/study [--tasks insert-book water-plant]
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from lilac.study.operator import POP, PRESETS

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_replay import lilac_episode, run_jobs, study_arguments  # noqa: E402

MOSTLY_A_MOVE = 0.3  # a* with less of a turn than this share is a move


def episode(args: tuple[str, float, str, int]) -> tuple[str, bool, list[dict]]:
    run, max_seconds, task, seed = args
    ticks: list[dict] = []
    record = lilac_episode(run, max_seconds, task, seed, PRESETS["default"], trace=ticks.append)
    return task, bool(record.subtasks["complete"]), [row for row in ticks if "phase" in row]


def unasked_turn(want: np.ndarray, commanded: np.ndarray) -> float | None:
    """The commanded motion's turn share where a* is mostly a move (None where it is not, or nothing moves)."""
    if np.linalg.norm(want[3:]) / np.linalg.norm(want) >= MOSTLY_A_MOVE or np.linalg.norm(commanded) <= 1e-6:
        return None
    return float(np.linalg.norm(commanded[3:]) / np.linalg.norm(commanded))


def median(values: list[float]) -> float | None:
    return round(float(np.median(values)), 3) if values else None


def phases(ticks: list[dict]) -> dict[str, dict]:
    """Per phase: the instruction's ticks with motion wanted, how many fit badly, their turn share, words."""
    config = PRESETS["default"]
    seen: dict[str, dict] = defaultdict(lambda: {"ticks": 0, "low_fit": 0, "turn": [], "unasked": [], "corrections": 0})
    for row in ticks:
        phase = seen[row["phase"]]
        phase["corrections"] += sum(words != POP for words in row["said"])
        want = np.array(row["want"])
        size = float(np.linalg.norm(want))
        if row["space"] is not None or size < config.min_motion:
            continue
        phase["ticks"] += 1
        turn = float(np.linalg.norm(want[3:])) / size
        if row["fit"] < config.fit_threshold:
            phase["low_fit"] += 1
            phase["turn"].append(turn)
        unasked = unasked_turn(want, np.array(row["action"]))
        if unasked is not None:
            phase["unasked"].append(unasked)
    return {
        name: {
            "instruction_ticks": p["ticks"],
            "low_fit_share": round(p["low_fit"] / p["ticks"], 3) if p["ticks"] else None,
            "turn_share_when_low": median(p["turn"]),
            "commanded_turn_share_when_a_move_is_wanted": median(p["unasked"]),
            "corrections": p["corrections"],
        }
        for name, p in seen.items()
    }


def under_corrections(ticks: list[dict]) -> dict:
    """The ticks under a correction with motion wanted, and the commanded turn share where a move is wanted."""
    config = PRESETS["default"]
    count, unasked = 0, []
    for row in ticks:
        want = np.array(row["want"])
        if row["space"] is None or np.linalg.norm(want) < config.min_motion:
            continue
        count += 1
        share = unasked_turn(want, np.array(row["action"]))
        if share is not None:
            unasked.append(share)
    return {"ticks": count, "commanded_turn_share_when_a_move_is_wanted": median(unasked)}


def main() -> None:
    args, config, tasks = study_arguments(__doc__)
    seeds, run = config["scene_seeds"], config["runs"]["lilac"]
    episodes = run_jobs(episode, [(run, config["max_seconds"], t, s) for t in tasks for s in seeds[t]], args.workers)
    report = {}
    for task in tasks:
        rows = [row for t, _, ticks in episodes if t == task for row in ticks]
        report[task] = {
            "complete": round(float(np.mean([done for t, done, _ in episodes if t == task])), 3),
            "phases": phases(rows),
            "under_corrections": under_corrections(rows),
        }
    print(json.dumps({"study": str(args.study), "run": run, "tasks": report}, indent=2))


if __name__ == "__main__":
    main()
