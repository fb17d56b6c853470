"""Scripted experts complete every task, and recover when the episode is disturbed."""

import numpy as np
import pytest

from lilac.world.controller import GRIPPER_OPEN_CMD
from lilac.world.experts import make_expert
from lilac.world.rollout import run_expert_episode, scene_seed
from lilac.world.tasks import TASKS, SubtaskTracker


@pytest.mark.parametrize("task", TASKS)
def test_expert_completes_task(sim, task):
    result = run_expert_episode(sim, task, scene_seed(0, task, 0))
    assert result.subtasks == {"reach": True, "grasp": True, "transfer": True, "complete": True}, result


def test_expert_variation_comes_from_its_seed(sim):
    paths = []
    for seed in (1, 1, 2):
        sim.reset(100)
        expert = make_expert("clean-trash", seed=seed)
        paths.append(np.array([expert.act(sim) for _ in range(1)] + [sim.step(expert.act(sim)) and expert.act(sim)]))
    np.testing.assert_array_equal(paths[0], paths[1])
    assert np.abs(paths[0] - paths[2]).max() > 0


def _run(sim, expert, tracker, ticks, disturb=None):
    for t in range(ticks):
        action = expert.act(sim)
        if disturb is not None:
            action = disturb(t, action)
        sim.step(action)
        if tracker.update(sim)["complete"]:
            return True
    return False


def test_clean_trash_expert_regrasps_a_dropped_ball(sim):
    sim.reset(scene_seed(0, "clean-trash", 3))
    expert, tracker = make_expert("clean-trash", seed=3), SubtaskTracker("clean-trash")
    for _ in range(200):
        sim.step(expert.act(sim))
        if expert.phase == "carry" and sim.tcp_pose()[0][2] > 0.15:
            break
    assert expert.phase == "carry"
    for _ in range(6):  # someone opens the hand mid-carry: the ball drops
        sim.step(np.concatenate([np.zeros(6), [GRIPPER_OPEN_CMD]]))
    assert not tracker.update(sim)["complete"]
    assert _run(sim, expert, tracker, 500)


def test_open_drawer_expert_recovers_from_shoves(sim):
    sim.reset(scene_seed(0, "open-drawer", 4))
    expert, tracker = make_expert("open-drawer", seed=4), SubtaskTracker("open-drawer")
    rng = np.random.default_rng(0)

    def shove(t, action):
        if 20 <= t < 30:  # ten ticks of someone pushing the arm around
            return np.concatenate([rng.uniform(-0.03, 0.03, 3), rng.uniform(-0.08, 0.08, 3), [0.0]])
        return action

    assert _run(sim, expert, tracker, 500, disturb=shove)
