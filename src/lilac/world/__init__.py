"""The simulated desk: scene, tasks, 10 Hz Cartesian control, safety envelope, scripted experts."""

import gymnasium

from lilac.world.env import MAX_EPISODE_STEPS

if "lilac/Desk-v0" not in gymnasium.registry:
    gymnasium.register("lilac/Desk-v0", entry_point="lilac.world.env:DeskEnv", max_episode_steps=MAX_EPISODE_STEPS)
