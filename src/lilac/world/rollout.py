"""Run one expert episode on the desk and report its subtasks: the loop behind `lilac world check`."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from lilac.world.experts import make_expert
from lilac.world.sim import DeskSim
from lilac.world.tasks import TASKS, SubtaskTracker

EPISODE_SECONDS = 60.0  # the study's time limit per episode, in robot time


@dataclass
class EpisodeResult:
    task: str
    scene_seed: int
    subtasks: dict[str, bool]
    steps: int
    tick_seconds: list[float] = field(default_factory=list)


def scene_seed(seed: int, task: str, episode: int) -> int:
    """The scene of episode ``episode`` of ``task`` under master seed ``seed``: independent streams."""
    return int(np.random.SeedSequence([seed, TASKS.index(task), episode]).generate_state(1)[0])


def run_expert_episode(
    sim: DeskSim,
    task: str,
    seed: int,
    max_seconds: float = EPISODE_SECONDS,
    on_tick: Callable[[DeskSim], None] | None = None,
) -> EpisodeResult:
    """Reset to ``seed``, let the task's expert act until the task is complete or time runs out."""
    sim.reset(seed)
    expert = make_expert(task, seed=seed)
    tracker = SubtaskTracker(task)
    result = EpisodeResult(task, seed, tracker.update(sim), 0)
    if on_tick:
        on_tick(sim)
    max_steps = int(max_seconds * sim.config.controller.control_hz)
    for _ in range(max_steps):
        action = expert.act(sim)
        start = time.perf_counter()
        sim.step(action)
        result.tick_seconds.append(time.perf_counter() - start)
        result.steps += 1
        result.subtasks = tracker.update(sim)
        if on_tick:
            on_tick(sim)
        if result.subtasks["complete"]:
            break
    return result
