"""What the benchmarks that replay a study's episodes share: its scenes and run, one LILAC episode, and
a worker pool."""

from __future__ import annotations

import argparse
import json
import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path


def study_arguments(doc: str) -> tuple[argparse.Namespace, dict, list[str]]:
    """The command line (--study, --tasks, --workers); the study's config; the tasks to replay."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--study", type=Path, required=True, help="a study's output directory (its results.json)")
    parser.add_argument("--tasks", nargs="*", help="tasks to run (default: the study's)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (1: in this one)")
    args = parser.parse_args()
    config = json.loads((args.study / "results.json").read_text())["config"]
    seeds = config["scene_seeds"]
    tasks = args.tasks or list(seeds)
    unknown = [t for t in tasks if t not in seeds]
    if unknown:
        parser.error(f"task {unknown[0]!r} is not in {args.study}'s study ({', '.join(seeds)})")
    return args, config, tasks


def run_jobs(episode: Callable, jobs: list, workers: int) -> list:
    """``episode(job)`` for every job, in order: in this process, or over ``workers`` spawned ones."""
    if workers == 1:
        return [episode(job) for job in jobs]
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(episode, jobs))


def lilac_episode(run: str, max_seconds: float, task: str, seed: int, operator, name: str = "lilac", trace=None):
    """One study episode of the LILAC run ``run`` steered by ``operator`` (an ``OperatorConfig``), as
    the study's workers run it; ``name``: the condition's; ``trace`` gets each tick's trace row."""
    from lilac.robot.desk import process_robot
    from lilac.study.episode import Condition, run_episode
    from lilac.study.workers import WorkerSpec, policy_for

    spec = WorkerSpec((("lilac", run),), "default", max_seconds)
    condition = Condition(name, "lilac", corrections=True)
    policy = policy_for(spec, condition)
    return run_episode(process_robot(), policy, condition, task, seed, operator, max_seconds, trace=trace)
