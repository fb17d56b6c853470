"""``lilac world check`` and ``lilac world render``: run the scripted experts on the desk."""

from __future__ import annotations

import json
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lilac.world.rollout import EpisodeResult, run_expert_episode, scene_seed
from lilac.world.tasks import SUBTASKS, TASKS, get_task


@dataclass
class CheckArgs:
    """Run each task's scripted expert on seeded scenes and report subtask success rates."""

    task: str = "all"
    """A task name, or "all" for the five tasks."""
    episodes: int = 20
    """Episodes per task."""
    seed: int = 0
    """Master seed; episode i of a task uses a scene seed derived from (seed, task, i)."""
    workers: int = 0
    """Worker processes (0: one per core)."""
    json: bool = False
    """Print one JSON object on stdout instead of a table."""


@dataclass
class RenderArgs:
    """Write a video of one rollout: the task's scripted expert, or a trained run steered by the simulated operator."""

    task: str = "clean-trash"
    """Which task to roll out."""
    seed: int = 0
    """Scene seed."""
    out: Path = Path("rollout.mp4")
    """Output video, .mp4 or .gif."""
    run: Path | None = None
    """A run directory: the study's simulated operator steers it (and corrects, for LILAC) instead of the expert."""
    operator: str = "default"
    """With --run: the simulated operator's preset (see `lilac study --help`)."""
    max_seconds: float = 60.0
    """With --run: the time limit, as in the study."""
    width: int = 320
    height: int = 240
    camera: str = "overview"
    """A camera of the scene: overview, behind, side, front, or panda/wrist (on the hand)."""
    json: bool = False
    """Print one JSON object instead of a line."""


def _episode(job: tuple[str, int]) -> EpisodeResult:
    from lilac.world.sim import process_sim

    task, seed = job
    return run_expert_episode(process_sim(), task, seed)


def check(args: CheckArgs) -> int:
    if args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
    tasks = list(TASKS) if args.task == "all" else [get_task(args.task).name]
    jobs = [(task, scene_seed(args.seed, task, i)) for task in tasks for i in range(args.episodes)]
    workers = args.workers or os.cpu_count() or 1
    if workers == 1:
        results = [_episode(job) for job in jobs]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(_episode, jobs))
    report = {
        "tasks": {},
        "tick_ms_median": round(1000 * float(np.median([t for r in results for t in r.tick_seconds])), 3),
    }
    for task in tasks:
        mine = [r for r in results if r.task == task]
        row = {"episodes": len(mine)}
        row.update({k: float(np.mean([r.subtasks[k] for r in mine])) for k in SUBTASKS})
        row["mean_steps"] = float(np.mean([r.steps for r in mine]))
        report["tasks"][task] = row
    if args.json:
        print(json.dumps(report))
    else:
        print(f"{'task':<14}" + "".join(f"{k:>10}" for k in (*SUBTASKS, "steps")))
        for task, row in report["tasks"].items():
            print(f"{task:<14}" + "".join(f"{row[k]:>10.2f}" for k in SUBTASKS) + f"{row['mean_steps']:>10.1f}")
        print(f"median tick: {report['tick_ms_median']} ms")
    return 0


def render(args: RenderArgs) -> int:
    from lilac.world.render import DeskRenderer, write_video
    from lilac.world.sim import DeskSim

    task = get_task(args.task).name
    if Path(args.out).suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"--out must end in .mp4 or .gif, got {args.out}")
    sim = DeskSim()
    renderer = DeskRenderer(sim, args.width, args.height, args.camera)
    frames: list[np.ndarray] = []
    try:
        if args.run is None:
            result = run_expert_episode(sim, task, args.seed, on_tick=lambda s: frames.append(renderer.frame()))
            report = {"by": "expert", "subtasks": result.subtasks, "steps": result.steps}
        else:
            report = _policy_rollout(args, sim, task, on_tick=lambda s: frames.append(renderer.frame()))
    finally:
        renderer.close()
    path = write_video(frames, args.out, fps=sim.config.controller.control_hz)
    report = {"video": str(path), "task": task, "seed": args.seed, "frames": len(frames), **report}
    if args.json:
        print(json.dumps(report))
    else:
        done = [k for k, v in report["subtasks"].items() if v]
        steps = f"{report['steps']} ticks; done: {', '.join(done) or 'nothing'}"
        print(f"wrote {path}: {task} seed {args.seed} by {report['by']}, {steps}")
    return 0


def _policy_rollout(args: RenderArgs, sim, task: str, on_tick) -> dict:
    """One study episode of the run at ``args.run`` on this scene, as the study runs it."""
    from lilac.robot.desk import DeskRobot
    from lilac.runtime.policy import Policy
    from lilac.study.episode import Condition, run_episode
    from lilac.study.operator import preset

    operator = preset(args.operator)  # refuses an unknown name, listing the presets
    if not args.max_seconds > 0:
        raise ValueError("--max-seconds must be positive")
    policy = Policy.load(args.run)
    condition = Condition(policy.kind, policy.kind, corrections=policy.kind == "lilac")
    record = run_episode(DeskRobot(sim=sim), policy, condition, task, args.seed, operator, args.max_seconds, on_tick)
    return {
        "by": f"{policy.kind} run {args.run} with the {args.operator} operator",
        "subtasks": record.subtasks,
        "steps": record.steps,
        "utterances": [words for _, words in record.utterances],
    }
