"""Speed of the world: one 10 Hz tick (IK + physics) during expert rollouts, reset, and render fps.

Prints one JSON object. Quote medians and ratios: the machine is shared and timings vary +-30%.

    .venv/bin/python benchmarks/world_bench.py [--episodes 2]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import lilac  # noqa: F401  (sets MUJOCO_GL before MuJoCo loads)
from lilac.world.render import DeskRenderer
from lilac.world.rollout import run_expert_episode, scene_seed
from lilac.world.sim import DeskSim, WorldConfig
from lilac.world.tasks import TASKS


def render_fps(sim: DeskSim, frames: int = 60) -> float:
    renderer = DeskRenderer(sim, 320, 240)
    renderer.frame()
    start = time.perf_counter()
    for _ in range(frames):
        renderer.frame()
    fps = frames / (time.perf_counter() - start)
    renderer.close()
    return round(fps, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2, help="expert episodes per task")
    args = parser.parse_args()

    start = time.perf_counter()
    sim = DeskSim()
    build_s = time.perf_counter() - start
    start = time.perf_counter()
    for seed in range(5):
        sim.reset(seed)
    reset_ms = (time.perf_counter() - start) / 5 * 1000

    per_task, every_tick = {}, []
    for task in TASKS:
        ticks = []
        for i in range(args.episodes):
            ticks += run_expert_episode(sim, task, scene_seed(0, task, i)).tick_seconds
        per_task[task] = round(1000 * float(np.median(ticks)), 2)
        every_tick += ticks
    report = {
        "build_seconds": round(build_s, 2),
        "reset_ms": round(reset_ms, 1),
        "tick_ms_median": round(1000 * float(np.median(every_tick)), 2),
        "tick_ms_p90": round(1000 * float(np.percentile(every_tick, 90)), 2),
        "tick_ms_median_by_task": per_task,
        "realtime_factor": round(0.1 / float(np.median(every_tick)), 1),
        "render_fps_320x240_fast": render_fps(sim),
        "render_fps_320x240_shadows": render_fps(DeskSim(WorldConfig(fast_render=False))),
    }
    print(json.dumps(report))


if __name__ == "__main__":
    main()
