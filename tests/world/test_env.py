import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lilac.world  # noqa: F401  (registers lilac/Desk-v0)
from lilac.world.env import DeskEnv
from lilac.world.sim import state_names


def test_passes_gymnasium_env_checker():
    env = DeskEnv(task="insert-book", render_mode="rgb_array")
    check_env(env, skip_render_check=False)
    env.close()


def test_registered_make_reset_step_render():
    env = gym.make("lilac/Desk-v0", task="open-drawer", render_mode="rgb_array")
    obs, info = env.reset(seed=5)
    assert obs.shape == (len(state_names()),) and info["task"] == "open-drawer"
    obs2, reward, terminated, truncated, info = env.step(np.zeros(7))
    assert reward == 0.0 and not terminated and not truncated
    assert set(info["subtasks"]) == {"reach", "grasp", "transfer", "complete"}
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.std() > 5
    assert env.spec.max_episode_steps == 600
    env.close()


def test_same_seed_same_start_and_task_switch():
    env = DeskEnv()
    a, _ = env.reset(seed=11)
    b, info = env.reset(seed=11, options={"task": "water-plant"})
    np.testing.assert_array_equal(a, b)
    assert info["task"] == "water-plant"
    with pytest.raises(ValueError, match="unknown task"):
        env.reset(options={"task": "dance"})
