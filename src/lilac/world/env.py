"""The Gymnasium environment ``lilac/Desk-v0``: one task of the desk, 10 Hz Cartesian-delta actions.

Observation: the named state vector (``state_names()``). Action: (dx, dy, dz, droll, dpitch, dyaw,
gripper) in the robot base frame (metres, radians as a rotation vector; gripper > 0.5 closes,
< -0.5 opens, anything between leaves it). Reward: +1 the first time each subtask is achieved, so
an episode's return counts its subtasks. Terminated when the task is complete; truncated by the
registered time limit (60 s of robot time).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from lilac.world.render import DeskRenderer
from lilac.world.safety import SafetyLimits
from lilac.world.sim import DeskSim, WorldConfig, state_names
from lilac.world.tasks import SUBTASKS, SubtaskTracker, get_task

MAX_EPISODE_STEPS = 600


@dataclass(frozen=True)
class EnvConfig:
    task: str = "clean-trash"  # which of the five tasks; reset(options={"task": ...}) switches it
    world: WorldConfig = field(default_factory=WorldConfig)
    render_width: int = 320
    render_height: int = 240
    camera: str = "overview"


def default_config() -> EnvConfig:
    return EnvConfig()


class DeskEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, task: str | None = None, render_mode: str | None = None, config: EnvConfig | None = None):
        self.config = config or default_config()
        self.task = get_task(task or self.config.task).name
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.sim = DeskSim(self.config.world)
        self.state_names = state_names()
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (len(self.state_names),), np.float64)
        lim: SafetyLimits = self.config.world.safety
        high = np.array([lim.max_translation] * 3 + [lim.max_rotation] * 3 + [1.0])
        self.action_space = gym.spaces.Box(-high, high, dtype=np.float64)
        self._tracker = SubtaskTracker(self.task)
        self._renderer: DeskRenderer | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options and "task" in options:
            self.task = get_task(options["task"]).name
        scene_seed = int(seed) if seed is not None else int(self.np_random.integers(2**31 - 1))
        self.sim.reset(scene_seed)
        self._tracker = SubtaskTracker(self.task)
        subtasks = self._tracker.update(self.sim)
        return self.sim.state(), {"task": self.task, "scene_seed": scene_seed, "subtasks": subtasks}

    def step(self, action):
        before = dict(self._tracker.achieved)
        info = self.sim.step(action)
        subtasks = self._tracker.update(self.sim)
        reward = float(sum(subtasks[k] and not before[k] for k in SUBTASKS))
        info.update({"task": self.task, "subtasks": subtasks})
        return self.sim.state(), reward, subtasks["complete"], False, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            c = self.config
            self._renderer = DeskRenderer(self.sim, c.render_width, c.render_height, c.camera)
        return self._renderer.frame()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
